"""The paper's control law (19)-(32) and the Raibert-Craig baseline, compiled (numba).

Sign conventions: the plant is ``M ddq + C dq + F_e + G + T_d = tau - tau_e`` (1),
``tau_e = H^T [F, 0]^T`` the joint torque of the contact force (F > 0 pushes into the
wall). The task is the paper's (m = 2, s = 1): ``P = [kappa, 0]`` with the controller's
NOMINAL kappa, ``P+ = [1/kappa, 0]^T``, ``P- = diag(0, 1)``. For n = 2 joints H is
square and ``H+ = H^-1``, ``H- = 0``; below ``singular_sigma``, and for n > 2, H+ is
``H^T (H H^T + mu^2 I)^-1`` and ``H- = I - H+ H`` (:func:`pseudo_inverse`).

dF: the paper does not say how dF in (19) and in dv_f is obtained; the law uses the
model value ``dF = P dx = P H dq``. Then r of (19) equals ``dq - dq_r``, ``ddq_r`` is
the exact time derivative of ``dq_r`` whenever the force obeys ``F = P (x - x_c)``, and
``h_hat = M^ ddq_r + C^ dq_r + G^`` is the paper's h^ (its Z term is what d(H+) and
d(H-) contribute to ddq_r).

The redundant velocity reference of (19): ``dq_s = 0`` (redundancy ``hold``: the
self-motion held still), or ``dq_s = -k_c grad w(q)`` with gain k_c [1/s], the descent of
a secondary measure about the starting posture q_c: ``centre``, the joint-centring measure
``w = |q - q_c|^2 / 2`` (``dq_s = -k_c (q - q_c)``, ``ddq_s = -k_c dq``); ``orient``, the
last link's orientation ``w = (1^T (q - q_c))^2 / 2`` (the planar tool angle held at its
start: ``dq_s = -k_c 1^T (q - q_c) 1``, ``ddq_s = -k_c 1^T dq 1``). Then ``dq_r = H+ u + H- dq_s``,
``r = H+ e + H- (dq - dq_s)`` and ``ddq_r = d(H+) u + H+ du + d(H-) dq_s + H- ddq_s``,
``d(H-) = -(d(H+) H + H+ dH)``. On a square arm H- = 0 and dq_s has no effect.

Everything here is a function of arrays: ``g`` the gains (:class:`~hfpc.control.gains.
Gains` in field order), ``ref`` the references (:class:`~hfpc.control.reference.
PaperReference`) followed by the centring posture q_c (n) [rad], ``arm`` the nominal arm's
constants, ``rbf`` the layer's exponent
rows and ``info`` its [c_max, underflow gap^2, input divisors...]; the adaptive state
``S`` (the S_* slots), ``W`` (N, n) and the scratch ``Z`` (zeta, dphi, a flag) move in
place. :func:`command` writes its diagnostics into one row of the step record
(:mod:`hfpc.sim.record`) and its torque into the row's ``tau``; :func:`adapt` moves the
state once per physics step from that row.
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from hfpc.control.command import Array
from hfpc.control.gains import Gains
from hfpc.control.redundancy import HOLD, redundancy_reference
from hfpc.control.table import RAIBERT_CRAIG
from hfpc.jit import jit
from hfpc.model.arm_kernel import arm_terms
from hfpc.sim.record import COLUMN

ESTIMATE_MIN_FORCE: Final = 1.0
"""Readings at or below this force [N] do not enter the stiffness estimate: the tip is
off the wall or only grazing it, and sensor noise dominates the reading."""


_G = {name: i for i, name in enumerate(Gains._fields)}
(G_LAM, G_NET, G_BOUND, G_EPS, G_GPHI, G_LEAK, G_GW, G_KAPPA, G_PP, G_SING, G_KD, G_DAMPF, G_LAMFCAP,
 G_WLEAK, G_FALPHA, G_KALPHA, G_X1E, G_KROB, G_RED, G_KC) = (_G[f] for f in (
    "lam", "use_network", "use_bound", "boundary_layer", "gamma_phi", "phi_leakage", "gamma_w",
    "nominal_stiffness", "pp", "singular_sigma", "kd", "force_damping", "lam_force_cap", "w_leakage",
    "force_filter_share", "stiffness_estimate_share", "wall_x", "robust_gain", "redundancy",
    "centring_gain"))  # fmt: skip
REF_QC: Final = 6
"""The centring posture q_c's first entry in the reference block (after the references' 6)."""

# the adaptive state S: phi^ (4), |W^|^2, the filtered force (NaN before the first step),
# the law's kappa, the estimate's forgetting sums, the nominal x1 of the last adapted step,
# the baseline's force integral
S_PHI, S_WSQ, S_FORCE, S_KAPPA, S_FP, S_PP, S_X1PREV, S_INTEGRAL = 0, 4, 5, 6, 7, 8, 9, 10
STATE_SIZE: Final = 11
SCRATCH_EXTRA: Final = 6
"""Z holds zeta (N), then dphi (4), whether zeta is nonzero, and the one value of the command
that adapt needs besides the row (the law: its nominal x1 [m]; the baseline: F~ [N])."""

(C_Q, C_QD, C_X, C_XDES, C_FORCE, C_FDES, C_FERR, C_TAU, C_R, C_BETA, C_WNORM, C_ZMAX, C_CONTACT, C_U,
 C_NN, C_ROB, C_MEAS, C_FUSED, C_KAPPA, C_HHAT, C_TAUE, C_LYAP, C_SMIN, C_DAMP, C_SING, C_NULL, C_DQS,
 C_CENTRING, C_TILT) = (
    COLUMN[f] for f in ("q", "qd", "x", "x_des", "force", "force_des", "force_error", "tau", "r",
                        "beta_hat", "w_norm", "zeta_max", "contact", "unknown_torque", "nn_out",
                        "robust", "measured", "force_used", "kappa", "h_hat", "tau_e", "lyapunov",
                        "sigma_min", "damping", "singular", "null_error", "dq_s", "centring",
                        "tool_angle"))  # fmt: skip
C_T: Final = COLUMN["t"]


def initial_state(kappa: float) -> Array:
    """S of a fresh episode: phi^ = 0, |W^| = 0, no filtered force, kappa [N/m]."""
    s = np.zeros(STATE_SIZE)
    s[S_FORCE] = np.nan
    s[S_KAPPA] = kappa
    return s


@jit
def reference(ref: Array, t: float) -> tuple[float, float, float, float, float, float, float]:
    """(x1s, x2s [m], dx2s [m/s], ddx2s [m/s^2], F_s [N], dF_s [N/s], ddF_s [N/s^2]) at t [s]:
    F_s = f0 (1 - a sin(w t)), x2s = x2_final (1 - exp(-t / tau)), x1s = x1e."""
    f0, a, w, x2f, tau, x1e = ref[0], ref[1], ref[2], ref[3], ref[4], ref[5]
    sw, cw = math.sin(w * t), math.cos(w * t)
    e = math.exp(-t / tau)
    fa = f0 * a
    return (x1e, x2f * (1.0 - e), x2f * e / tau, -x2f * e / (tau * tau),
            f0 - fa * sw, -fa * w * cw, fa * w * w * sw)  # fmt: skip


@jit
def gram(H: Array) -> tuple[float, float, float]:
    """(a, b, c) of H H^T = [[a, b], [b, c]] for a 2 x n H [m^2/rad^2]."""
    a_ = b_ = c_ = 0.0
    for j in range(H.shape[1]):
        a_ += H[0, j] * H[0, j]
        b_ += H[0, j] * H[1, j]
        c_ += H[1, j] * H[1, j]
    return a_, b_, c_


@jit
def sigma_min(H: Array) -> tuple[float, float]:
    """(sigma_min(H) [m/rad], the larger eigenvalue of H H^T [m^2/rad^2]) of a 2 x n H."""
    n = H.shape[1]
    a_, b_, c_ = gram(H)
    big = 0.5 * (a_ + c_) + math.sqrt(0.25 * (a_ - c_) * (a_ - c_) + b_ * b_)
    if big <= 0.0:
        return 0.0, big
    if n == 2:
        return abs(H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]) / math.sqrt(big), big
    return math.sqrt(max(0.0, a_ * c_ - b_ * b_) / big), big


@jit
def pseudo_inverse(H: Array, dH: Array, smin: float, big: float, threshold: float, Hp: Array,
                   dHp: Array, Hm: Array) -> float:
    """Damped H+ = H^T A^-1 with A = H H^T + mu^2 I, its time derivative and H- = I - H+ H,
    into Hp, dHp (n, 2) and Hm (n, n); returns mu [m/rad].

    Below ``threshold`` on sigma_min, mu^2 = threshold^2 (1 - (sigma / threshold)^2)^2
    (Nakamura-Hanafusa style: 0 at the threshold with zero slope, ``threshold`` at sigma = 0),
    so the gain along the weakest direction is at most about 1.07 / threshold; above it
    mu = 0 (the exact pseudo-inverse). d(H+) = dH^T A^-1 - H+ (dH H^T + H dH^T + d(mu^2) I)
    A^-1, d(mu^2)/dt from d(sigma)/dt = u^T dH v of the smallest singular triplet."""
    n = H.shape[1]
    a_, b_, c_ = gram(H)
    mu2 = dmu2 = 0.0
    if smin < threshold:
        x = smin / threshold
        w = 1.0 - x * x
        mu2 = (threshold * w) ** 2
        # the left singular vector of sigma_min: H H^T u = sigma^2 u
        lo = smin * smin
        u0, u1 = (b_, lo - a_) if abs(b_) + abs(lo - a_) > abs(lo - c_) + abs(b_) else (lo - c_, b_)
        nu = math.hypot(u0, u1)
        u0, u1 = (u0 / nu, u1 / nu) if nu > 0.0 else (0.0, 1.0)
        dsig = 0.0
        if smin > 0.0:
            for j in range(n):  # v = H^T u / sigma
                dsig += (u0 * dH[0, j] + u1 * dH[1, j]) * (u0 * H[0, j] + u1 * H[1, j]) / smin
        dmu2 = -4.0 * w * smin * dsig
    a00, a01, a11 = a_ + mu2, b_, c_ + mu2
    det = a00 * a11 - a01 * a01
    i00, i01, i11 = a11 / det, -a01 / det, a00 / det
    e00 = e01 = e11 = 0.0  # dA = dH H^T + H dH^T + d(mu^2) I
    for j in range(n):
        Hp[j, 0] = H[0, j] * i00 + H[1, j] * i01
        Hp[j, 1] = H[0, j] * i01 + H[1, j] * i11
        e00 += 2.0 * dH[0, j] * H[0, j]
        e01 += dH[0, j] * H[1, j] + H[0, j] * dH[1, j]
        e11 += 2.0 * dH[1, j] * H[1, j]
    e00 += dmu2
    e11 += dmu2
    for j in range(n):
        p0 = Hp[j, 0] * e00 + Hp[j, 1] * e01
        p1 = Hp[j, 0] * e01 + Hp[j, 1] * e11
        d0, d1 = dH[0, j] - p0, dH[1, j] - p1
        dHp[j, 0] = d0 * i00 + d1 * i01
        dHp[j, 1] = d0 * i01 + d1 * i11
        for i in range(n):
            Hm[j, i] = (1.0 if i == j else 0.0) - (Hp[j, 0] * H[0, i] + Hp[j, 1] * H[1, i])
    return math.sqrt(mu2)


@jit
def rbf_activations(rbf: Array, info: Array, y: Array, zeta: Array) -> float:
    """zeta_i = exp(-|y/scale - c_i|^2 / sigma) into ``zeta`` (N,), from one product
    |y - c_i|^2 = |y|^2 - 2 c_i.y + |c_i|^2 per centre; returns max zeta_i, and -1 when every
    zeta_i is exactly 0 without computing them: |y - c_i| >= |y| - max|c| past the
    underflow threshold (the literal paper, F ~ 20 N in y against centres in [-2, 2]^7)."""
    ny = y.shape[0]
    yy = 0.0
    for j in range(ny):
        y[j] /= info[2 + j]
        yy += y[j] * y[j]
    gap = math.sqrt(yy) - info[0]
    if gap > 0.0 and gap * gap > info[1]:
        return -1.0
    top = 0.0
    for i in range(rbf.shape[0]):
        s = rbf[i, ny] + rbf[i, ny + 1] * yy
        for j in range(ny):
            s += rbf[i, j] * y[j]
        zeta[i] = math.exp(s)
        if not zeta[i] <= top:  # NaN propagates like max()
            top = zeta[i]
    return top


@jit
def task_errors(g: Array, ref: Array, S: Array, t: float, F: float, x: Array, dx: Array,
                out: Array) -> float:
    """The task-space terms of (19)-(21) into ``out``: u = P+ v_f + P- v_x (2), e = P+ (dF - v_f)
    + P- (dx - v_x) (2), du/dt (2), then F~ [N], x~ (2) [m], dF [N/s], x1s, x2s [m], F_s [N],
    kappa [N/m], lambda_F [1/s]; F: the force the law uses [N]. Returns F."""
    lam, kappa, pp = g[G_LAM], g[G_KAPPA], g[G_PP]
    x1s, x2s, dx2s, ddx2s, Fs, dFs, ddFs = reference(ref, t)
    if g[G_KALPHA] > 0.0:  # the stiffness estimated online (see adapt)
        kappa = S[S_KAPPA]
        pp = 1.0 / kappa
    damping_f = g[G_DAMPF]
    lam_f = min(kappa / damping_f if damping_f > 0.0 else lam, g[G_LAMFCAP])  # the force row's lambda
    f_err = F - Fs
    v_f = dFs - lam_f * f_err  # (20)
    v_x2 = dx2s - lam * (x[1] - x2s)
    dF = kappa * dx[0]  # the model's dF = P dx
    out[0], out[1] = pp * v_f, v_x2
    out[2], out[3] = pp * (dF - v_f), dx[1] - v_x2
    out[4], out[5] = pp * (ddFs - lam_f * (dF - dFs)), ddx2s - lam * (dx[1] - dx2s)
    out[6], out[7], out[8], out[9] = f_err, x[0] - x1s, x[1] - x2s, dF
    out[10], out[11], out[12], out[13], out[14] = x1s, x2s, Fs, kappa, lam_f
    return F


@jit
def observed_force(g: Array, S: Array, x1: float, F: float) -> float:
    """The force the law uses [N]: the reading, or the observer's last estimate moved by the
    wall model F = kappa max(0, x1 - x1e) along the tip's motion since, then pulled towards
    the reading by f_alpha."""
    prev = S[S_FORCE]
    if g[G_FALPHA] <= 0.0 or prev != prev:
        return F
    kappa = S[S_KAPPA] if g[G_KALPHA] > 0.0 else g[G_KAPPA]
    x1e = g[G_X1E]
    pred = prev + kappa * (max(0.0, x1 - x1e) - max(0.0, S[S_X1PREV] - x1e))
    return pred + g[G_FALPHA] * (F - pred)


@jit
def joint_errors(H: Array, dH: Array, q: Array, dq: Array, T: Array, qc: Array, kind: float, kc: float,
                 smin: float, big: float, threshold: float, wk: Array, Hp: Array, dHp: Array, Hm: Array,
                 row: Array) -> float:
    """dq_r = H+ u + H- dq_s, r = H+ e + H- (dq - dq_s) and ddq_r = d(H+) u + H+ du + d(H-) dq_s
    + H- ddq_s into wk[0], wk[1], wk[2] (n each) from the task terms T (:func:`task_errors`),
    with :func:`redundancy_reference` (``kind``, kc [1/s], qc [rad]; ddq_s into wk[3]); dq_s,
    H- (dq - dq_s), |q - qc|^2 / 2 and 1^T (q - qc) into the row. Returns the damping mu [m/rad] (0 with the
    exact inverse), -1 when H is exactly singular (nothing written)."""
    n = dq.shape[0]
    row[C_CENTRING], row[C_TILT] = redundancy_reference(kind, kc, q, dq, qc, row[C_DQS:C_DQS + n], wk[3])
    if n == 2 and not smin < threshold:
        det = H[0, 0] * H[1, 1] - H[0, 1] * H[1, 0]
        if det == 0.0:
            return -1.0
        i11, i12, i21, i22 = H[1, 1] / det, -H[0, 1] / det, -H[1, 0] / det, H[0, 0] / det  # H^-1
        wk[0, 0], wk[0, 1] = i11 * T[0] + i12 * T[1], i21 * T[0] + i22 * T[1]
        wk[1, 0], wk[1, 1] = i11 * T[2] + i12 * T[3], i21 * T[2] + i22 * T[3]
        # ddq_r = d(H+) u + H+ du = H^-1 (du - dH dq_r)
        w1 = T[4] - (dH[0, 0] * wk[0, 0] + dH[0, 1] * wk[0, 1])
        w2 = T[5] - (dH[1, 0] * wk[0, 0] + dH[1, 1] * wk[0, 1])
        wk[2, 0], wk[2, 1] = i11 * w1 + i12 * w2, i21 * w1 + i22 * w2
        row[C_NULL], row[C_NULL + 1] = 0.0, 0.0  # H- = 0
        return 0.0
    mu = pseudo_inverse(H, dH, smin, big, threshold, Hp, dHp, Hm)
    # d(H-) dq_s = -(d(H+) (H dq_s) + H+ (dH dq_s))
    hs0 = hs1 = ds0 = ds1 = 0.0
    for i in range(n):
        hs0 += H[0, i] * row[C_DQS + i]
        hs1 += H[1, i] * row[C_DQS + i]
        ds0 += dH[0, i] * row[C_DQS + i]
        ds1 += dH[1, i] * row[C_DQS + i]
    for j in range(n):
        dqr = Hp[j, 0] * T[0] + Hp[j, 1] * T[1]
        r = Hp[j, 0] * T[2] + Hp[j, 1] * T[3]
        ne = dd = 0.0
        for i in range(n):
            v = Hm[j, i] * (dq[i] - row[C_DQS + i])
            r += v
            ne += v
            dqr += Hm[j, i] * row[C_DQS + i]
            dd += Hm[j, i] * wk[3, i]
        wk[0, j] = dqr
        wk[1, j] = r
        row[C_NULL + j] = ne
        dhm = -(dHp[j, 0] * hs0 + dHp[j, 1] * hs1 + Hp[j, 0] * ds0 + Hp[j, 1] * ds1)
        wk[2, j] = dHp[j, 0] * T[0] + dHp[j, 1] * T[1] + (Hp[j, 0] * T[4] + Hp[j, 1] * T[5]) + dhm + dd
    return mu


@jit
def bound(g: Array, S: Array, Z: Array, dq: Array, r: Array) -> tuple[float, float]:
    """(beta^ [N m], the robust term's gain k [N m s/rad]: its torque is k r) of (28)-(29), and
    the bound's rates (32) dphi = Gamma_phi (Q |r| - sigma_phi phi) into Z[N:N + 4]."""
    N = Z.shape[0] - SCRATCH_EXTRA
    ndq = nr = 0.0
    for j in range(dq.shape[0]):
        ndq += dq[j] * dq[j]
        nr += r[j] * r[j]
    ndq, nr = math.sqrt(ndq), math.sqrt(nr)
    f0, f1, f2, f3 = S[S_PHI], S[S_PHI + 1], S[S_PHI + 2], S[S_PHI + 3]
    beta = f0 + ndq * f1 + f2 + f3  # (28) beta^ = Q^T phi^, Q = [1, |dq|, 1, 1]
    k_rob = 0.0
    if g[G_BOUND] != 0.0:
        den = nr + g[G_EPS]  # robust term of (29): -beta r / (|r| + eps), 0 at r = 0
        if g[G_KROB] > 0.0 and beta > g[G_KROB] * den:  # its slope capped at k_rob
            den = beta / g[G_KROB]
        if den != 0.0:
            k_rob = -beta / den
        gp, lk = g[G_GPHI], g[G_LEAK]
        Z[N], Z[N + 1] = gp * (nr - lk * f0), gp * (ndq * nr - lk * f1)
        Z[N + 2], Z[N + 3] = gp * (nr - lk * f2), gp * (nr - lk * f3)
    return beta, k_rob


@jit
def torque(g: Array, S: Array, W: Array, Z: Array, wk: Array, mats: tuple[Array, ...], network: bool,
           k_rob: float, F_used: float, row: Array) -> float:
    """(29) tau = tau_e + h^ - K_d r + W^T zeta - beta r / |r| into the row with its terms;
    returns the Lyapunov candidate (33) with W* = 0, phi* = 0: r^T M^ r / 2 + |W^|^2 / (2 g_W)
    + |phi^|^2 / (2 g_phi) [J]."""
    M, C, G, H = mats[0], mats[1], mats[2], mats[4]
    N, n = W.shape
    rmr = 0.0
    for j in range(n):
        nn = 0.0
        if network:
            for i in range(N):
                nn += Z[i] * W[i, j]
        m_dd = c_d = mr = 0.0  # (23) h^ = M^ ddq_r + C^ dq_r + G^
        for i in range(n):
            m_dd += M[j, i] * wk[2, i]
            c_d += C[j, i] * wk[0, i]
            mr += M[j, i] * wk[1, i]
        hh = m_dd + c_d + G[j]
        rmr += wk[1, j] * mr
        te = H[0, j] * F_used  # tau_e = H^T [F, 0]^T
        rob = k_rob * wk[1, j]
        row[C_TAU + j] = te + hh - g[G_KD] * wk[1, j] + nn + rob
        row[C_R + j], row[C_HHAT + j], row[C_NN + j], row[C_ROB + j], row[C_TAUE + j] = (
            wk[1, j], hh, nn, rob, te)
    f0, f1, f2, f3 = S[S_PHI], S[S_PHI + 1], S[S_PHI + 2], S[S_PHI + 3]
    lyap = 0.5 * rmr
    lyap += 0.5 * S[S_WSQ] / g[G_GW]
    return lyap + 0.5 * (f0 * f0 + f1 * f1 + f2 * f2 + f3 * f3) / g[G_GPHI]


@jit
def law_command(g: Array, ref: Array, arm: Array, rbf: Array, info: Array, S: Array, W: Array, Z: Array,
                wk: Array, mats: tuple[Array, ...], t: float, q: Array, dq: Array, F: float,
                row: Array) -> bool:
    """Torque (29) at t [s], q [rad], dq [rad/s], measured F [N] into row's tau, with the
    command's diagnostics and the reading; no state change. False when H is exactly singular."""
    M, C, G, x, H, dH, Hp, dHp, Hm, T, y = mats
    n = q.shape[0]
    arm_terms(arm, q, dq, M, C, G, x, H, dH)
    F_used = observed_force(g, S, x[0], F)
    dx0 = dx1 = 0.0
    for j in range(n):
        dx0 += H[0, j] * dq[j]
        dx1 += H[1, j] * dq[j]
    y[0], y[1] = dx0, dx1
    task_errors(g, ref, S, t, F_used, x, y, T)
    smin, big = sigma_min(H)
    mu = joint_errors(H, dH, q, dq, T, ref[REF_QC:REF_QC + n], g[G_RED], g[G_KC], smin, big, g[G_SING], wk,
                      Hp, dHp, Hm, row)
    if mu < 0.0:
        return False
    for j in range(n):  # y = [r, F, q, dq] of (24)
        y[j], y[n + 1 + j], y[2 * n + 1 + j] = wk[1, j], q[j], dq[j]
    y[n] = F_used
    N = W.shape[0]
    top = rbf_activations(rbf, info, y, Z)
    present = top > 0.0 or top != top  # all exactly 0 (or skipped): W^T zeta = 0, dW = 0
    Z[N + 4] = 1.0 if present else 0.0
    beta, k_rob = bound(g, S, Z, dq, wk[1])
    lyap = torque(g, S, W, Z, wk, mats, present and g[G_NET] != 0.0, k_rob, F_used, row)
    row[C_XDES], row[C_XDES + 1], row[C_FDES] = T[10], T[11], T[12]
    row[C_BETA], row[C_WNORM], row[C_LYAP] = beta, math.sqrt(S[S_WSQ]), lyap
    row[C_ZMAX] = 0.0 if top < 0.0 else top
    row[C_MEAS], row[C_FUSED], row[C_KAPPA], row[C_SMIN], row[C_DAMP] = F, F_used, T[13], smin, mu
    row[C_SING] = 1.0 if smin < g[G_SING] else 0.0
    Z[N + 5] = x[0]
    return True


@jit
def law_adapt(g: Array, S: Array, W: Array, Z: Array, row: Array, dt: float) -> None:
    """One explicit Euler step of (31)-(32) over dt [s] with the rates of the command in
    ``row`` and ``Z``, in place: W^ += dt dW with dW = -Gamma_W zeta r^T (and the leakage
    w_leakage), phi^ += dt dphi; the force observer and the stiffness estimate move too."""
    N, n = W.shape
    moved = False
    net = g[G_NET] != 0.0
    if g[G_WLEAK] > 0.0 and net and S[S_WSQ] > 0.0:  # W^ decays where nothing drives it
        decay = math.exp(-g[G_WLEAK] * dt)
        for i in range(N):
            for j in range(n):
                W[i, j] *= decay
        moved = True
    if Z[N + 4] != 0.0 and net:
        k = -g[G_GW] * dt
        for j in range(n):
            kr = k * row[C_R + j]
            for i in range(N):
                W[i, j] += Z[i] * kr
        moved = True
    if moved:
        sq = 0.0
        for i in range(N):
            for j in range(n):
                sq += W[i, j] * W[i, j]
        S[S_WSQ] = sq
    if g[G_FALPHA] > 0.0:
        S[S_FORCE] = row[C_FUSED]
        S[S_X1PREV] = Z[N + 5]
    if g[G_KALPHA] > 0.0:  # F = kappa p in contact: forgetting least squares on (p, F)
        pen = Z[N + 5] - g[G_X1E]
        F = row[C_MEAS]
        if F > ESTIMATE_MIN_FORCE and pen > 0.0:
            a = g[G_KALPHA]
            S[S_FP] += a * (F * pen - S[S_FP])
            S[S_PP] += a * (pen * pen - S[S_PP])
            S[S_KAPPA] = S[S_FP] / S[S_PP]
    if g[G_BOUND] != 0.0:
        for i in range(4):
            S[S_PHI + i] += dt * Z[N + i]


@jit
def rc_command(g: Array, ref: Array, arm: Array, S: Array, Z: Array, wk: Array, mats: tuple[Array, ...],
               t: float, q: Array, dq: Array, F: float, row: Array) -> bool:
    """The baseline's torque (:mod:`hfpc.control.raibert_craig`) at t [s], q [rad], dq [rad/s],
    measured F [N] into row's tau, with its diagnostics; g: kp_force, ki_force, kv_force,
    integral_limit, kp_pos, kd_pos, nominal kappa. False when H is exactly singular."""
    M, C, G, x, H, dH, Hp, dHp, Hm, T, y = mats
    n = q.shape[0]
    arm_terms(arm, q, dq, M, C, G, x, H, dH)
    x1s, x2s, dx2s, _ddx2s, Fs, dFs, _ddFs = reference(ref, t)
    dx0 = dx1 = 0.0
    for j in range(n):
        dx0 += H[0, j] * dq[j]
        dx1 += H[1, j] * dq[j]
    f_err = F - Fs  # the paper's sign convention: F~ = F - F_s
    f_force = Fs - g[0] * f_err + g[1] * S[S_INTEGRAL] - g[2] * dx0
    f_pos = -g[4] * (x[1] - x2s) - g[5] * (dx1 - dx2s)
    T[0], T[1], T[2], T[3], T[4], T[5] = 0.0, 0.0, dx0 - dFs / g[6], dx1 - dx2s, 0.0, 0.0
    T[6], T[7], T[8], T[9], T[14] = f_err, x[0] - x1s, x[1] - x2s, g[6] * dx0, 0.0  # dF: kappa_nom dx1
    smin, big = sigma_min(H)
    # r = H+ (dx - dx_d) + H- dq, dq_s = 0
    if joint_errors(H, dH, q, dq, T, ref[REF_QC:REF_QC + n], HOLD, 0.0, smin, big, 0.0, wk, Hp, dHp, Hm,
                    row) < 0.0:
        return False
    for j in range(n):
        tf, tp = H[0, j] * f_force, H[1, j] * f_pos  # H^T S f, H^T (I - S) f
        row[C_TAU + j] = tf + tp + G[j]
        row[C_R + j], row[C_HHAT + j], row[C_NN + j], row[C_ROB + j], row[C_TAUE + j] = (
            wk[1, j], G[j], 0.0, tp, tf)
        wk[0, j], wk[2, j] = dq[j] - wk[1, j], 0.0
    row[C_XDES], row[C_XDES + 1], row[C_FDES] = x1s, x2s, Fs
    row[C_BETA], row[C_ZMAX], row[C_WNORM], row[C_LYAP] = 0.0, 0.0, 0.0, 0.0
    row[C_MEAS], row[C_FUSED], row[C_KAPPA] = F, F, g[6]
    row[C_SMIN], row[C_DAMP], row[C_SING] = smin, 0.0, 0.0
    Z[Z.shape[0] - 1] = f_err
    return True


@jit
def rc_adapt(g: Array, S: Array, Z: Array, dt: float) -> None:
    """I += dt (F_s - F) [N s], then the anti-windup clamp |ki_force I| <= integral_limit."""
    lim = g[3] / g[1] if g[1] > 0.0 else 0.0
    S[S_INTEGRAL] = min(max(S[S_INTEGRAL] - dt * Z[Z.shape[0] - 1], -lim), lim)


@jit
def command(kind: int, g: Array, ref: Array, arm: Array, rbf: Array, info: Array, S: Array, W: Array,
            Z: Array, wk: Array, mats: tuple[Array, ...], t: float, q: Array, dq: Array, F: float,
            row: Array) -> bool:
    """The command of controller ``kind`` (LAW or RAIBERT_CRAIG) into ``row``; no state change."""
    if kind == RAIBERT_CRAIG:
        return rc_command(g, ref, arm, S, Z, wk, mats, t, q, dq, F, row)
    return law_command(g, ref, arm, rbf, info, S, W, Z, wk, mats, t, q, dq, F, row)


@jit
def adapt(kind: int, g: Array, S: Array, W: Array, Z: Array, row: Array, dt: float) -> None:
    """Controller ``kind``'s adaptive state over one physics step of dt [s], from ``row``."""
    if kind == RAIBERT_CRAIG:
        rc_adapt(g, S, Z, dt)
    else:
        law_adapt(g, S, W, Z, row, dt)
