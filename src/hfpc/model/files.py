"""The MJCF files shipped inside the package (read through importlib.resources)."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path
from typing import Final

ASSETS: Final = Path(str(files("hfpc.model").joinpath("assets")))
SCENE: Final = ASSETS / "scene.xml"
"""The experiment: the arm of arm.xml, the wall, floor, lights and side camera."""
ARM: Final = ASSETS / "arm.xml"
"""The arm alone, as Pinocchio reads it."""


def arm_file(scene: Path) -> Path:
    """The arm a scene file includes (its first ``<include file=...>``, resolved beside it),
    or the scene file itself when it includes nothing (a single-file model whose first
    body tree is the arm, which is all Pinocchio's MJCF reader takes)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(scene).getroot()
    except (OSError, ET.ParseError):
        return scene  # MuJoCo's own parser reports what is wrong with the file
    inc = root.find("include")
    if inc is None or not inc.get("file"):
        return scene
    return scene.parent / str(inc.get("file"))
