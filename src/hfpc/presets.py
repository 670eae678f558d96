"""Presets: the named scenarios, the only named variants every command accepts.

``paper`` holds Section 5 literally (15 s, kappa = 1e4 N/m, lambda = 100,
K_d = 200 I, Gamma_W = 10 I, Gamma_phi = 5 I, N = 10, sigma = 0.2, T_d
amplitude 80 N m, friction 5.3 / 2.4 N m s/rad), starting at rest with the
tip touching the wall at x2 = 0 with zero force (the paper gives no initial
state). Every other preset states its deviations from ``paper``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Final

from hfpc.errors import ConfigError
from hfpc.scenario import Scenario

IMPROVED: Final[dict[str, Any]] = {
    "gamma_phi": 50.0,
    "lam": 200.0,
    "boundary_layer": 0.1,
    "phi_leakage": 0.001,
}
"""The ``improved`` preset's deviations from ``paper`` (each measured on its own, see README)."""

PRESETS: Final[dict[str, Scenario]] = {
    "paper": Scenario(),
    "improved": Scenario(name="improved", **IMPROVED),
}


def preset(name: str) -> Scenario:
    """The named preset, or a ConfigError listing the names."""
    if name not in PRESETS:
        raise ConfigError(f"preset must be one of {', '.join(sorted(PRESETS))}, got {name!r}")
    return PRESETS[name]


def load_toml(path: Path, base: Scenario) -> Scenario:
    """``base`` with the ``key = value`` lines of a TOML file; ``preset = "name"`` picks the base."""
    import tomllib

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"scenario file not found: {path}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"scenario file {path} is not valid TOML: {exc}") from None
    base_name = data.pop("preset", None)
    scenario = preset(str(base_name)) if base_name is not None else base
    for key, value in data.items():
        if isinstance(value, dict):
            raise ConfigError(f"scenario file {path}: tables are not allowed, got [{key}]")
    return scenario.with_overrides(data)
