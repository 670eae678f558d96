"""The files an MJCF scene makes MuJoCo (and Pinocchio) read, checked before either opens one.

MuJoCo opens every ``file=`` of a model itself: an ``<include>`` (or a mesh, texture,
height field or skin) that names a FIFO blocks the process for ever, a device such as
``/dev/zero`` is read without end, and a folder fails deep inside the compiler. So each
``file`` attribute of the scene and of the XML files it includes (recursively) is looked
up where MuJoCo may resolve it (beside the file that names it, beside the scene, and under
the compiler's ``meshdir`` / ``texturedir`` / ``assetdir``); one that exists must be a
regular file, and an XML file (the scene and its includes) at most MAX_MJCF_BYTES. A
name that exists nowhere is left to MuJoCo, which reports it in one line.
"""

from __future__ import annotations

import os
import stat
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Final

from hfpc.errors import ModelError

MAX_MJCF_BYTES: Final = 16 * 1024**2
"""Largest MJCF file (scene or include) hfpc hands to MuJoCo [bytes]: far beyond any arm."""
MAX_INCLUDE_DEPTH: Final = 16
"""Deepest chain of ``<include>`` followed (MuJoCo refuses a cycle itself)."""
ASSET_DIRS: Final = ("meshdir", "texturedir", "assetdir")
"""``<compiler>`` attributes that move where asset files are looked up."""


def check_model_files(scene: Path) -> None:
    """ModelError (one line) if ``scene`` or a file it makes MuJoCo read is not a regular
    file, or an MJCF file is over MAX_MJCF_BYTES (see the module docstring)."""
    _check_xml(Path(scene), Path(scene).parent, [], 0)


def _check_xml(path: Path, scene_dir: Path, asset_dirs: list[Path], depth: int) -> None:
    _check_regular(path, "MJCF file")
    if os.stat(path).st_size > MAX_MJCF_BYTES:
        raise ModelError(f"MJCF file {path} must be at most {MAX_MJCF_BYTES // 1024**2} MiB, "
                         f"got {os.stat(path).st_size} bytes")
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError):
        return  # MuJoCo's own parser reports what is wrong with it
    dirs = list(asset_dirs)
    for compiler in root.iter("compiler"):
        dirs += [scene_dir / str(compiler.get(a)) for a in ASSET_DIRS if compiler.get(a)]
    for element in root.iter():
        name = element.get("file")
        if not name:
            continue
        found = [p for p in _candidates(name, path.parent, scene_dir, dirs) if os.path.lexists(p)]
        for p in found:
            _check_regular(p, f"<{element.tag} file={name!r}> of {path.name}")
        if element.tag == "include" and found:
            if depth >= MAX_INCLUDE_DEPTH:
                raise ModelError(f"{path} includes files more than {MAX_INCLUDE_DEPTH} deep")
            _check_xml(found[0], scene_dir, dirs, depth + 1)


def _candidates(name: str, here: Path, scene_dir: Path, dirs: list[Path]) -> list[Path]:
    p = Path(name)
    if p.is_absolute():
        return [p]
    return [here / p, scene_dir / p, *(d / p for d in dirs)]


def _check_regular(path: Path, what: str) -> None:
    try:
        mode = os.stat(path).st_mode  # a link to a regular file is one
    except OSError as exc:
        raise ModelError(f"{what} {path} cannot be read ({exc.strerror})") from None
    if not stat.S_ISREG(mode):
        kind = "a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode) else "a device or socket"
        raise ModelError(f"{what} must be a regular file, got {path} ({kind})")
