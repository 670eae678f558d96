"""Presets: the named scenarios, the only named variants every command accepts.

``paper`` holds Section 5 literally (15 s, kappa = 1e4 N/m, lambda = 100,
K_d = 200 I, Gamma_W = 10 I, Gamma_phi = 5 I, N = 10, sigma = 0.2, T_d
amplitude 80 N m, friction 5.3 / 2.4 N m s/rad), starting at rest with the
tip touching the wall at x2 = 0 with zero force (the paper gives no initial
state). Every other preset states its deviations from ``paper``.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Final

from hfpc.errors import ConfigError
from hfpc.model.files import SCENE3
from hfpc.scenario import Scenario

IMPROVED: Final[dict[str, Any]] = {
    "gamma_phi": 50.0,
    "lam": 200.0,
    "boundary_layer": 0.1,
    "phi_leakage": 0.001,
}
"""The former ``improved`` preset's deviations from ``paper`` (retired: it tuned the bound
and the gains around an inert network; 2.11 N late force RMS on MuJoCo, worse than
Raibert-Craig's 1.73 N, and 1573 N m peak torque). Kept for ``scripts/ablation.py`` and its
table in docs/learning.md; ``--set`` reproduces it on any preset."""

SIZED: Final[dict[str, Any]] = {
    "rbf_centres": "reference",
    "rbf_scale_force": 0.0,
    "n_centres": 50,
    "rbf_span": 15.0,
}
"""The network sized from the signals it sees: with these four changes (and a Gamma_W that
follows u) the paper's network is active at all (docs/learning.md, "Sizing the network")."""

LEARNING: Final[dict[str, Any]] = {
    "rbf_centres": "reference",
    "rbf_scale_force": 0.0,
    "rbf_span": 15.0,
    "sigma": 0.8,
    "gamma_w_dt": 0.7,
    "kd_dt": 0.45,
    "force_damping": 100.0,
    "lam_force_dt": 0.7,
    "robust_gain": 300.0,
    "w_leakage": 0.1,
    "force_filter": 0.01,
    "stiffness_estimate": 0.2,
}
"""The ``learning`` preset's deviations from ``paper``; REASONS says why each, and
docs/learning.md measures each one's effect, one change at a time."""

REASONS: Final[dict[str, str]] = {
    "rbf_centres": "centres on the path the episode visits (the nominal arm tracking the reference exactly), "
                   "not in [-2, 2]^7 where y never goes",
    "rbf_scale_force": "F by its mean (20 N): y's entries of comparable size; in newtons F dwarfs r, q, dq",
    "rbf_span": "the centres cover the paper's 15 s whatever the episode's length (the same network at "
                "300 s)",
    "sigma": "a width of 0.9 in the scaled y for the paper's 10 centres 0.6 apart along the path: the "
             "paper's 0.45 leaves gaps between them and feeds the state back through W^ d(zeta)/dy more "
             "(a 2e5 N/m wall, a nominal arm 0.3 times too light)",
    "gamma_w_dt": "Gamma_W from K_d, dt and the path's activations: g dt = 0.7 K_d, under the "
                  "adaptation loop's sampled limit g dt < K_d on any dt and network",
    "kd_dt": "K_d = 0.9 lambda_min(M^) / dt: under the r-loop's sampled limit 2, also for a nominal arm "
             "twice too heavy; a larger K_d allows a larger Gamma_W",
    "force_damping": "lambda_F = kappa / 100 N s/m (the paper's 100 1/s at its 1e4 N/m wall): a force error "
                     "asks the tip for the same velocity on any wall",
    "lam_force_dt": "lambda_F dt <= 0.7: the force row's sampled loop goes unstable near 1 on stiff walls",
    "robust_gain": "the bound's -beta r / |r| no steeper than 300 N m s/rad: a growing beta^ cannot push the "
                   "r-loop past its sampled limit",
    "w_leakage": "W^ decays at 0.1 1/s where no activation drives it: bounded over long runs and under "
                 "noise",
    "force_filter": "the force through a 10 ms observer that moves with the wall model: the noise in r (and "
                    "so in W^) filtered, no lag on the reference's motion",
    "stiffness_estimate": "kappa estimated online from F and the penetration: the law need not be told the "
                          "wall (forgetting 0.2 s)",
}
"""Why each of LEARNING's deviations (the docs' deviation table shows them)."""

