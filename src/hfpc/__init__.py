"""hfpc: the hybrid force/position controller of the paper, in MuJoCo and on the paper's ideal plant.

The notebook API::

    from hfpc import preset, run_episode
    result = run_episode(preset("paper").with_overrides({"plant": "ideal"}))
"""

from __future__ import annotations

from typing import TYPE_CHECKING

__version__ = "0.1.0"

from hfpc.errors import ConfigError, EpisodeError, HfpcError, ModelError  # noqa: E402
from hfpc.presets import PRESETS, preset  # noqa: E402
from hfpc.scenario import Scenario  # noqa: E402

if TYPE_CHECKING:
    from hfpc.sim.episode import EpisodeResult, run_episode


def __getattr__(name: str) -> object:
    """run_episode and EpisodeResult on first use: importing hfpc (and so hfpc.control) must
    not import MuJoCo, which only the simulation needs."""
    if name in ("EpisodeResult", "run_episode"):
        from hfpc.sim import episode

        return getattr(episode, name)
    raise AttributeError(f"module 'hfpc' has no attribute {name!r}")


__all__ = [
    "PRESETS",
    "ConfigError",
    "EpisodeError",
    "EpisodeResult",
    "HfpcError",
    "ModelError",
    "Scenario",
    "__version__",
    "preset",
    "run_episode",
]
