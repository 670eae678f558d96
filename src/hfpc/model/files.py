"""The MJCF files: the top-level ``models/`` of the repository, shipped in the wheel.

The wheel carries ``models/`` as the package data ``hfpc/models/`` (a build-backend
include, see ``pyproject.toml``), read through importlib.resources. An editable install
or a source checkout has no such package folder: there the files are read where they are
kept, the repository's ``models/``, so an edit to them takes effect without a reinstall.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path
from typing import Final


def _models_dir() -> Path:
    shipped = Path(str(files("hfpc").joinpath("models")))
    if shipped.is_dir():
        return shipped
    checkout = Path(__file__).resolve().parents[3] / "models"  # src/hfpc/model/files.py -> the repository
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError(f"the MJCF models are neither in the package ({shipped}) nor in {checkout}")


MODELS: Final = _models_dir()
"""The folder of the shipped MJCF files."""
SCENE: Final = MODELS / "scene.xml"
"""The experiment: the arm of arm.xml, the wall, floor, lights and side camera."""
ARM: Final = MODELS / "arm.xml"
"""The arm alone, as Pinocchio reads it."""
SCENE3: Final = MODELS / "scene3.xml"
"""The redundant experiment: the three-link arm of arm3.xml in the same world as SCENE's."""
ARM3: Final = MODELS / "arm3.xml"
"""The three-link arm alone, as Pinocchio reads it."""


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
