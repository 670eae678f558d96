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
from typing import Final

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
from hfpc.model.arm_kernel import two_link_terms
from hfpc.sim.blob import unpack

(P_KIND, P_DT, P_AMP, P_FREQ, P_FR1, P_FR2, P_FAULTS, P_DROP0, P_DROP1, P_SPIKE, P_PERIOD, P_TAULIM,
 P_RETRACT, P_RET0, P_RET1, P_STIFF, P_STIFF_T, P_WALL_X, P_KAPPA, P_WALL_C, P_SOLREF0,
 P_SOLREF1, P_ARMING) = range(23)  # fmt: skip
PLANT_SIZE: Final = 23

(PS_NEXT_SPIKE, PS_T_LAST, PS_STATUS, PS_K, PS_K_MAX, PS_WARN0, PS_PENDING, PS_MEAS, PS_TD1, PS_TD2,
 PS_Q1, PS_Q2, PS_DQ1, PS_DQ2, PS_T) = range(15)  # fmt: skip
PLANT_STATE_SIZE: Final = 17
PS_ARMED: Final = 15
"""1: the next call is the first of a step (RK4 calls the callback four times a step at
three different times, so Python steps it one step at a time and arms each)."""
PS_READING: Final = 16
"""MuJoCo: the sensor's value right after the last step of the last batch [N], which the
next batch's first step reads (a user's mj_forward in between recomputes the sensor: the
reading must not become fresher for it)."""
WORK_SIZE: Final = 26
"""The ideal plant's RK4 work array: 4 stages (16), the stage state (4), tau (2), q, dq (4)."""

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
                   td1: float, td2: float, row: Array) -> None:
    """u = (h(y) - h^(y)) + F_e dq + T_d [N m] into row: what the law does not know, from (22)
    and (29), with the TRUE arm's terms at (q, dq), the command's dq_r and ddq_r (wk[0],
    wk[2]) and h^, the true viscous friction and the applied T_d. With r = dq - dq_r the
    plant (1) and the torque (29) give the closed loop M r' = -(K_d + C) r + W^T zeta -
    beta r/|r| - u (plus the contact term's mismatch, zero when the kinematics are exact
    and F is read without delay or noise)."""
    M, C, G, x, H, dH = mats[0], mats[1], mats[2], mats[3], mats[4], mats[5]
    two_link_terms(true_arm, q, dq, M, C, G, x, H, dH)
    n = q.shape[0]
    for j in range(n):
        m_dd = c_d = 0.0
        for i in range(n):
            m_dd += M[j, i] * wk[2, i]
            c_d += C[j, i] * wk[0, i]
        fr = P[P_FR1] if j == 0 else P[P_FR2]
        td = td1 if j == 0 else td2
        row[C_U + j] = m_dd + c_d + G[j] - row[C_HHAT + j] + fr * dq[j] + td


