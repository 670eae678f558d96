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
"""The former ``improved`` preset's deviations from ``paper`` (retired: it tuned the bound
and the gains around an inert network; 2.11 N late force RMS on MuJoCo, worse than
Raibert-Craig's 1.73 N, and 1573 N m peak torque). Kept for ``scripts/ablation.py`` and
``docs/ablation.md``; ``--set`` reproduces it on any preset."""

LEARNING: Final[dict[str, Any]] = {
    "gamma_w": 1.0e4,  # W^ must follow an 80 N m torque turning at 2 rad/s within the first second
    "rbf_centres": "reference",  # centres on the path the episode visits, not in [-2, 2]^7
    "rbf_scale_force": 0.0,  # F by its mean (20 N): y's entries of comparable size
    "n_centres": 50,  # 10 points on that path are 0.6 apart (scaled): too coarse for sigma = 0.2
    "rbf_span": 15.0,  # the centres cover the paper's 15 s whatever the duration (same network at 60 s)
}
"""The ``learning`` preset's deviations from ``paper``: the network sized from the signals
(README, "Making the network learn": each one's reason and measured effect). The paper's
sigma = 0.2 stays: in the scaled y it is a width of 0.45 against a centre spacing of 0.12
(about 3.8 spacings); ``rbf_width`` (sigma from the spacing) was measured and not kept."""

PRESETS: Final[dict[str, Scenario]] = {
    "paper": Scenario(),
    "learning": Scenario(name="learning", **LEARNING),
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
