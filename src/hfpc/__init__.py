"""hfpc: the hybrid force/position controller of the paper, in MuJoCo and on the paper's ideal plant.

The notebook API::

    from hfpc import preset
    from hfpc.sim.episode import run_episode
    result = run_episode(preset("paper").with_overrides({"plant": "ideal"}))

Importing ``hfpc`` (and so ``hfpc.control``) does not import MuJoCo: only the
simulation needs it.
"""

from __future__ import annotations

__version__ = "0.1.0"

from hfpc.errors import ConfigError, EpisodeError, HfpcError, ModelError  # noqa: E402
from hfpc.presets import PRESETS, preset  # noqa: E402
from hfpc.scenario import Scenario  # noqa: E402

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
