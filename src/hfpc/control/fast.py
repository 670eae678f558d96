"""The control law (19)-(32) for the paper's case, in plain floats (a few us per step).

:class:`hfpc.control.law.HybridForcePositionController` is the readable,
general reference ("oracle"): any n >= m >= s, any P, any Dynamics. This
module specialises it to the case the paper and the project run:

- n = m = 2 joints and task coordinates, s = 1 force direction,
  ``P = [kappa, 0]`` (kappa > 0), so ``P+ = [1/kappa, 0]^T``, ``P- = diag(0, 1)``;
- H square and invertible, undamped (``damping_mu = 0``): ``H+ = H^-1``,
  ``H- = 0``, ``d(H+)/dt = -H^-1 dH H^-1``. Near a singularity, where the
  oracle switches to its damped least-squares inverse (``sigma_min(H) <
  singular_sigma``), the step is delegated to an internal oracle with the same
  parameters and state (rare, slow, identical by construction);
- the nominal model is the closed-form :class:`hfpc.fastnominal.TwoLinkNominal`
  (parameters read from the same Pinocchio model).

It has the same observable behaviour (a test compares tau, diagnostics and the
adaptive state step by step), the same :class:`HfpcParams` (switches,
boundary layer, leakage, input scale) and the same RBF centres (built by
:meth:`RbfNetwork.random` with the same seed, so the same Generator draws).

Two entry points:

- ``command(obs) -> Command`` and ``advance(cmd, dt)``: drop-in for the oracle;
- ``compute(t, q1, q2, dq1, dq2, F) -> (tau1, tau2)``: no arrays, no
  validation; it stores a :class:`FastStep` in ``self.last``, which
  ``advance_last(dt)`` integrates and ``diagnostics()`` turns into a
  :class:`Diagnostics`. A caller that evaluates the law several times per
  physics step (MuJoCo's callback with RK4) keeps the step it wants and passes
  it explicitly: ``advance_last(dt, step)``.

No simulator is imported here.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import fields
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from hfpc.control.bound import K_BOUND
from hfpc.control.law import Command, Diagnostics, HybridForcePositionController, Observation
from hfpc.control.params import HfpcParams
from hfpc.control.projections import check_full_row_rank, force_projections
from hfpc.control.rbf import RbfNetwork
from hfpc.control.references import PaperReference, Reference, check_reference_sizes
from hfpc.dynamics import Array, Dynamics
from hfpc.errors import ConfigError, ModelError, check_positive
from hfpc.fastnominal import TwoLinkNominal

__all__ = ["FastPaperController", "FastStep", "fast_nominal", "make_fast"]

KNOWN_PARAMS = frozenset((
    "lam", "kd", "gamma_w", "gamma_phi", "n_centres", "centre_range", "sigma", "seed",
    "stiffness", "phi0", "use_model", "use_network", "use_bound", "use_force_feedforward",
    "boundary_layer", "phi_leakage", "input_scale", "damping_mu", "dforce", "singular_sigma",
))
"""The HfpcParams fields this twin implements; any other field makes it refuse (ConfigError),
so a new option falls back to the general controller until the fast path learns it."""

_new_step = tuple.__new__  # FastStep._make without its classmethod layer

UNDERFLOW_EXPONENT = 760.0
"""If every squared distance / sigma exceeds this, every zeta_i = exp(-that) is
exactly 0.0 in IEEE double (exp underflows below about -745.13); the margin
covers rounding in the distance."""


class FastStep(NamedTuple):
    """Everything one evaluation of the law produced, in plain floats.

    tau [N m]; r, dq_r [rad/s]; ddq_r [rad/s^2]; h_hat, nn_out, robust, tau_e
    [N m] (zero when switched off); beta_hat [N m]; zeta_max; w_norm;
    lyapunov [J]; force_error [N]; x_error, x [m]; dforce [N/s]; sigma_min
    [m/rad]; dphi: rates of (32) (4,); zeta: activations (N,) or None when
    they are all exactly zero (then dW = 0 too); x_s1, x_s2 [m], F_s [N]: the
    reference at t (so a caller needs not evaluate it again); singular,
    damping [m/rad]: the oracle's near-singular flag and damping mu; dW: the
    weight rates (N, 2) when the step was delegated to the oracle, else None
    (then they are ``-gamma_w zeta r^T``).
    """

    t: float
    tau1: float
    tau2: float
    r1: float
    r2: float
    dq_r1: float
    dq_r2: float
    ddq_r1: float
    ddq_r2: float
    h_hat1: float
    h_hat2: float
    nn_out1: float
    nn_out2: float
    robust1: float
    robust2: float
    tau_e1: float
    tau_e2: float
    beta_hat: float
    zeta_max: float
    w_norm: float
    lyapunov: float
    force_error: float
    x_error1: float
    x_error2: float
    x1: float
    x2: float
    dforce: float
    sigma_min: float
    dphi: tuple[float, float, float, float]
    zeta: Array | None
    x_s1: float
    x_s2: float
    F_s: float
    singular: bool = False
    damping: float = 0.0
    dW: Array | None = None


def fast_nominal(dynamics: object) -> TwoLinkNominal:
    """The closed-form model of a Dynamics: itself if it is a TwoLinkNominal, else
    read from a Pinocchio-based one (``.model``, ``.params.tip_frame``, e.g.
    :class:`hfpc.nominal.PinocchioArm`). Raises ModelError otherwise."""
    if isinstance(dynamics, TwoLinkNominal):
        return dynamics
    model = getattr(dynamics, "model", None)
    tip = getattr(getattr(dynamics, "params", None), "tip_frame", None)
    if model is None or not isinstance(tip, str):
        raise ModelError(
            f"no closed-form model for {type(dynamics).__name__}: want a TwoLinkNominal "
            "or a Pinocchio-based Dynamics with .model and .params.tip_frame"
        )
    return TwoLinkNominal.from_pinocchio(model, tip)


def make_fast(controller: object) -> FastPaperController | None:
    """A FastPaperController equivalent to ``controller`` (a
    HybridForcePositionController, state included), or None if its case is
    not covered (then the caller keeps the general one)."""
    try:
        return FastPaperController.from_controller(controller)
    except (ConfigError, ModelError):
        return None


class FastPaperController:
    """Control law (29) with updates (31)-(32), n = m = 2, s = 1, square H.

    params: as for the oracle (``damping_mu`` must be 0). nominal: the
    closed-form model. reference: any ``t -> Reference`` (a PaperReference is
    evaluated inline, without arrays). P: None (``[[stiffness, 0]]``) or
    ``[[p, 0]]`` with p > 0 [N/m]. singular_dynamics: the model the delegated
    near-singular steps use (default ``nominal``; :meth:`from_controller` passes
    the oracle's own, so those steps are bit-identical to it). Raises
    ConfigError for anything else.
    """

    def __init__(
        self,
        params: HfpcParams,
        nominal: TwoLinkNominal,
        reference: Callable[[float], Reference],
        P: ArrayLike | None = None,
        singular_dynamics: Dynamics | None = None,
    ) -> None:
        unknown = {f.name for f in fields(params)} - KNOWN_PARAMS
        if unknown:  # a parameter added to HfpcParams after this twin was written
            raise ConfigError(f"the fast path does not know HfpcParams fields {sorted(unknown)}")
        if params.damping_mu != 0.0:
            raise ConfigError(f"the fast path needs damping_mu = 0 (H+ = H^-1), got {params.damping_mu!r}")
        if params.dforce != "model":
            raise ConfigError(f"the fast path supports dforce 'model' only, got {params.dforce!r}")
        Pm = check_full_row_rank("P", [[params.stiffness, 0.0]] if P is None else P, cols=2)
        if Pm.shape != (1, 2) or Pm[0, 1] != 0.0 or not Pm[0, 0] > 0.0:
            raise ConfigError(f"the fast path needs P = [[p, 0]] with p > 0, got {Pm.tolist()}")
        check_reference_sizes(reference, 2, 1, 2)
        self.params = params
        self.dynamics = nominal
        self.reference = reference
        self.P = Pm
        self.n, self.m, self.s = 2, 2, 1
        # P+ as the oracle computes it (P^T (P P^T)^-1), so both use the same float
        self._kappa = float(Pm[0, 0])
        self._pp = float(force_projections(Pm).P_pinv[0, 0])
        kd = params.kd
        if isinstance(kd, np.ndarray):
            if kd.shape != (2, 2):
                raise ConfigError(f"kd must be a number or a (2, 2) matrix, got shape {kd.shape}")
            self._kd: tuple[float, float, float, float] | None = (
                float(kd[0, 0]), float(kd[0, 1]), float(kd[1, 0]), float(kd[1, 1]))
            self._kd_scalar = 0.0
        else:
            self._kd, self._kd_scalar = None, float(kd)
        scale = params.input_scale
        if scale is not None and scale.shape != (7,):
            raise ConfigError(f"input_scale must be None or 7 numbers (3n+s), got {scale.size}")
        # same centres as the oracle: same seed, same draw order
        self.network = RbfNetwork.random(
            params.n_centres, 7, params.centre_range, params.sigma,
            np.random.default_rng(params.seed), scale,
        )
        centres = self.network.centres
        c_sq = np.einsum("ij,ij->i", centres, centres)
        # -|y - c_i|^2 / sigma = [2 c_i, -|c_i|^2, -1] . [y, 1, |y|^2] / sigma: one product
        self._exponent_rows = np.hstack(
            [2.0 * centres, -c_sq[:, None], -np.ones((params.n_centres, 1))]
        ) / params.sigma
        self._underflow_gap_sq = UNDERFLOW_EXPONENT * params.sigma  # see compute
        self._c_max = float(np.sqrt(np.max(c_sq)))
        self._scale = None if scale is None else tuple(float(v) for v in scale)
        self._paper: tuple[float, float, float, float, float, float, float] | None = None
        self._x1e = 0.0
        if isinstance(reference, PaperReference):
            ref = reference
            fa = ref.f0 * ref.a
            # (w, f0, x2_final, tau, f0 a, f0 a w, f0 a w w): the products PaperReference
            # evaluates left to right, so the floats are identical
            self._paper = (ref.w, ref.f0, ref.x2_final, ref.tau, fa, fa * ref.w, fa * ref.w * ref.w)
            self._x1e = ref.x1e
        # the general law, for the steps near a singularity (damped H+)
        self._oracle = HybridForcePositionController(
            params, nominal if singular_dynamics is None else singular_dynamics, reference, Pm
        )
        self._singular_sigma = params.singular_sigma * (1.0 + 1e-9)  # the oracle decides ties
        self._eval = nominal.eval
        # params read once per compute (one unpack instead of ten attribute loads)
        self._consts = (
            params.lam, params.use_model, params.use_network, params.use_bound,
            params.use_force_feedforward, params.boundary_layer, params.gamma_phi,
            params.phi_leakage, params.gamma_w,
        )
        # the other constants compute reads every call, in one tuple
        self._law = (
            self._kappa, self._pp, self._x1e, self._singular_sigma, self._c_max,
            self._underflow_gap_sq, self._kd_scalar,
        )  # fmt: skip
        self._W = np.zeros((params.n_centres, 2))
        self._w_sq = 0.0
        self._phi = tuple(float(v) for v in params.phi0)
        self.last: FastStep | None = None

    @classmethod
    def from_controller(cls, controller: object) -> FastPaperController:
        """The fast equivalent of a HybridForcePositionController (its params,
        reference, P, nominal model and current adaptive state)."""
        # exactly the oracle: a subclass may change the law, which this twin would not follow
        if type(controller) is not HybridForcePositionController:
            raise ConfigError(
                f"the fast path replaces a HybridForcePositionController, got {type(controller).__name__}"
            )
        c = controller
        fast = cls(c.params, fast_nominal(c.dynamics), c.reference, c.P, c.dynamics)
        fast.load_state(c.state_dict())
        return fast

    # -- adaptive state ------------------------------------------------------

    @property
    def W(self) -> Array:
        """Copy of the RBF weights W^ (N, 2)."""
        return self._W.copy()

    @property
    def phi(self) -> Array:
        """Copy of the bound parameters phi^ (4,)."""
        return np.array(self._phi)

    def reset(self) -> None:
        """W^ = 0, phi^ = phi0."""
        self._W = np.zeros_like(self._W)
        self._w_sq = 0.0
        self._phi = tuple(float(v) for v in self.params.phi0)
        self.last = None

    def state_dict(self) -> dict[str, Array]:
        """The adaptive state, as copies: {"W": (N, 2), "phi": (4,)}."""
        return {"W": self.W, "phi": self.phi}

    def load_state(self, state: Mapping[str, ArrayLike]) -> None:
        """Restore a :meth:`state_dict`."""
        W = np.array(state["W"], dtype=float)
        phi = np.array(state["phi"], dtype=float)
        for name, a, shape in (("W", W, self._W.shape), ("phi", phi, (K_BOUND,))):
            if a.shape != shape or not np.all(np.isfinite(a)):
                raise ConfigError(f"{name} must be a finite array of shape {shape}, got {a.shape}")
        self._W = W
        self._w_sq = float(np.sum(W * W))
        self._phi = tuple(float(v) for v in phi)

    def advance(self, cmd: Command, dt: float) -> None:
        """One explicit Euler step of (31)-(32) with a :meth:`command`'s rates."""
        dt = check_positive("dt", dt, "s")
        self._W = self._W + dt * cmd.dW
        self._w_sq = float(np.sum(self._W * self._W))
        self._phi = tuple(float(v) for v in np.asarray(self._phi) + dt * cmd.dphi)

    def advance_last(self, dt: float, step: FastStep | None = None) -> None:
        """One explicit Euler step of (31)-(32) with the rates of ``step``
        (default: the last :meth:`compute`). dt [s] > 0, not validated."""
        st = self.last if step is None else step
        if st is None:
            raise RuntimeError("advance_last() before any compute()")
        _lam, _model, use_network, use_bound, _ff, _eps, _g_phi, _leak, gamma_w = self._consts
        zeta = st.zeta
        if zeta is not None:
            if use_network:
                # (31) W^ += dt dW with dW = -Gamma_W zeta r^T (self._W is private: in place)
                k = -gamma_w * dt
                W = self._W
                W += np.multiply.outer(zeta, (k * st.r1, k * st.r2))
                self._w_sq = float(np.vdot(W, W))
        elif st.dW is not None:  # a step delegated to the oracle
            W = self._W + dt * st.dW
            self._W = W
            self._w_sq = float(np.vdot(W, W))
        if use_bound:
            d0, d1, d2, d3 = st.dphi
            f0, f1, f2, f3 = self._phi
            self._phi = (f0 + dt * d0, f1 + dt * d1, f2 + dt * d2, f3 + dt * d3)

    # -- the law ------------------------------------------------------------

    def command(self, obs: Observation) -> Command:
        """Torque (29) for one observation, as the oracle's; no state change."""
        if obs.q.shape != (2,) or obs.force.shape != (1,):
            raise ConfigError(
                f"obs must have q, dq of shape (2,) and force of shape (1,), "
                f"got {obs.q.shape} and {obs.force.shape}"
            )
        st = self.compute(obs.t, float(obs.q[0]), float(obs.q[1]), float(obs.dq[0]),
                          float(obs.dq[1]), float(obs.force[0]))
        return self.command_from(st)

    def command_from(self, st: FastStep) -> Command:
        """The oracle's Command (torque, diagnostics, rates) of a :meth:`compute` result."""
        p = self.params
        if st.dW is not None:
            dW = st.dW
        elif p.use_network:
            zeta = np.zeros(p.n_centres) if st.zeta is None else st.zeta
            dW = np.multiply.outer(-p.gamma_w * zeta, np.array([st.r1, st.r2]))
        else:
            dW = np.zeros_like(self._W)
        return Command(tau=np.array([st.tau1, st.tau2]), diagnostics=self.diagnostics(st),
                       dW=dW, dphi=np.array(st.dphi))

    def compute(self, t: float, q1: float, q2: float, dq1: float, dq2: float, F: float) -> FastStep:
        """The law at time t [s], q [rad], dq [rad/s], measured force F [N].

        Returns the :class:`FastStep` (also kept in ``self.last``); its
        ``tau1, tau2`` [N m] are the torque. Pure apart from ``self.last``.
        """
        lam, use_model, use_network, use_bound, use_ff, eps, g_phi, leak, gamma_w = self._consts
        kappa, pp, x1e, singular_sigma, c_max, underflow_gap_sq, kd_s = self._law
        # references: F_s, x_s and derivatives (x1s matters only in diagnostics)
        if self._paper is not None:  # PaperReference.__call__ in floats, same operations
            w, f0, x2f, tau, fa, faw, faww = self._paper
            sw, cw = math.sin(w * t), math.cos(w * t)
            e = math.exp(-t / tau)
            x1s, x2s = x1e, x2f * (1.0 - e)
            dx2s = x2f * e / tau
            ddx2s = -x2f * e / (tau * tau)
            Fs, dFs, ddFs = f0 - fa * sw, -faw * cw, faww * sw
        else:
            rr = self.reference(t)
            x1s, x2s = float(rr.x_s[0]), float(rr.x_s[1])
            dx2s, ddx2s = float(rr.dx_s[1]), float(rr.ddx_s[1])
            Fs, dFs, ddFs = float(rr.F_s[0]), float(rr.dF_s[0]), float(rr.ddF_s[0])
        # nominal M^, C^ = hc [[dq2, dq1 + dq2], [-dq1, 0]], G^, x, H, dH
        (m11, m12, m22, hc, g1, g2, x1, x2,
         h11, h12, h21, h22, dh11, dh12, dh21, dh22) = self._eval(q1, q2, dq1, dq2)
        dx1 = h11 * dq1 + h12 * dq2
        dx2 = h21 * dq1 + h22 * dq2
        det = h11 * h22 - h12 * h21
        # sigma_min(H) = |det H| / sigma_max(H), sigma_max^2 the larger eigenvalue of H H^T
        a_, b_, c_ = h11 * h11 + h12 * h12, h11 * h21 + h12 * h22, h21 * h21 + h22 * h22
        big = 0.5 * (a_ + c_) + math.sqrt(0.25 * (a_ - c_) * (a_ - c_) + b_ * b_)
        smin = abs(det) / math.sqrt(big) if big > 0.0 else 0.0
        if smin < singular_sigma:  # damped H+ near the singularity: the oracle's step
            return self._delegate(t, q1, q2, dq1, dq2, F, x1s, x2s, Fs)
        if det == 0.0:  # as the oracle's np.linalg.inv(H H^T) would
            raise np.linalg.LinAlgError(f"Singular matrix: H is singular at q = ({q1!r}, {q2!r})")
        i11, i12, i21, i22 = h22 / det, -h12 / det, -h21 / det, h11 / det  # H+ = H^-1
        # (21) errors; (20) v_f = dF_s - lam F~, v_x = dx_s - lam x~ (P- keeps only x2)
        f_err = F - Fs
        xe1, xe2 = x1 - x1s, x2 - x2s
        v_f = dFs - lam * f_err
        v_x2 = dx2s - lam * xe2
        # u = P+ v_f + P- v_x and dq_r = H+ u (H- = 0)
        u1, u2 = pp * v_f, v_x2
        dqr1 = i11 * u1 + i12 * u2
        dqr2 = i21 * u1 + i22 * u2
        # (19) r = H+ [P+ (dF - v_f) + P- (dx - v_x)], dF = P dx (dforce "model")
        dF = kappa * dx1
        e1, e2 = pp * (dF - v_f), dx2 - v_x2
        r1 = i11 * e1 + i12 * e2
        r2 = i21 * e1 + i22 * e2
        # ddq_r = d(H+) u + H+ du = H^-1 (du - dH dq_r), du = P+ dv_f + P- dv_x
        du1 = pp * (ddFs - lam * (dF - dFs))
        du2 = ddx2s - lam * (dx2 - dx2s)
        w1 = du1 - (dh11 * dqr1 + dh12 * dqr2)
        w2 = du2 - (dh21 * dqr1 + dh22 * dqr2)
        ddqr1 = i11 * w1 + i12 * w2
        ddqr2 = i21 * w1 + i22 * w2
        # (23) h^ = M^ ddq_r + C^ dq_r + G^
        if use_model:
            hh1 = m11 * ddqr1 + m12 * ddqr2 + (hc * dq2 * dqr1 + hc * (dq1 + dq2) * dqr2) + g1
            hh2 = m12 * ddqr1 + m22 * ddqr2 + (-hc * dq1 * dqr1) + g2
        else:
            hh1 = hh2 = 0.0
        # (24)-(25) RBF on y = [r, F, q, dq]: zeta_i = exp(-|y - c_i|^2 / sigma)
        # |y - c_i| >= |y| - max|c|: past the underflow threshold no centre is near (the
        # literal paper, F ~ 20 N in y against centres in [-2, 2]^7, on most steps) and the
        # distances are not computed. Otherwise |y - c_i|^2 = |y|^2 - 2 c_i.y + |c_i|^2, all
        # N exponents in one product. This rounds unlike the oracle's sum of squared
        # differences: the exponent is off by a few ulp of (|y|^2 + |c_i|^2) / sigma, and a
        # zeta_i that does not underflow has |y - c_i|^2 / sigma < 745, so it agrees to
        # ~1e-13 relative (tests/test_fast_path.py holds it to 1e-9).
        if self._scale is None:
            y0, y1, y2, y3, y4, y5, y6 = r1, r2, F, q1, q2, dq1, dq2
        else:
            s0, s1, s2, s3, s4, s5, s6 = self._scale
            y0, y1, y2, y3, y4, y5, y6 = r1 / s0, r2 / s1, F / s2, q1 / s3, q2 / s4, dq1 / s5, dq2 / s6
        yy = y0 * y0 + y1 * y1 + y2 * y2 + y3 * y3 + y4 * y4 + y5 * y5 + y6 * y6
        gap = math.sqrt(yy) - c_max
        if gap > 0.0 and gap * gap > underflow_gap_sq:
            zeta = None
        else:
            zeta = np.exp(self._exponent_rows @ np.array((y0, y1, y2, y3, y4, y5, y6, 1.0, yy)))
        # max over a list: exact like zeta.max() and ~0.4 us cheaper; zeta is all NaN or
        # NaN-free (a NaN can only come from y), so NaN propagates the same way
        zeta_max = 0.0 if zeta is None else max(zeta.tolist())
        if zeta is None or zeta_max == 0.0:  # all exactly 0: W^T zeta = 0, dW = 0
            zeta = None
            nn1 = nn2 = 0.0
        elif use_network:
            nn1, nn2 = (zeta @ self._W).tolist()  # W^T zeta
        else:
            nn1 = nn2 = 0.0
        # (28) beta^ = Q^T phi^ with Q = [1, |dq|, 1, 1]
        ndq = math.sqrt(dq1 * dq1 + dq2 * dq2)
        f0, f1, f2, f3 = self._phi
        beta = f0 + ndq * f1 + f2 + f3
        nr = math.sqrt(r1 * r1 + r2 * r2)
        # robust term of (29): -beta r / (|r| + eps), 0 at r = 0
        rob1 = rob2 = 0.0
        if use_bound:
            den = nr + eps
            if den != 0.0:
                k = -beta / den
                rob1, rob2 = k * r1, k * r2
            # (32) dphi = Gamma_phi (Q |r| - sigma_phi phi)
            dphi = (g_phi * (nr - leak * f0), g_phi * (ndq * nr - leak * f1),
                    g_phi * (nr - leak * f2), g_phi * (nr - leak * f3))
        else:
            dphi = (0.0, 0.0, 0.0, 0.0)
        # tau_e = H^T [F, 0]^T (P's unit row is [1, 0])
        te1, te2 = (h11 * F, h12 * F) if use_ff else (0.0, 0.0)
        # K_d r
        if self._kd is None:
            kr1, kr2 = kd_s * r1, kd_s * r2
        else:
            k11, k12, k21, k22 = self._kd
            kr1, kr2 = k11 * r1 + k12 * r2, k21 * r1 + k22 * r2
        # (29) tau = tau_e + h^ - K_d r + W^T zeta - beta r / |r|
        tau1 = te1 + hh1 - kr1 + nn1 + rob1
        tau2 = te2 + hh2 - kr2 + nn2 + rob2
        # (33) with W* = 0, phi* = 0: r^T M^ r / 2 + |W^|^2 / (2 g_W) + |phi^|^2 / (2 g_phi)
        lyap = 0.5 * (r1 * (m11 * r1 + m12 * r2) + r2 * (m12 * r1 + m22 * r2))
        w_sq = self._w_sq
        lyap += 0.5 * w_sq / gamma_w
        lyap += 0.5 * (f0 * f0 + f1 * f1 + f2 * f2 + f3 * f3) / g_phi
        st = _new_step(FastStep, (
            t, tau1, tau2, r1, r2, dqr1, dqr2, ddqr1, ddqr2, hh1, hh2, nn1, nn2, rob1, rob2,
            te1, te2, beta, zeta_max, math.sqrt(w_sq), lyap, f_err, xe1, xe2, x1, x2, dF,
            smin, dphi, zeta, x1s, x2s, Fs, False, 0.0, None,
        ))
        self.last = st
        return st

    def _delegate(self, t: float, q1: float, q2: float, dq1: float, dq2: float, F: float,
                  x1s: float, x2s: float, Fs: float) -> FastStep:
        """The oracle's command at this state and adaptive state, as a FastStep."""
        oracle = self._oracle
        oracle.load_state({"W": self._W, "phi": np.array(self._phi)})
        cmd = oracle.command(Observation(t=t, q=np.array([q1, q2]), dq=np.array([dq1, dq2]),
                                         force=np.array([F])))
        d = cmd.diagnostics
        r, dqr, ddqr, hh, nn, rob, te = d.r, d.dq_r, d.ddq_r, d.h_hat, d.nn_out, d.robust, d.tau_e
        st = FastStep(
            t, float(cmd.tau[0]), float(cmd.tau[1]), float(r[0]), float(r[1]),
            float(dqr[0]), float(dqr[1]), float(ddqr[0]), float(ddqr[1]),
            float(hh[0]), float(hh[1]), float(nn[0]), float(nn[1]),
            float(rob[0]), float(rob[1]), float(te[0]), float(te[1]),
            d.beta_hat, d.zeta_max, d.w_norm, d.lyapunov, float(d.force_error[0]),
            float(d.x_error[0]), float(d.x_error[1]), float(d.x[0]), float(d.x[1]),
            float(d.dforce[0]), d.sigma_min,
            (float(cmd.dphi[0]), float(cmd.dphi[1]), float(cmd.dphi[2]), float(cmd.dphi[3])),
            None, x1s, x2s, Fs, d.singular, d.damping, np.array(cmd.dW),
        )
        self.last = st
        return st

    def diagnostics(self, step: FastStep | None = None) -> Diagnostics:
        """``step``'s (default: the last compute's) internals as the oracle's Diagnostics."""
        st = self.last if step is None else step
        if st is None:
            raise RuntimeError("diagnostics() before any compute()")
        return Diagnostics(
            r=np.array([st.r1, st.r2]), dq_r=np.array([st.dq_r1, st.dq_r2]),
            ddq_r=np.array([st.ddq_r1, st.ddq_r2]), h_hat=np.array([st.h_hat1, st.h_hat2]),
            nn_out=np.array([st.nn_out1, st.nn_out2]), robust=np.array([st.robust1, st.robust2]),
            tau_e=np.array([st.tau_e1, st.tau_e2]), beta_hat=st.beta_hat, zeta_max=st.zeta_max,
            w_norm=st.w_norm, lyapunov=st.lyapunov, force_error=np.array([st.force_error]),
            x_error=np.array([st.x_error1, st.x_error2]), x=np.array([st.x1, st.x2]),
            dforce=np.array([st.dforce]), sigma_min=st.sigma_min,
            singular=st.singular, damping=st.damping,
        )
