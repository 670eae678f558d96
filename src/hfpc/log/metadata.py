"""Open the EpisodeLog of a scenario: its metadata records and the MJCF attachment."""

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


def open_episode_log(
    scenario: Scenario,
    model_xml: str,
    path: Path,
    overwrite: bool = False,
    *,
    geometry: ArmGeometry | None = None,
    context: foxglove.Context | None = None,
) -> EpisodeLog:
    """An EpisodeLog at ``path`` for ``scenario``, with the MJCF text attached as "model.xml".

    geometry: what the 3-D scene draws; default the paper's links with the scenario's wall_x.
    context: the foxglove Context to log into (see :class:`EpisodeLog`).
    """
    geom = geometry if geometry is not None else ArmGeometry(wall_x=scenario.wall_x)
    return EpisodeLog(
        Path(path),
        geom,
        metadata=scenario_metadata(scenario),
        attachments={"model.xml": model_xml.encode("utf-8")},
        overwrite=overwrite,
        context=context,
    )
