"""What every plant does around the controller in one physics step, compiled: the sensor
reading and its faults, the torque clip, the wall's faults, the unknown torque u, the
step's row; and the paper's ideal plant, whose whole step is compiled.

The plant's constants are the block ``P`` of the episode's :class:`~hfpc.sim.blob.Blob`
(the P_* slots) and its state the block ``PS`` (the PS_* slots). The faults are data:
their windows and amplitudes in P (the semantics are :mod:`hfpc.sim.faults`'), read by
every step; each step's row gets the fault FLAG_* bits that were active, from which
:mod:`hfpc.sim.faults` writes the events.
"""

from __future__ import annotations

import math

import numpy as np

from hfpc.control.command import Array, Ints
from hfpc.control.kernel import (
    C_CONTACT,
    C_FDES,
    C_FERR,
    C_FORCE,
    C_HHAT,
    C_Q,
    C_QD,
    C_T,
    C_TAU,
    C_U,
    C_X,
    adapt,
    command,
)  # fmt: skip
from hfpc.jit import jit
from hfpc.model.arm_kernel import arm_terms
from hfpc.sim.blob import unpack

(P_KIND, P_DT, P_AMP, P_FREQ, P_FAULTS, P_DROP0, P_DROP1, P_SPIKE, P_PERIOD, P_TAULIM, P_RETRACT,
 P_RET0, P_RET1, P_STIFF, P_STIFF_T, P_WALL_X, P_KAPPA, P_WALL_C, P_SOLREF0, P_SOLREF1,
 P_ARMING, P_FR) = range(22)  # fmt: skip
"""P: the plant's constants; P_FR on, the viscous friction of each joint [N m s/rad]."""


def plant_size(n: int) -> int:
    """Entries of P for n joints."""
    return P_FR + n


(PS_NEXT_SPIKE, PS_T_LAST, PS_STATUS, PS_K, PS_K_MAX, PS_WARN0, PS_PENDING, PS_MEAS, PS_T, PS_ARMED,
 PS_READING, PS_Q) = range(12)  # fmt: skip
"""PS: the plant's state. PS_ARMED: 1 when the next call is the first of a step (RK4 calls the
callback four times a step at three different times, so Python steps it one step at a time
and arms each). PS_READING: MuJoCo's sensor value right after the last step of the last
batch [N], which the next batch's first step reads (a user's mj_forward in between
recomputes the sensor: the reading must not become fresher for it). PS_Q on: the ideal
plant's state, q (n) [rad] then dq (n) [rad/s]."""


def plant_state_size(n: int) -> int:
    """Entries of PS for n joints."""
    return PS_Q + 2 * n


def work_size(n: int) -> int:
    """The ideal plant's RK4 work array for n joints: 4 stages (8n), the stage state (2n),
    tau (n), q, dq (2n), then the solve's M (n^2) and right-hand side (n)."""
    return 13 * n + n * n + n


FLAG_DROPOUT, FLAG_SPIKE, FLAG_RETRACT, FLAG_STIFF = 1, 2, 4, 8
"""Bits of a step's fault flags: dropout on, a spike this step, the wall retracted, the
stiffness stepped."""

OK, NON_FINITE, SINGULAR_H, MUJOCO_WARNING = 0, 1, 2, 3
"""PS_STATUS: running; halted on a non-finite state, an exactly singular H, a MuJoCo warning."""


@jit
def sense(P: Array, PS: Array, t: float, reading: float, error: float) -> tuple[float, int]:
    """(the reading the controller gets [N], fault bits) at t [s] from the sensor's ``reading``
    plus its ``error`` (noise and bias) [N]: a dropout reads exactly 0 N, a spike adds its
    amplitude at the first step with t >= k spike_period (k = 1, 2, ...)."""
    out = reading + error
    bits = 0
    if P[P_FAULTS] == 0.0:
        return out, bits
    if P[P_DROP0] <= t < P[P_DROP1]:
        out = 0.0
        bits |= FLAG_DROPOUT
    period = P[P_PERIOD]
    if P[P_SPIKE] != 0.0 and period > 0.0 and t >= PS[PS_NEXT_SPIKE] - 1e-12:
        # the next multiple of the period after t in one step (adding the period in a loop
        # could run for ever when it is below the spacing of floats near t)
        k = math.floor((t + 1e-12) / period) + 1
        PS[PS_NEXT_SPIKE] = max(k * period, np.nextafter(t, np.inf))
        out += P[P_SPIKE]
        bits |= FLAG_SPIKE
    return out, bits