@jit
def disturbance(P: Array, t: float) -> tuple[float, float]:
    """T_d(t) = amplitude (cos(w t), sin(w t)) [N m]."""
    amp, w = P[P_AMP], P[P_FREQ]
    return amp * math.cos(w * t), amp * math.sin(w * t)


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
    out[o:o + 4]: M ddq = tau - C dq - G - F_e dq - T_d - H^T [F, 0]^T; out[22:26] holds q, dq."""
    M, C, G, x, H, dH = mats[0], mats[1], mats[2], mats[3], mats[4], mats[5]
    q, dq = out[22:24], out[24:26]
    q[0], q[1], dq[0], dq[1] = s[0], s[1], s[2], s[3]
    two_link_terms(arm, q, dq, M, C, G, x, H, dH)
    f = contact_force(P, x[0], H[0, 0] * dq[0] + H[0, 1] * dq[1], x1e, kappa)
    td1, td2 = disturbance(P, t)
    b1 = tau[0] - (C[0, 0] * dq[0] + C[0, 1] * dq[1]) - G[0] - P[P_FR1] * dq[0] - td1 - H[0, 0] * f
    b2 = tau[1] - (C[1, 0] * dq[0] + C[1, 1] * dq[1]) - G[1] - P[P_FR2] * dq[1] - td2 - H[0, 1] * f
    det = M[0, 0] * M[1, 1] - M[0, 1] * M[0, 1]
    out[o], out[o + 1] = s[2], s[3]
    out[o + 2], out[o + 3] = (M[1, 1] * b1 - M[0, 1] * b2) / det, (M[0, 0] * b2 - M[0, 1] * b1) / det


@jit
def rk4(arm: Array, mats: tuple[Array, ...], P: Array, t: float, s: Array, tau: Array, x1e: float,
        kappa: float, k: Array) -> None:
    """Classical RK4 over dt with the torque held, in place: s += dt / 6 (k1 + 2 k2 + 2 k3 + k4);
    k (WORK_SIZE,) holds the stages, the intermediate state, the torque and q, dq."""
    dt = P[P_DT]
    h = dt / 2
    st = k[16:20]
    _accel(arm, mats, P, t, s, tau, x1e, kappa, k, 0)
    for i in range(4):
        st[i] = s[i] + h * k[i]
    _accel(arm, mats, P, t + h, st, tau, x1e, kappa, k, 4)
    for i in range(4):
        st[i] = s[i] + h * k[4 + i]
    _accel(arm, mats, P, t + h, st, tau, x1e, kappa, k, 8)
    for i in range(4):
        st[i] = s[i] + dt * k[8 + i]
    _accel(arm, mats, P, t + dt, st, tau, x1e, kappa, k, 12)
    w = dt / 6.0
    for i in range(4):
        s[i] = s[i] + w * (k[i] + 2 * k[4 + i] + 2 * k[8 + i] + k[12 + i])


@jit
def ideal_steps(data: Array, lay: Ints, rows: Array, flags: Array, errors: Array, k: int,
                work: Array) -> int:
    """Up to k physics steps of the ideal plant into rows[:k] (and their fault bits); returns
    the rows written (fewer when PS_STATUS halts). errors: each step's sensor error [N]."""
    (g, ref, arm, true_arm, rbf, info, S, W, Z, _Zs, wk, mats, P, PS, _scratch, q, dq) = unpack(data, lay)
    kind, dt = int(P[P_KIND]), P[P_DT]
    s = PS[PS_Q1:PS_Q1 + 4]
    tau = work[20:22]
    M, C, G, x, H, dH = mats[0], mats[1], mats[2], mats[3], mats[4], mats[5]
    for i in range(k):
        t = PS[PS_T]
        if not (math.isfinite(s[0]) and math.isfinite(s[1]) and math.isfinite(s[2]) and math.isfinite(s[3])):
            PS[PS_STATUS] = NON_FINITE
            return i
        offset, stiff, bits = wall_state(P, t)
        x1e, kappa = P[P_WALL_X] + offset, stiff if stiff > 0.0 else P[P_KAPPA]
        row = rows[i]
        q[0], q[1], dq[0], dq[1] = s[0], s[1], s[2], s[3]
        two_link_terms(true_arm, q, dq, M, C, G, x, H, dH)
        x1, x2 = x[0], x[1]
        force = contact_force(P, x1, H[0, 0] * dq[0] + H[0, 1] * dq[1], x1e, kappa)
        measured, sbits = sense(P, PS, t, force, errors[i])
        if not command(kind, g, ref, arm, rbf, info, S, W, Z, wk, mats, t, q, dq, measured, row):
            PS[PS_STATUS] = SINGULAR_H
            return i
        clip(P, row, 2)
        tau[0], tau[1] = row[C_TAU], row[C_TAU + 1]
        q[0], q[1], dq[0], dq[1] = s[0], s[1], s[2], s[3]
        row[C_T], row[C_Q], row[C_Q + 1], row[C_QD], row[C_QD + 1] = t, q[0], q[1], dq[0], dq[1]
        row[C_X], row[C_X + 1] = x1, x2
        close_row(row, force, force > 0.0)
        rk4(true_arm, mats, P, t, s, tau, x1e, kappa, work)
        PS[PS_T] = t + dt
        adapt(kind, g, S, W, Z, row, dt)
        q[0], q[1], dq[0], dq[1] = row[C_Q], row[C_Q + 1], row[C_QD], row[C_QD + 1]
        td1, td2 = disturbance(P, t)
        unknown_torque(true_arm, mats, P, wk, q, dq, td1, td2, row)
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
    q[0], q[1], dq[0], dq[1] = s[0], s[1], s[2], s[3]
    two_link_terms(true_arm, q, dq, M, C, G, x, H, dH)
    force = contact_force(P, x[0], H[0, 0] * dq[0] + H[0, 1] * dq[1], P[P_WALL_X], P[P_KAPPA])
    rk4(true_arm, mats, P, t, s, tau, P[P_WALL_X], P[P_KAPPA], work)
    return force
