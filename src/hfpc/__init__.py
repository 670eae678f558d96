"""hfpc: the hybrid force/position controller of the paper, in MuJoCo and on the paper's ideal plant.

The notebook API::

    from hfpc import preset
    from hfpc.sim.episode import run_episode
    result = run_episode(preset("paper").with_overrides({"plant": "ideal"}))

Importing ``hfpc`` (and so ``hfpc.control``) does not import MuJoCo: only the
simulation needs it. The names below are loaded when first used, so that ``hfpc``'s
command line holds Ctrl-C from its first milliseconds on (:func:`hfpc.cli.main`).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_EXPORTS = {
    "ConfigError": "hfpc.errors", "EpisodeError": "hfpc.errors", "HfpcError": "hfpc.errors",
    "ModelError": "hfpc.errors", "PRESETS": "hfpc.presets", "preset": "hfpc.presets",
    "Scenario": "hfpc.scenario",
}  # fmt: skip

if TYPE_CHECKING:
    from hfpc.errors import ConfigError, EpisodeError, HfpcError, ModelError
    from hfpc.presets import PRESETS, preset
    from hfpc.scenario import Scenario


def __getattr__(name: str) -> Any:
    if name in _EXPORTS:
        return getattr(import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'hfpc' has no attribute {name!r}")


__all__ = [
    "PRESETS",
    "ConfigError",
    "EpisodeError",
    "HfpcError",
    "ModelError",
    "Scenario",
    "__version__",
    "preset",
]