@jit
def wall_state(P: Array, t: float) -> tuple[float, float, int]:
    """(wall offset away from the arm [m], true stiffness [N/m] or 0 if unchanged, fault
    bits) at t [s]."""
    if P[P_FAULTS] == 0.0:
        return 0.0, 0.0, 0
    bits = 0
    offset = stiff = 0.0
    if P[P_RETRACT] > 0.0 and P[P_RET0] <= t < P[P_RET1]:
        offset = P[P_RETRACT]
        bits |= FLAG_RETRACT
    if P[P_STIFF] > 0.0 and t >= P[P_STIFF_T]:
        stiff = P[P_STIFF]
        bits |= FLAG_STIFF
    return offset, stiff, bits


@jit
def clip(P: Array, row: Array, n: int) -> None:
    """Each applied joint torque clipped to +-tau_limit [N m] (0: unlimited)."""
    lim = P[P_TAULIM]
    if P[P_FAULTS] != 0.0 and lim > 0.0:
        for j in range(n):
            row[C_TAU + j] = min(max(row[C_TAU + j], -lim), lim)


@jit
def unknown_torque(true_arm: Array, mats: tuple[Array, ...], P: Array, wk: Array, q: Array, dq: Array,
                   t_d: float, row: Array) -> None:
    """u = (h(y) - h^(y)) + F_e dq + T_d [N m] into row: what the law does not know, from (22)
    and (29), with the TRUE arm's terms at (q, dq), the command's dq_r and ddq_r (wk[0],
    wk[2]) and h^, the true viscous friction and the applied T_d. With r = dq - dq_r the
    plant (1) and the torque (29) give the closed loop M r' = -(K_d + C) r + W^T zeta -
    beta r/|r| - u (plus the contact term's mismatch, zero when the kinematics are exact
    and F is read without delay or noise). t_d: the time [s] T_d was applied at."""
    M, C, G, x, H, dH = mats[0], mats[1], mats[2], mats[3], mats[4], mats[5]
    arm_terms(true_arm, q, dq, M, C, G, x, H, dH)
    n = q.shape[0]
    for j in range(n):
        m_dd = c_d = 0.0
        for i in range(n):
            m_dd += M[j, i] * wk[2, i]
            c_d += C[j, i] * wk[0, i]
        row[C_U + j] = m_dd + c_d + G[j] - row[C_HHAT + j] + P[P_FR + j] * dq[j] + disturbance(P, t_d, j)


@jit
def disturbance(P: Array, t: float, j: int) -> float:
    """Joint j's T_d(t) [N m]: the paper's amplitude (cos(w t), sin(w t)) on joints 1 and 2,
    and on from there cos and sin in turn (joint 3: amplitude cos(w t))."""
    amp, w = P[P_AMP], P[P_FREQ]
    return amp * math.cos(w * t) if j % 2 == 0 else amp * math.sin(w * t)


@jit
def close_row(row: Array, force: float, contact: bool) -> None:
    """The step's true contact force [N] and contact flag, and F - F_s."""
    row[C_FORCE] = force
    row[C_CONTACT] = 1.0 if contact else 0.0
    row[C_FERR] = force - row[C_FDES]


@jit
def contact_force(P: Array, x1: float, dx1: float, x1e: float, kappa: float) -> float:
    """The ideal wall's F [N] at tip x1 [m], rate dx1 [m/s]: kappa pen + c dx1, never pulling."""
    pen = x1 - x1e
    if pen <= 0.0:
        return 0.0
    return max(0.0, kappa * pen + P[P_WALL_C] * dx1)


