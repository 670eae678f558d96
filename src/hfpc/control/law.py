"""The paper's control law (19)-(32): model term, RBF network and adaptive bound, in plain floats.

Sign conventions: the plant is ``M ddq + C dq + F_e + G + T_d = tau - tau_e``
(1), ``tau_e = H^T [F, 0]^T`` the joint torque of the contact force (F > 0
pushes into the wall). The case is the paper's: n = m = 2, s = 1, ``P =
[kappa, 0]`` with the controller's NOMINAL kappa, so ``P+ = [1/kappa, 0]^T``
and ``P- = diag(0, 1)``; H is square, ``H+ = H^-1`` and ``H- = 0``, except
below ``singular_sigma`` where H+ is the damped least-squares inverse
(:mod:`hfpc.control.singular`).

dF: the paper does not say how dF in (19) and in dv_f is obtained; the law
uses the model value ``dF = P dx = P H dq``. Then r of (19) equals
``dq - dq_r``, ``ddq_r`` is the exact time derivative of ``dq_r`` whenever the
force obeys ``F = P (x - x_c)``, and ``h_hat = M^ ddq_r + C^ dq_r + G^`` is
the paper's h^ (its Z term is what d(H+) contributes to ddq_r).

:func:`command` and :func:`adapt` are pure functions of floats and arrays,
with the adaptive state (:class:`LawState`) passed in and out;
:class:`PaperController` holds that state for the simulation loop.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import NamedTuple

import numpy as np

from hfpc.control.command import Array, Command
from hfpc.control.gains import Gains, gains_of, needs_path, reference_path
from hfpc.control.rbf import INPUTS, RbfLayer, centre_spacing, random_centres, rbf_layer, reference_inputs
from hfpc.control.reference import PaperReference
from hfpc.control.singular import damped_errors
from hfpc.model.arm import TwoLinkArm
from hfpc.scenario import Scenario

_new = tuple.__new__  # a NamedTuple without its generated (Python-level) __new__

ESTIMATE_MIN_FORCE = 1.0
"""Readings at or below this force [N] do not enter the stiffness estimate: the tip is
off the wall or only grazing it, and sensor noise dominates the reading."""


@dataclass(slots=True)
class LawState:
    """The adaptive state: W^ (N, 2) RBF weights, w_sq = |W^|^2, phi^ (4,) bound parameters;
    force: the filtered force [N] (None before the first step); kappa: the law's stiffness
    [N/m] and s_fp [N m], s_pp [m^2] the estimate's forgetting sums.
    :func:`adapt` moves it in place, so a step builds no new state object."""

    W: Array
    w_sq: float
    phi: tuple[float, float, float, float]
    force: float | None = None
    kappa: float = 1.0e4
    s_fp: float = 0.0
    s_pp: float = 0.0
    x1_prev: float = 0.0


class Law(NamedTuple):
    """Everything fixed over an episode: gains, RBF layer, nominal arm, reference."""

    gains: Gains
    rbf: RbfLayer
    arm: TwoLinkArm
    reference: PaperReference


def rbf_input_scale(s: Scenario) -> tuple[float, ...] | None:
    """Divisors of y = [r, F, q, dq]: rbf_scale_r, rbf_scale_force (0: |F_mean|, at least
    1 N), rbf_scale_q, rbf_scale_dq; ``input_norm`` sets F's to |F_mean| (at least 1 N).
    None (y unscaled, the paper) when every divisor is 1."""
    f_mean = max(abs(s.force_mean), 1.0)
    sf = f_mean if (s.input_norm or s.rbf_scale_force == 0.0) else s.rbf_scale_force
    scale = (s.rbf_scale_r, s.rbf_scale_r, sf, s.rbf_scale_q, s.rbf_scale_q, s.rbf_scale_dq, s.rbf_scale_dq)
    return None if all(v == 1.0 for v in scale) else scale


def rbf_of(s: Scenario, arm: TwoLinkArm, path: tuple[Array, Array] | None = None) -> RbfLayer:
    """The RBF layer of scenario ``s``: its centres (in scaled y), width and input scale;
    ``path``: :func:`~hfpc.control.gains.reference_path` of ``s``, if already computed."""
    scale = rbf_input_scale(s)
    if s.rbf_centres == "random":
        centres = random_centres(s.n_centres, s.centre_range, s.seed)
    else:
        ref, div = PaperReference.of(s), np.asarray(scale if scale is not None else (1.0,) * INPUTS)
        # the scaled reference on a fine time grid, and its arc length
        fine, y = path if path is not None else reference_path(s, arm)
        y = y / div
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(y, axis=0), axis=1))])
        if s.rbf_centres == "reference":  # equally spaced along the arc
            at = np.linspace(0.0, arc[-1], s.n_centres)
        else:  # reference-random: seeded uniform along the arc
            at = np.sort(np.random.default_rng(s.seed).uniform(0.0, arc[-1], s.n_centres))
        times = np.interp(at, arc, fine)
        centres = reference_inputs(times, ref, arm, s.nominal_stiffness) / div
    sigma = (s.rbf_width * centre_spacing(centres)) ** 2
    if not sigma > 0.0:  # rbf_width = 0 (use sigma), or centres that coincide
        sigma = s.sigma
    return rbf_layer(centres, sigma, scale)


def make_law(s: Scenario, arm: TwoLinkArm) -> Law:
    """The law of scenario ``s`` (its controller must be one of SWITCHES) on the nominal ``arm``."""
    path = reference_path(s, arm) if needs_path(s) else None
    rbf = rbf_of(s, arm, path)
    return Law(gains_of(s, arm, rbf, path[1] if path is not None else None), rbf, arm, PaperReference.of(s))


def initial_state(law: Law) -> LawState:
    """W^ = 0, phi^ = 0, kappa = the nominal stiffness."""
    return LawState(np.zeros((law.rbf.exponent_rows.shape[0], 2)), 0.0, (0.0, 0.0, 0.0, 0.0),
                    None, law.gains.kappa)


def reset_state(state: LawState, kappa: float) -> None:
    """Back to W^ = 0, phi^ = 0, no filtered force, kappa [N/m], in place."""
    state.W[:] = 0.0
    state.w_sq = 0.0
    state.phi = (0.0, 0.0, 0.0, 0.0)
    state.force = None
    state.kappa = kappa
    state.s_fp = state.s_pp = 0.0


def command(law: Law, state: LawState, t: float, q1: float, q2: float, dq1: float, dq2: float,
            F: float) -> Command:
    """Torque (29) at time t [s], q [rad], dq [rad/s], measured force F [N]; no state change."""
    (lam, use_network, use_bound, eps, g_phi, leak, gamma_w, kappa, pp, singular_sigma, kd,
     damping_f, lam_f_cap, _w_leak, f_alpha, k_alpha, x1e, k_rob) = law.gains  # fmt: skip
    x1s, x2s, dx2s, ddx2s, Fs, dFs, ddFs = law.reference.values(t)
    (m11, m12, m22, hc, g1, g2, x1, x2,
     h11, h12, h21, h22, dh11, dh12, dh21, dh22) = law.arm.eval(q1, q2, dq1, dq2)  # fmt: skip
    F_meas = F
    if k_alpha > 0.0:  # the stiffness estimated online (see adapt)
        kappa = state.kappa
        pp = 1.0 / kappa
    if f_alpha > 0.0 and state.force is not None:
        # the force observer: last step's estimate moved by the wall model F = kappa max(0, x1 - x1e)
        # along the tip's motion since, then pulled towards the reading by f_alpha
        pred = state.force + kappa * (max(0.0, x1 - x1e) - max(0.0, state.x1_prev - x1e))
        F = pred + f_alpha * (F - pred)
    lam_f = min(kappa / damping_f if damping_f > 0.0 else lam, lam_f_cap)  # the force row's lambda
    dx1 = h11 * dq1 + h12 * dq2
    dx2 = h21 * dq1 + h22 * dq2
    det = h11 * h22 - h12 * h21
    # sigma_min(H) = |det H| / sigma_max(H), sigma_max^2 the larger eigenvalue of H H^T
    a_, b_, c_ = h11 * h11 + h12 * h12, h11 * h21 + h12 * h22, h21 * h21 + h22 * h22
    big = 0.5 * (a_ + c_) + math.sqrt(0.25 * (a_ - c_) * (a_ - c_) + b_ * b_)
    smin = abs(det) / math.sqrt(big) if big > 0.0 else 0.0
    # (21) errors; (20) v_f = dF_s - lam F~, v_x = dx_s - lam x~ (P- keeps only x2)
    f_err = F - Fs
    xe1, xe2 = x1 - x1s, x2 - x2s
    v_f = dFs - lam_f * f_err
    v_x2 = dx2s - lam * xe2
    u1, u2 = pp * v_f, v_x2  # u = P+ v_f + P- v_x
    dF = kappa * dx1  # the model's dF = P dx
    e1, e2 = pp * (dF - v_f), dx2 - v_x2  # P+ (dF - v_f) + P- (dx - v_x)
    du1 = pp * (ddFs - lam_f * (dF - dFs))  # du = P+ dv_f + P- dv_x
    du2 = ddx2s - lam * (dx2 - dx2s)
    singular = smin < singular_sigma
    if singular:
        H = ((h11, h12), (h21, h22))
        dH = ((dh11, dh12), (dh21, dh22))
        dqr1, dqr2, r1, r2, ddqr1, ddqr2, mu = damped_errors(
            H, dH, smin, singular_sigma, (u1, u2), (e1, e2), (du1, du2), (dq1, dq2))
    else:
        mu = 0.0
        if det == 0.0:
            raise np.linalg.LinAlgError(f"Singular matrix: H is singular at q = ({q1!r}, {q2!r})")
        i11, i12, i21, i22 = h22 / det, -h12 / det, -h21 / det, h11 / det  # H+ = H^-1
        dqr1 = i11 * u1 + i12 * u2  # dq_r = H+ u (H- = 0)
        dqr2 = i21 * u1 + i22 * u2
        r1 = i11 * e1 + i12 * e2  # (19)
        r2 = i21 * e1 + i22 * e2
        # ddq_r = d(H+) u + H+ du = H^-1 (du - dH dq_r)
        w1 = du1 - (dh11 * dqr1 + dh12 * dqr2)
        w2 = du2 - (dh21 * dqr1 + dh22 * dqr2)
        ddqr1 = i11 * w1 + i12 * w2
        ddqr2 = i21 * w1 + i22 * w2
    # (23) h^ = M^ ddq_r + C^ dq_r + G^, C^ = hc [[dq2, dq1 + dq2], [-dq1, 0]]
    hh1 = m11 * ddqr1 + m12 * ddqr2 + (hc * dq2 * dqr1 + hc * (dq1 + dq2) * dqr2) + g1
    hh2 = m12 * ddqr1 + m22 * ddqr2 + (-hc * dq1 * dqr1) + g2
    # (24)-(25) RBF on y = [r, F, q, dq]. |y - c_i| >= |y| - max|c|: past the underflow
    # threshold every zeta_i is exactly 0 (the literal paper, F ~ 20 N in y against centres
    # in [-2, 2]^7, on most steps) and the distances are not computed. Otherwise all N
    # exponents come from one product, |y - c_i|^2 = |y|^2 - 2 c_i.y + |c_i|^2.
    rbf = law.rbf
    scale = rbf.scale
    if scale is None:
        y0, y1, y2, y3, y4, y5, y6 = r1, r2, F, q1, q2, dq1, dq2
    else:
        s0, s1, s2, s3, s4, s5, s6 = scale
        y0, y1, y2, y3, y4, y5, y6 = r1 / s0, r2 / s1, F / s2, q1 / s3, q2 / s4, dq1 / s5, dq2 / s6
    yy = y0 * y0 + y1 * y1 + y2 * y2 + y3 * y3 + y4 * y4 + y5 * y5 + y6 * y6
    gap = math.sqrt(yy) - rbf.c_max
    zeta: Array | None
    if gap > 0.0 and gap * gap > rbf.underflow_gap_sq:
        zeta = None
        zeta_max = 0.0
    else:
        zeta = np.exp(rbf.exponent_rows @ np.array((y0, y1, y2, y3, y4, y5, y6, 1.0, yy)))
        # max over a list is exact like zeta.max(); zeta is all NaN or NaN-free (a NaN
        # can only come from y), so NaN propagates the same way
        zeta_max = max(zeta.tolist())
    f0, f1, f2, f3 = state.phi
    if zeta is None or zeta_max == 0.0:  # all exactly 0: W^T zeta = 0, dW = 0
        zeta = None
        nn1 = nn2 = 0.0
    elif use_network:
        nn1, nn2 = (zeta @ state.W).tolist()  # W^T zeta
    else:
        nn1 = nn2 = 0.0
    # (28) beta^ = Q^T phi^ with Q = [1, |dq|, 1, 1]
    ndq = math.sqrt(dq1 * dq1 + dq2 * dq2)
    beta = f0 + ndq * f1 + f2 + f3
    nr = math.sqrt(r1 * r1 + r2 * r2)
    rob1 = rob2 = 0.0
    if use_bound:
        den = nr + eps  # robust term of (29): -beta r / (|r| + eps), 0 at r = 0
        if k_rob > 0.0 and beta > k_rob * den:  # its slope capped at k_rob: -k_rob r
            den = beta / k_rob
        if den != 0.0:
            k = -beta / den
            rob1, rob2 = k * r1, k * r2
        # (32) dphi = Gamma_phi (Q |r| - sigma_phi phi)
        dphi = (g_phi * (nr - leak * f0), g_phi * (ndq * nr - leak * f1),
                g_phi * (nr - leak * f2), g_phi * (nr - leak * f3))  # fmt: skip
    else:
        dphi = (0.0, 0.0, 0.0, 0.0)
    te1, te2 = h11 * F, h12 * F  # tau_e = H^T [F, 0]^T
    # (29) tau = tau_e + h^ - K_d r + W^T zeta - beta r / |r|
    tau1 = te1 + hh1 - kd * r1 + nn1 + rob1
    tau2 = te2 + hh2 - kd * r2 + nn2 + rob2
    # (33) with W* = 0, phi* = 0: r^T M^ r / 2 + |W^|^2 / (2 g_W) + |phi^|^2 / (2 g_phi)
    lyap = 0.5 * (r1 * (m11 * r1 + m12 * r2) + r2 * (m12 * r1 + m22 * r2))
    w_sq = state.w_sq
    lyap += 0.5 * w_sq / gamma_w
    lyap += 0.5 * (f0 * f0 + f1 * f1 + f2 * f2 + f3 * f3) / g_phi
    return _new(Command, (
        tau1, tau2, r1, r2, dqr1, dqr2, ddqr1, ddqr2, hh1, hh2, nn1, nn2, rob1, rob2, te1, te2,
        beta, zeta_max, math.sqrt(w_sq), lyap, f_err, xe1, xe2, x1, x2, dF, smin, singular, mu,
        x1s, x2s, Fs, dphi, zeta, F_meas, F, kappa, lam_f,
    ))  # fmt: skip


def adapt(law: Law, state: LawState, cmd: Command, dt: float) -> None:
    """One explicit Euler step of (31)-(32) over dt [s] with ``cmd``'s rates, in place:
    W^ += dt dW with dW = -Gamma_W zeta r^T, and phi^ += dt dphi."""
    g = law.gains
    zeta = cmd.zeta
    W = state.W
    moved = False
    if g.w_leak > 0.0 and g.use_network and state.w_sq > 0.0:  # W^ decays where nothing drives it
        W *= math.exp(-g.w_leak * dt)
        moved = True
    if zeta is not None and g.use_network:
        k = -g.gamma_w * dt
        W += np.multiply.outer(zeta, (k * cmd.r1, k * cmd.r2))
        moved = True
    if moved:
        state.w_sq = float(np.vdot(W, W))
    if g.f_alpha > 0.0:
        state.force = cmd.force_used
        state.x1_prev = cmd.x1
    if g.k_alpha > 0.0:  # F = kappa p in contact: forgetting least squares on (p, F)
        pen = cmd.x1 - g.x1e
        F = cmd.force_measured
        if F > ESTIMATE_MIN_FORCE and pen > 0.0:
            a = g.k_alpha
            state.s_fp += a * (F * pen - state.s_fp)
            state.s_pp += a * (pen * pen - state.s_pp)
            state.kappa = state.s_fp / state.s_pp
    if g.use_bound:
        d0, d1, d2, d3 = cmd.dphi
        f0, f1, f2, f3 = state.phi
        state.phi = (f0 + dt * d0, f1 + dt * d1, f2 + dt * d2, f3 + dt * d3)


class PaperController:
    """The paper's law as a :class:`~hfpc.control.command.Controller`: :func:`command` and
    :func:`adapt` bound to the law and its adaptive state."""

    def __init__(self, law: Law) -> None:
        self.law = law
        self.state = initial_state(law)
        # partial objects are called from C, without a Python frame of their own
        self.command: Callable[[float, float, float, float, float, float], Command] = partial(
            command, law, self.state)
        self.advance: Callable[[Command, float], None] = partial(adapt, law, self.state)

    @property
    def W(self) -> Array:
        """Copy of the RBF weights W^ (N, 2)."""
        return self.state.W.copy()

    @property
    def phi(self) -> tuple[float, float, float, float]:
        """The bound parameters phi^ (4,)."""
        return self.state.phi

    def reset(self) -> None:
        reset_state(self.state, self.law.gains.kappa)
