"""Open the EpisodeLog of a scenario: its metadata records, the MJCF attachment and the arm the
3-D scene draws (the plant's links)."""

from __future__ import annotations

import functools
import platform
import sys
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import TYPE_CHECKING

from hfpc.log.scene import ArmGeometry
from hfpc.log.writer import EpisodeLog

if TYPE_CHECKING:
    import foxglove

    from hfpc.model.plant import Plant
    from hfpc.scenario import Scenario

PACKAGES = ("mujoco", "pin", "numpy", "foxglove-sdk", "mcap", "mcap-protobuf-support", "protobuf")
"""Distributions whose versions go into the "versions" metadata record."""


def versions() -> dict[str, str]:
    """Installed version of each of PACKAGES ("not installed" if absent), and Python's."""
    return dict(_versions())


@functools.cache
def _versions() -> tuple[tuple[str, str], ...]:
    # read once per process: importlib.metadata scans site-packages, and what is
    # installed does not change under a running interpreter
    import hfpc

    out = {"python": platform.python_version(), "hfpc": hfpc.__version__}
    for name in PACKAGES:
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            out[name] = "not installed"
    return tuple(out.items())


def scenario_metadata(scenario: Scenario) -> dict[str, dict[str, str]]:
    """The "scenario" (every parameter), "versions" and "run" metadata records."""
    params = {k: repr(v) if isinstance(v, float) else str(v) for k, v in scenario.to_dict().items()}
    run = {
        "seed": str(scenario.seed),
        "command": " ".join(sys.argv),
        "python_executable": sys.executable,
        "platform": platform.platform(),
    }
    return {"scenario": params, "versions": versions(), "run": run}


def arm_geometry(scenario: Scenario, plant: Plant) -> ArmGeometry:
    """What the 3-D scene draws of an episode: the plant's links (their number is the log's
    joints) and the scenario's wall face wall_x [m]."""
    return ArmGeometry(lengths=plant.lengths, wall_x=scenario.wall_x)


def open_episode_log(
    scenario: Scenario,
    plant: Plant,
    path: Path,
    overwrite: bool = False,
    *,
    context: foxglove.Context | None = None,
) -> EpisodeLog:
    """An EpisodeLog at ``path`` for ``scenario`` on ``plant`` (the episode's compiled scene),
    with its MJCF text attached as "model.xml" and its links drawn (:func:`arm_geometry`).

    context: the foxglove Context to log into (see :class:`EpisodeLog`).
    """
    return EpisodeLog(
        Path(path),
        arm_geometry(scenario, plant),
        metadata=scenario_metadata(scenario),
        attachments={"model.xml": plant.xml.encode("utf-8")},
        overwrite=overwrite,
        context=context,
    )
