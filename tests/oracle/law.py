"""The hybrid force/position control law (19)-(32) with RBF and adaptive bound, in matrix form.

The oracle of :mod:`hfpc.control.law`: general n >= m >= s, any full-row-rank P,
scalar or matrix K_d, phi0, the damped H+ near a singularity; arrays everywhere.

Sign conventions: the plant is ``M ddq + C dq + F_e + G + T_d = tau - tau_e``
(1), ``tau_e = H^T Fbar`` being the joint torque of the contact force
(F > 0 pushes into the wall). No simulator is imported here: the controller
sees the plant only through :class:`oracle.dynamics.Dynamics`.

dF estimate, ``dforce = "model"``: the paper does not say how dF in (19) and
in dv_f is obtained. We use the model value ``dF = P dx = P H dq`` with the
controller's NOMINAL stiffness in P. Then r of (19) equals ``dq - dq_r``, and
``ddq_r`` is the exact time derivative of ``dq_r`` whenever the force obeys
``F = P (x - x_c)`` with that P; ``h_hat = M^ ddq_r + C^ dq_r + G^`` is then
the paper's h^ (its Z term is what d(H+), d(H-) contribute to ddq_r).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, fields, replace

import numpy as np
from numpy.typing import ArrayLike

from hfpc.errors import ConfigError, check_finite, check_positive
from oracle.bound import K_BOUND, AdaptiveBound
from oracle.dynamics import Array, Dynamics
from oracle.modifications import ForceObserver, StiffnessEstimate
from oracle.params import DFORCE_MODES, HfpcParams
from oracle.projections import (
    check_full_row_rank,
    force_projections,
    jacobian_projections,
    sigma_min,
    singular_damping,
)
from oracle.rbf import RbfNetwork
from oracle.references import Reference, check_reference_sizes

__all__ = [
    "DFORCE_MODES",
    "Command",
    "Diagnostics",
    "HfpcParams",
    "HybridForcePositionController",
    "Observation",
]


def _ro(a: ArrayLike, copy: bool = False) -> Array:
    out = np.array(a, dtype=float, copy=True) if copy else np.asarray(a, dtype=float)
    out.setflags(write=False)
    return out


@dataclass(frozen=True, eq=False)
class Observation:
    """What the controller measures at time t [s]: q [rad], dq [rad/s] (n,),
    force (s,) contact force [N], positive pushing into the wall. Copied and
    stored read-only (so simulator buffers can be passed in directly)."""

    t: float
    q: Array
    dq: Array
    force: Array

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", check_finite("t", self.t, "s"))
        for name in ("q", "dq", "force"):
            a = _ro(getattr(self, name), copy=True)
            if a.ndim != 1 or not np.all(np.isfinite(a)):
                raise ConfigError(f"{name} must be a 1-D finite array, got {a.tolist()}")
            object.__setattr__(self, name, a)
        if self.q.shape != self.dq.shape:
            raise ConfigError(f"dq must have shape {self.q.shape} like q, got {self.dq.shape}")


@dataclass(frozen=True, eq=False)
class Diagnostics:
    """Internals of one command (arrays read-only).

    r, dq_r [rad/s], ddq_r [rad/s^2] (n,); h_hat, nn_out, robust, tau_e
    [N m] (n,): the applied terms (zero when switched off); beta_hat [N m];
    zeta_max: largest RBF activation; w_norm: Frobenius |W^|; lyapunov:
    candidate (33) evaluated with W* = 0 and phi* = 0, i.e.
    ``r^T M^ r / 2 + |W^|^2 / (2 gamma_w) + |phi^|^2 / (2 gamma_phi)``; those
    are the true values only for the exact-model, disturbance-free plant, so
    this is that case's Lyapunov function [J]. force_error F~ (s,) [N],
    x_error x~ (m,) [m], x (m,) [m], dforce (s,) estimated dF [N/s],
    sigma_min: smallest singular value of H [m/rad]; singular: sigma_min <
    singular_sigma, so H+ was the damped least-squares inverse with damping
    ``damping`` [m/rad] (see :func:`oracle.projections.singular_damping`).
    force_measured, force_used (s,) [N]: the reading and what the law used of it
    (the observer's); kappa [N/m]: the stiffness in P; lam_force [1/s]: the force
    row's lambda. dq_s (n,) [rad/s]: the joint reference used; null_error (n,) [rad/s]:
    H- (dq - dq_s), r's part in the null space of H.
    """

    r: Array
    dq_r: Array
    ddq_r: Array
    h_hat: Array
    nn_out: Array
    robust: Array
    tau_e: Array
    beta_hat: float
    zeta_max: float
    w_norm: float
    lyapunov: float
    force_error: Array
    x_error: Array
    x: Array
    dforce: Array
    sigma_min: float
    singular: bool = False
    damping: float = 0.0
    force_measured: Array = field(default_factory=lambda: np.zeros(1))
    force_used: Array = field(default_factory=lambda: np.zeros(1))
    kappa: float = 0.0
    lam_force: float = 0.0
    dq_s: Array = field(default_factory=lambda: np.zeros(0))
    null_error: Array = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        for name in _DIAG_ARRAYS:
            object.__setattr__(self, name, _ro(getattr(self, name)))


_DIAG_ARRAYS = tuple(f.name for f in fields(Diagnostics) if f.type == "Array")


@dataclass(frozen=True, eq=False)
class Command:
    """Joint torque tau (n,) [N m], diagnostics, and the adaptive-state rates
    dW (N, n) and dphi (4,) that :meth:`HybridForcePositionController.advance`
    integrates."""

    tau: Array
    diagnostics: Diagnostics
    dW: Array
    dphi: Array

    def __post_init__(self) -> None:
        for name in ("tau", "dW", "dphi"):
            object.__setattr__(self, name, _ro(getattr(self, name)))


class HybridForcePositionController:
    """Control law (29) with updates (31)-(32) for any Dynamics and Reference.

    P: (s, m) force-selection/stiffness matrix with full row rank; default
    ``[[stiffness, 0, ..., 0]]`` (s = 1, force along x1). :meth:`command` is
    pure; :meth:`advance` is the only method that moves the adaptive state.
    joint_reference: None, or ``(q, dq) -> (dq_s, ddq_s)`` (:mod:`oracle.redundancy`), whose
    values replace the reference's dq_s and ddq_s (a state-dependent joint reference).
    """

    def __init__(
        self,
        params: HfpcParams,
        dynamics: Dynamics,
        reference: Callable[[float], Reference],
        P: ArrayLike | None = None,
        joint_reference: Callable[[Array, Array], tuple[Array, Array]] | None = None,
    ) -> None:
        n, m = int(dynamics.n), int(dynamics.m)
        if not 1 <= m <= n:
            raise ConfigError(f"dynamics must have 1 <= m <= n, got m={m}, n={n}")
        if P is None:
            P = np.zeros((1, m))
            P[0, 0] = params.stiffness
        self.params = params
        self.dynamics = dynamics
        self.reference = reference
        self.joint_reference = joint_reference
        self.P = check_full_row_rank("P", P, cols=m)
        s = self.P.shape[0]
        self.n, self.m, self.s = n, m, s
        self.P_pinv, self.P_null = force_projections(self.P)
        self.P_unit = _ro(self.P / np.linalg.norm(self.P, axis=1, keepdims=True))
        kd = params.kd
        if isinstance(kd, np.ndarray) and kd.shape != (n, n):
            raise ConfigError(f"kd must be a number or a ({n}, {n}) matrix, got shape {kd.shape}")
        self.Kd = _ro(kd if isinstance(kd, np.ndarray) else kd * np.eye(n))
        scale = params.input_scale
        if scale is not None and scale.shape != (3 * n + s,):
            raise ConfigError(
                f"input_scale must be None or {3 * n + s} numbers (3n+s), got {scale.size}"
            )
        self.network = RbfNetwork.random(
            params.n_centres, 3 * n + s, params.centre_range, params.sigma,
            np.random.default_rng(params.seed), scale,
        )
        self.bound = AdaptiveBound(params.gamma_phi, params.boundary_layer, params.phi_leakage,
                                   params.robust_gain)
        check_reference_sizes(reference, m, s, n)
        if s != 1 and (params.force_filter > 0.0 or params.stiffness_estimate > 0.0):
            raise ConfigError(f"force_filter and stiffness_estimate need s = 1 (one force), got s = {s}")
        self._W = np.zeros((params.n_centres, n))
        self._phi = np.array(params.phi0, dtype=float)
        self._new_wall_state()

    def _new_wall_state(self) -> None:
        p = self.params
        share = (lambda tau: 1.0 - math.exp(-p.dt / tau) if tau > 0.0 else 0.0)  # noqa: E731
        self.observer = ForceObserver(share(p.force_filter)) if p.force_filter > 0.0 else None
        self.stiffness = (StiffnessEstimate(share(p.stiffness_estimate), float(np.linalg.norm(self.P)))
                          if p.stiffness_estimate > 0.0 else None)  # fmt: skip

    @property
    def W(self) -> Array:
        """Copy of the RBF weights W^ (N, n)."""
        return self._W.copy()

    @property
    def phi(self) -> Array:
        """Copy of the bound parameters phi^ (4,)."""
        return self._phi.copy()

    def reset(self) -> None:
        """W^ = 0, phi^ = phi0, the observer and the stiffness estimate as new."""
        self._W = np.zeros_like(self._W)
        self._phi = np.array(self.params.phi0, dtype=float)
        self._new_wall_state()

    def state_dict(self) -> dict[str, Array]:
        """The adaptive state, as copies: {"W": (N, n), "phi": (4,)}."""
        return {"W": self.W, "phi": self.phi}

    def load_state(self, state: Mapping[str, ArrayLike]) -> None:
        """Restore a :meth:`state_dict`."""
        W = np.array(state["W"], dtype=float)
        phi = np.array(state["phi"], dtype=float)
        for name, a, shape in (("W", W, self._W.shape), ("phi", phi, self._phi.shape)):
            if a.shape != shape or not np.all(np.isfinite(a)):
                raise ConfigError(f"{name} must be a finite array of shape {shape}, got {a.shape}")
        self._W, self._phi = W, phi

    def advance(self, cmd: Command, dt: float) -> None:
        """One explicit Euler step of (31)-(32): W^ += dt dW, phi^ += dt dphi, W^ first
        decayed by exp(-w_leakage dt) if the network is on; the observer and the stiffness
        estimate take the step."""
        dt = check_positive("dt", dt, "s")
        leak = self.params.w_leakage if self.params.use_network else 0.0  # a W^ not in use stays
        self._W = math.exp(-leak * dt) * self._W + dt * cmd.dW
        self._phi = self._phi + dt * cmd.dphi
        d = cmd.diagnostics
        pen = float(d.x[0]) - self.params.wall_x
        if self.observer is not None:
            self.observer.advance(float(d.force_used[0]), pen)
        if self.stiffness is not None:
            self.stiffness.add(float(d.force_measured[0]), pen)

    def command(self, obs: Observation) -> Command:
        """Torque (29) for one observation; does not change the adaptive state."""
        p = self.params
        lam = p.lam
        q, dq, F = obs.q, obs.dq, obs.force
        if q.shape != (self.n,) or F.shape != (self.s,):
            raise ConfigError(
                f"obs must have q, dq of shape ({self.n},) and force of shape "
                f"({self.s},), got {q.shape} and {F.shape}"
            )
        ref = self.reference(obs.t)
        if self.joint_reference is not None:
            dq_s, ddq_s = self.joint_reference(q, dq)
            ref = replace(ref, dq_s=dq_s, ddq_s=ddq_s)
        T = self.dynamics.terms(q, dq)
        H = T.H
        F_meas = F
        P = self.P if self.stiffness is None else self.stiffness.value() * self.P_unit
        kappa = float(np.linalg.norm(P))
        Pp, Pm = force_projections(P)
        if self.observer is not None:
            F = np.array([self.observer.force(float(F[0]), float(T.x[0]) - p.wall_x, kappa)])
        lam_f = kappa / p.force_damping if p.force_damping > 0.0 else lam
        if p.lam_force_dt > 0.0:
            lam_f = min(lam_f, p.lam_force_dt / p.dt)
        smin = sigma_min(H)
        mu, dmu2 = singular_damping(H, T.dH, smin, p.singular_sigma, p.damping_mu)
        Hp, Hm, dHp, dHm = jacobian_projections(H, T.dH, mu, dmu2)
        dx = H @ dq
        F_err = F - ref.F_s
        x_err = T.x - ref.x_s
        v_f = ref.dF_s - lam_f * F_err
        v_x = ref.dx_s - lam * x_err
        u = Pp @ v_f + Pm @ v_x
        dq_r = Hp @ u + Hm @ ref.dq_s
        dF = P @ dx  # dforce == "model"
        r = Hp @ (Pp @ (dF - v_f) + Pm @ (dx - v_x)) + Hm @ (dq - ref.dq_s)
        dv_f = ref.ddF_s - lam_f * (dF - ref.dF_s)
        dv_x = ref.ddx_s - lam * (dx - ref.dx_s)
        du = Pp @ dv_f + Pm @ dv_x
        ddq_r = dHp @ u + Hp @ du + dHm @ ref.dq_s + Hm @ ref.ddq_s
        zero = np.zeros(self.n)
        h_hat = T.M @ ddq_r + T.C @ dq_r + T.G if p.use_model else zero
        y = np.concatenate((r, F, q, dq))
        zeta = self.network.activations(y)
        nn_out = self.network.output(self._W, zeta) if p.use_network else zero
        Q = self.bound.regressor(dq)
        beta = self.bound.beta(self._phi, Q)
        robust = self.bound.robust_term(beta, r) if p.use_bound else zero
        tau_e = H.T @ (self.P_unit.T @ F) if p.use_force_feedforward else zero
        tau = tau_e + h_hat - self.Kd @ r + nn_out + robust
        if p.use_network:
            dW = RbfNetwork.weight_rate(zeta, r, p.gamma_w)
        else:
            dW = np.zeros_like(self._W)
        dphi = self.bound.rate(self._phi, Q, r) if p.use_bound else np.zeros(K_BOUND)
        w_sq = float(np.sum(self._W * self._W))
        lyap = 0.5 * float(r @ T.M @ r) + 0.5 * w_sq / p.gamma_w
        lyap += 0.5 * float(self._phi @ self._phi) / p.gamma_phi
        diag = Diagnostics(
            r=r, dq_r=dq_r, ddq_r=ddq_r, h_hat=h_hat, nn_out=nn_out, robust=robust,
            tau_e=tau_e, beta_hat=beta, zeta_max=float(zeta.max()),
            w_norm=math.sqrt(w_sq), lyapunov=lyap, force_error=F_err, x_error=x_err,
            x=T.x.copy(), dforce=dF, sigma_min=smin,
            singular=smin < p.singular_sigma, damping=mu, force_measured=F_meas, force_used=F,
            kappa=kappa, lam_force=lam_f, dq_s=ref.dq_s, null_error=Hm @ (dq - ref.dq_s),
        )
        return Command(tau=tau, diagnostics=diag, dW=dW, dphi=dphi)
