"""hfpc: the hybrid force/position controller of the paper, in MuJoCo and on the paper's ideal plant.

The notebook API::

    from hfpc import preset, run_episode
    result = run_episode(preset("paper").with_overrides({"plant": "ideal"}))
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from hfpc.errors import ConfigError, EpisodeError, HfpcError, ModelError

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "EpisodeError",
    "EpisodeResult",
    "HfpcError",
    "ModelError",
    "PRESETS",
    "Scenario",
    "__version__",
    "preset",
    "run_episode",
]

if TYPE_CHECKING:
    from hfpc.scenario import PRESETS, Scenario, preset
    from hfpc.sim.episode import EpisodeResult, run_episode

_LAZY = {
    "PRESETS": "hfpc.scenario",
    "Scenario": "hfpc.scenario",
    "preset": "hfpc.scenario",
    "EpisodeResult": "hfpc.sim.episode",
    "run_episode": "hfpc.sim.episode",
}


def __getattr__(name: str) -> Any:
    """Import the simulation stack (MuJoCo, Pinocchio) only when it is used."""
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'hfpc' has no attribute {name!r}")