@jit
def _accel(arm: Array, mats: tuple[Array, ...], P: Array, t: float, s: Array, tau: Array, x1e: float,
           kappa: float, out: Array, o: int) -> None:
    """The ideal plant's (dq, ddq) at (t [s], s = (q, dq)) with the torque held [N m], into
    out[o:o + 2n]: M ddq = tau - C dq - G - F_e dq - T_d - H^T [F, 0]^T; out[11n:13n] holds
    q, dq, out[13n:] the solve's scratch (:func:`work_size`)."""
    M, C, G, x, H, dH = mats[0], mats[1], mats[2], mats[3], mats[4], mats[5]
    n = tau.shape[0]
    q, dq = out[11 * n:12 * n], out[12 * n:13 * n]
    for j in range(n):
        q[j], dq[j] = s[j], s[n + j]
    arm_terms(arm, q, dq, M, C, G, x, H, dH)
    dx1 = 0.0
    for j in range(n):
        dx1 += H[0, j] * dq[j]
    f = contact_force(P, x[0], dx1, x1e, kappa)
    if n == 2:  # the paper's arm: Cramer's rule, the arithmetic of every two-link result
        b1 = tau[0] - (C[0, 0] * dq[0] + C[0, 1] * dq[1]) - G[0] - P[P_FR] * dq[0] - disturbance(P, t, 0) \
            - H[0, 0] * f
        b2 = tau[1] - (C[1, 0] * dq[0] + C[1, 1] * dq[1]) - G[1] - P[P_FR + 1] * dq[1] \
            - disturbance(P, t, 1) - H[0, 1] * f
        det = M[0, 0] * M[1, 1] - M[0, 1] * M[0, 1]
        out[o], out[o + 1] = s[2], s[3]
        out[o + 2], out[o + 3] = (M[1, 1] * b1 - M[0, 1] * b2) / det, (M[0, 0] * b2 - M[0, 1] * b1) / det
        return
    L, b = out[13 * n:13 * n + n * n].reshape((n, n)), out[13 * n + n * n:13 * n + n * n + n]
    for j in range(n):
        cd = 0.0
        for i in range(n):
            cd += C[j, i] * dq[i]
        b[j] = tau[j] - cd - G[j] - P[P_FR + j] * dq[j] - disturbance(P, t, j) - H[0, j] * f
        out[o + j] = s[n + j]
    cholesky_solve(M, L, b)
    for j in range(n):
        out[o + n + j] = b[j]


@jit
def cholesky_solve(A: Array, L: Array, b: Array) -> None:
    """b := A^-1 b for a symmetric positive definite A (n, n), by its Cholesky factor in L."""
    n = b.shape[0]
    for i in range(n):
        for j in range(i + 1):
            v = A[i, j]
            for k in range(j):
                v -= L[i, k] * L[j, k]
            L[i, j] = math.sqrt(v) if i == j else v / L[j, j]
    for i in range(n):  # L y = b
        v = b[i]
        for k in range(i):
            v -= L[i, k] * b[k]
        b[i] = v / L[i, i]
    for i in range(n - 1, -1, -1):  # L^T z = y
        v = b[i]
        for k in range(i + 1, n):
            v -= L[k, i] * b[k]
        b[i] = v / L[i, i]


@jit
def rk4(arm: Array, mats: tuple[Array, ...], P: Array, t: float, s: Array, tau: Array, x1e: float,
        kappa: float, k: Array) -> None:
    """Classical RK4 over dt with the torque held, in place: s += dt / 6 (k1 + 2 k2 + 2 k3 + k4);
    k (:func:`work_size`) holds the stages, the intermediate state, the torque and q, dq."""
    dt = P[P_DT]
    h = dt / 2
    m = s.shape[0]  # 2n
    st = k[4 * m:5 * m]
    _accel(arm, mats, P, t, s, tau, x1e, kappa, k, 0)
    for i in range(m):
        st[i] = s[i] + h * k[i]
    _accel(arm, mats, P, t + h, st, tau, x1e, kappa, k, m)
    for i in range(m):
        st[i] = s[i] + h * k[m + i]
    _accel(arm, mats, P, t + h, st, tau, x1e, kappa, k, 2 * m)
    for i in range(m):
        st[i] = s[i] + dt * k[2 * m + i]
    _accel(arm, mats, P, t + dt, st, tau, x1e, kappa, k, 3 * m)
    w = dt / 6.0
    for i in range(m):
        s[i] = s[i] + w * (k[i] + 2 * k[m + i] + 2 * k[2 * m + i] + k[3 * m + i])


