"""Parameters of the hybrid force/position controller (paper Section 5 defaults)."""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from hfpc.errors import ConfigError, check_nonnegative, check_positive
from oracle.bound import K_BOUND
from oracle.dynamics import Array
from oracle.rbf import check_scale

DFORCE_MODES = ("model",)
"""Supported dF estimates; "model" = P H dq with the nominal stiffness (see
:mod:`oracle.law`)."""


def _ro(a: ArrayLike) -> Array:
    out = np.array(a, dtype=float, copy=True)
    out.setflags(write=False)
    return out


def _eq(a: object, b: object) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a_, b_ = np.asarray(a), np.asarray(b)
        return a_.shape == b_.shape and bool(np.array_equal(a_, b_))
    return a == b


@dataclass(frozen=True)
class HfpcParams:
    """Controller parameters; defaults are the paper's Section 5 values.

    lam [1/s] (> 0); kd [N m s/rad]: scalar (K_d = kd I) or a symmetric
    positive definite (n, n) matrix; gamma_w, gamma_phi (> 0) adaptation
    gains; n_centres N, centre_range c (centres uniform in [-c, c]^(3n+s)),
    sigma (> 0) RBF width in units of |y|^2, seed (>= 0) for the centres;
    stiffness [N/m]: the controller's NOMINAL kappa, P = [kappa, 0, ...] unless
    P is passed to the controller; phi0 (4,) initial phi_hat. Switches:
    use_model (h^), use_network (W^T zeta and (31)), use_bound (robust term
    and (32)), use_force_feedforward (tau_e). boundary_layer [rad/s] and
    phi_leakage (>= 0; 0 = literal paper); input_scale: None or (3n+s,)
    positive divisors of y; damping_mu [m/rad] (>= 0) for H+; dforce: how dF
    is estimated (only "model", see the module docstring).
    singular_sigma [m/rad] (>= 0; 0 = off): below this smallest singular value
    of H, H+ is the damped least-squares inverse H^T (H H^T + mu^2 I)^-1 with mu
    growing as sigma_min falls (:func:`oracle.projections.singular_damping`);
    above it the exact inverse. Default 0.02 m/rad: for the paper's arm
    (l1 = l2 = 0.432 m) sigma_min = l1 l2 |sin q2| / sigma_max with sigma_max ~ 0.96
    m/rad stretched and 0.43 folded, so 0.02 is q2 ~ 6 deg from stretched (tip within
    1.2 mm of full reach) or ~ 2.7 deg from folded; there 1/sigma_min = 50 rad/m already
    turns a 1 cm/s task-velocity error into 0.5 rad/s of dq_r, and the paper's task
    (|x| <= 0.79 m, sigma_min >= 0.16 m/rad) never comes near it.

    The learning law's modifications (0 = off, the literal paper), as the scenario
    fields of the same names: force_damping [N s/m] (the force row's lambda =
    kappa / force_damping), lam_force_dt (that lambda at most lam_force_dt / dt),
    robust_gain [N m s/rad] (the robust term's largest slope), w_leakage [1/s],
    force_filter [s] and stiffness_estimate [s] (:mod:`oracle.modifications`, with
    the wall at x1 = wall_x [m]); dt [s]: the sample time those two are discretised at.
    """

    lam: float = 100.0
    kd: float | Array = 200.0
    gamma_w: float = 10.0
    gamma_phi: float = 5.0
    n_centres: int = 10
    centre_range: float = 2.0
    sigma: float = 0.2
    seed: int = 0
    stiffness: float = 1e4
    phi0: Array = field(default_factory=lambda: np.zeros(K_BOUND))
    use_model: bool = True
    use_network: bool = True
    use_bound: bool = True
    use_force_feedforward: bool = True
    boundary_layer: float = 0.0
    phi_leakage: float = 0.0
    input_scale: Array | None = None
    damping_mu: float = 0.0
    dforce: Literal["model"] = "model"
    singular_sigma: float = 0.02
    force_damping: float = 0.0
    lam_force_dt: float = 0.0
    robust_gain: float = 0.0
    w_leakage: float = 0.0
    force_filter: float = 0.0
    stiffness_estimate: float = 0.0
    wall_x: float = 0.61
    dt: float = 0.001

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "lam", check_positive("lam", self.lam, "1/s"))
        set_(self, "kd", _check_kd(self.kd))
        for name in ("gamma_w", "gamma_phi", "centre_range", "sigma", "stiffness"):
            set_(self, name, check_positive(name, getattr(self, name)))
        for name in ("boundary_layer", "phi_leakage", "damping_mu", "singular_sigma", "force_damping",
                     "lam_force_dt", "robust_gain", "w_leakage", "force_filter", "stiffness_estimate"):
            set_(self, name, check_nonnegative(name, getattr(self, name)))
        for name, low in (("n_centres", 1), ("seed", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ConfigError(f"{name} must be an integer >= {low}, got {v!r}")
        phi0 = np.array(self.phi0, dtype=float, copy=True)
        if phi0.shape != (K_BOUND,) or not np.all(np.isfinite(phi0)):
            raise ConfigError(
                f"phi0 must be {K_BOUND} finite numbers, got {np.asarray(self.phi0).tolist()}"
            )
        set_(self, "phi0", _ro(phi0))
        for name in ("use_model", "use_network", "use_bound", "use_force_feedforward"):
            if not isinstance(getattr(self, name), bool):
                raise ConfigError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.input_scale is not None:
            scale = np.asarray(self.input_scale, dtype=float)
            set_(self, "input_scale", check_scale(scale, scale.size))
        if self.dforce not in DFORCE_MODES:
            raise ConfigError(f"dforce must be one of {DFORCE_MODES}, got {self.dforce!r}")

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, HfpcParams):
            return NotImplemented
        return all(_eq(getattr(self, f.name), getattr(other, f.name)) for f in fields(self))

    __hash__ = None  # type: ignore[assignment]


def _check_kd(kd: float | ArrayLike) -> float | Array:
    if np.ndim(kd) == 0:
        return check_positive("kd", kd, "N m s/rad")  # type: ignore[arg-type]
    K = np.array(kd, dtype=float, copy=True)
    ok = K.ndim == 2 and K.shape[0] == K.shape[1] and bool(np.all(np.isfinite(K)))
    ok = ok and np.allclose(K, K.T) and bool(np.all(np.linalg.eigvalsh(K) > 0))
    if not ok:
        raise ConfigError(
            f"kd must be a number > 0 or a symmetric positive definite square matrix "
            f"[N m s/rad], got {K.tolist()}"
        )
    return _ro(K)