REDUNDANT: Final[dict[str, Any]] = {
    "model": str(SCENE3),
    "boundary_layer": 0.01,
    "gamma_w_dt": 0.9,
    "robust_gain": 30.0,
}
"""The ``redundant`` preset's deviations from ``learning``: the paper's wall, force and position
references on the three-link arm (``models/arm3.xml``), redundancy hold (dq_s = 0);
REDUNDANT_REASONS says why each, docs/redundant.md measures them."""

REDUNDANT_REASONS: Final[dict[str, str]] = {
    "model": "the redundant arm: the paper's two links and a light third (4 kg at 0.25 m), n = 3 joints for "
             "the m = 2 task, so H- = I - H+ H is not zero",
    "boundary_layer": "the robust term -beta r / (|r| + 0.01 rad/s): with eps = 0 its switching in the "
                      "sampled loop keeps the self-motion's velocity error near 9e-3 rad/s (no task error "
                      "filters it, as x~ filters the task's)",
    "gamma_w_dt": "Gamma_W at 0.9 of the adaptation loop's limit (learning: 0.7): the light third link makes "
                  "lambda_min(M^) 5 times smaller than the two-link arm's (0.153 against 0.757 kg m^2 along "
                  "the path), and K_d with it; the faster adaptation takes the late force error from 0.1 "
                  "to 0.08 N",
    "robust_gain": "the robust term no steeper than 30 N m s/rad (learning: 300): with lambda_min(M^) = "
                   "0.153 kg m^2, 300 is 2 on its own in K dt / lambda_min, the sampled r-loop's limit, and "
                   "beta^ reaches it after about 90 s (the self-motion's error then grows to 1.7e-2 rad/s)",
}
"""Why each of REDUNDANT's deviations from ``learning``."""

PRESETS: Final[dict[str, Scenario]] = {
    "paper": Scenario(),
    "learning": Scenario(name="learning", **LEARNING),
    "redundant": Scenario(name="redundant", **{**LEARNING, **REDUNDANT}),
}


def preset(name: str) -> Scenario:
    """The named preset, or a ConfigError listing the names."""
    if name not in PRESETS:
        raise ConfigError(f"preset must be one of {', '.join(sorted(PRESETS))}, got {name!r}")
    return PRESETS[name]


MAX_TOML_BYTES: Final = 1024 * 1024
"""Largest scenario file read [bytes]: a scenario is a few dozen lines."""


def read_small_file(path: Path, what: str, limit: int = MAX_TOML_BYTES) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes, or a one-line ConfigError.

    A directory, a device (/dev/zero), a FIFO or a larger file is refused without reading
    it: the size is checked on the open file, and at most limit + 1 bytes are read.
    """
    import stat

    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise ConfigError(f"{what} not found: {path}") from None
    except (OSError, ValueError) as exc:
        why = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise ConfigError(f"{what} cannot be opened: {path} ({why})") from None
    st = os.fstat(fd)
    if not stat.S_ISREG(st.st_mode):
        os.close(fd)
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise ConfigError(f"{what} must be a regular file, got {path} ({kind})")
    with os.fdopen(fd, "rb") as f:
        if st.st_size > limit:
            raise ConfigError(f"{what} must be at most {limit} bytes, got {path} ({st.st_size} bytes)")
        try:
            data = f.read(limit + 1)
        except OSError as exc:
            raise ConfigError(f"{what} cannot be read: {path} ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise ConfigError(f"{what} must be at most {limit} bytes, got {path} (it grew while read)")
    return data


def load_toml(path: Path, base: Scenario) -> Scenario:
    """``base`` with the ``key = value`` lines of a TOML file; ``preset = "name"`` picks the base."""
    import tomllib

    path = Path(path)
    raw = read_small_file(path, "scenario file")
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"scenario file {path} is not valid TOML: {' '.join(str(exc).split())}") from None
    except RecursionError:
        raise ConfigError(f"scenario file {path} is nested too deeply") from None
    base_name = data.pop("preset", None)
    if base_name is not None and not isinstance(base_name, str):
        raise ConfigError(f"scenario file {path}: preset must be a string, got {base_name!r}")
    scenario = preset(base_name) if base_name is not None else base
    for key, value in data.items():
        if isinstance(value, dict):
            raise ConfigError(f"scenario file {path}: tables are not allowed, got [{key}]")
        if isinstance(value, list):
            raise ConfigError(f"scenario file {path}: {key} must be a single value, got a list")
    return scenario.with_overrides(data)