@jit
def ideal_steps(data: Array, lay: Ints, rows: Array, flags: Array, errors: Array, k: int,
                work: Array) -> int:
    """Up to k physics steps of the ideal plant into rows[:k] (and their fault bits); returns
    the rows written (fewer when PS_STATUS halts). errors: each step's sensor error [N]."""
    (g, ref, arm, true_arm, rbf, info, S, W, Z, _Zs, wk, mats, P, PS, _scratch, q, dq) = unpack(data, lay)
    kind, dt = int(P[P_KIND]), P[P_DT]
    n = q.shape[0]
    s = PS[PS_Q:PS_Q + 2 * n]
    tau = work[10 * n:11 * n]
    M, C, G, x, H, dH = mats[0], mats[1], mats[2], mats[3], mats[4], mats[5]
    for i in range(k):
        t = PS[PS_T]
        for j in range(2 * n):
            if not math.isfinite(s[j]):
                PS[PS_STATUS] = NON_FINITE
                return i
        offset, stiff, bits = wall_state(P, t)
        x1e, kappa = P[P_WALL_X] + offset, stiff if stiff > 0.0 else P[P_KAPPA]
        row = rows[i]
        for j in range(n):
            q[j], dq[j] = s[j], s[n + j]
        arm_terms(true_arm, q, dq, M, C, G, x, H, dH)
        x1, x2 = x[0], x[1]
        dx1 = 0.0
        for j in range(n):
            dx1 += H[0, j] * dq[j]
        force = contact_force(P, x1, dx1, x1e, kappa)
        measured, sbits = sense(P, PS, t, force, errors[i])
        if not command(kind, g, ref, arm, rbf, info, S, W, Z, wk, mats, t, q, dq, measured, row):
            PS[PS_STATUS] = SINGULAR_H
            return i
        clip(P, row, n)
        row[C_T] = t
        for j in range(n):
            tau[j] = row[C_TAU + j]
            q[j], dq[j] = s[j], s[n + j]
            row[C_Q + j], row[C_QD + j] = q[j], dq[j]
        row[C_X], row[C_X + 1] = x1, x2
        close_row(row, force, force > 0.0)
        rk4(true_arm, mats, P, t, s, tau, x1e, kappa, work)
        PS[PS_T] = t + dt
        adapt(kind, g, S, W, Z, row, dt)
        for j in range(n):
            q[j], dq[j] = row[C_Q + j], row[C_QD + j]
        unknown_torque(true_arm, mats, P, wk, q, dq, t, row)
        flags[i] = bits | sbits
    return k


@jit
def py_command(data: Array, lay: Ints, kind: int, t: float, q: Array, dq: Array, F: float,
               row: Array) -> bool:
    """:func:`hfpc.control.kernel.command` on the blocks of one buffer (from Python)."""
    (g, ref, arm, _true, rbf, info, S, W, Z, _Zs, wk, mats, _P, _PS, _scratch, _q, _dq) = unpack(data, lay)
    return command(kind, g, ref, arm, rbf, info, S, W, Z, wk, mats, t, q, dq, F, row)


@jit
def py_adapt(data: Array, lay: Ints, kind: int, row: Array, dt: float) -> None:
    """:func:`hfpc.control.kernel.adapt` on the blocks of one buffer (from Python)."""
    (g, _ref, _arm, _true, _rbf, _info, S, W, Z, _Zs, _wk, _mats, _P, _PS, _s, _q, _dq) = unpack(data, lay)
    adapt(kind, g, S, W, Z, row, dt)


@jit
def py_rk4(data: Array, lay: Ints, t: float, s: Array, tau: Array, work: Array) -> float:
    """One RK4 step of the ideal plant from (t [s], s = (q, dq)) with the torque tau [N m]
    held, in place (the wall without faults); returns the contact force [N] at s before it."""
    (_g, _ref, _arm, true_arm, _r, _i, _S, _W, _Z, _Zs, _wk, mats, P, _PS, _sc, q, dq) = unpack(data, lay)
    M, C, G, x, H, dH = mats[0], mats[1], mats[2], mats[3], mats[4], mats[5]
    n = q.shape[0]
    dx1 = 0.0
    for j in range(n):
        q[j], dq[j] = s[j], s[n + j]
    arm_terms(true_arm, q, dq, M, C, G, x, H, dH)
    for j in range(n):
        dx1 += H[0, j] * dq[j]
    force = contact_force(P, x[0], dx1, P[P_WALL_X], P[P_KAPPA])
    rk4(true_arm, mats, P, t, s, tau, P[P_WALL_X], P[P_KAPPA], work)
    return force
