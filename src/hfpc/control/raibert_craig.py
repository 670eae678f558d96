"""Classical hybrid force/position control (Raibert and Craig, 1981): the baseline.

Task space of the paper: x1 along the wall normal (force-controlled), x2
vertical (position-controlled); selection matrix S = diag(1, 0). With the
nominal arm's tip Jacobian H(q) and gravity G^(q) (mass_scale applied):

    tau = H^T (S f_F + (I - S) f_x) + G^(q)

    f_F,1 = F_s + kp_force (F_s - F) + ki_force I - kv_force dx1       [N]
    f_x,2 = kp_pos (x2s - x2) + kd_pos (dx2s - dx2)                     [N]

F is the measured contact force [N] (positive pushing into the wall), dx = H
dq the tip velocity [m/s], I = int (F_s - F) dt [N s] the force integral,
clamped to |ki_force I| <= integral_limit (anti-windup). There is no inertia
decoupling, no friction or disturbance model and no adaptation: unknown
torques are rejected only by the gains and the integral.

Its Command: ``r`` is the velocity-level task error mapped to joints,
``H^-1 (dx - dx_d)`` with ``dx_d = [dF_s / kappa_nom, dx2s]`` [rad/s]; ``h_hat``
is G^; ``tau_e`` the force channel's torque ``H^T S f_F``; ``robust`` the
position channel's ``H^T (I - S) f_x``; network, bound and Lyapunov fields are
zero; ``dforce`` is the model estimate ``kappa_nom dx1`` [N/s].
"""

from __future__ import annotations

import math
from typing import NamedTuple

from hfpc.control.command import Command
from hfpc.control.reference import PaperReference
from hfpc.model.arm import TwoLinkArm
from hfpc.scenario import Scenario

_NO_RATES = (0.0, 0.0, 0.0, 0.0)


class RcGains(NamedTuple):
    """kp_force [N/N], ki_force [1/s], kv_force [N s/m], integral_limit [N], kp_pos [N/m],
    kd_pos [N s/m], stiffness: the nominal kappa [N/m] (diagnostics only)."""

    kp_force: float
    ki_force: float
    kv_force: float
    integral_limit: float
    kp_pos: float
    kd_pos: float
    stiffness: float

    @classmethod
    def of(cls, s: Scenario) -> RcGains:
        return cls(s.rc_kp_force, s.rc_ki_force, s.rc_kv_force, s.rc_integral_limit, s.rc_kp_pos,
                   s.rc_kd_pos, s.nominal_stiffness)  # fmt: skip


def rc_command(g: RcGains, arm: TwoLinkArm, reference: PaperReference, integral: float, t: float,
               q1: float, q2: float, dq1: float, dq2: float, F: float) -> Command:
    """The baseline's torque at t [s], q [rad], dq [rad/s], measured F [N], force integral [N s]."""
    x1s, x2s, dx2s, _ddx2s, Fs, dFs, _ddFs = reference.values(t)
    (_m11, _m12, _m22, _h, g1, g2, x1, x2,
     h11, h12, h21, h22, _dh11, _dh12, _dh21, _dh22) = arm.eval(q1, q2, dq1, dq2)  # fmt: skip
    dx1 = h11 * dq1 + h12 * dq2
    dx2 = h21 * dq1 + h22 * dq2
    f_err = F - Fs  # the paper's sign convention: F~ = F - F_s
    xe1, xe2 = x1 - x1s, x2 - x2s
    f_force = Fs - g.kp_force * f_err + g.ki_force * integral - g.kv_force * dx1
    f_pos = -g.kp_pos * xe2 - g.kd_pos * (dx2 - dx2s)
    tf1, tf2 = h11 * f_force, h12 * f_force  # H^T S f
    tp1, tp2 = h21 * f_pos, h22 * f_pos  # H^T (I - S) f
    det = h11 * h22 - h12 * h21
    v1, v2 = dx1 - dFs / g.stiffness, dx2 - dx2s  # dx - dx_d
    r1, r2 = (h22 * v1 - h12 * v2) / det, (h11 * v2 - h21 * v1) / det  # H^-1 (dx - dx_d)
    a_, b_, c_ = h11 * h11 + h12 * h12, h11 * h21 + h12 * h22, h21 * h21 + h22 * h22
    big = 0.5 * (a_ + c_) + math.sqrt(0.25 * (a_ - c_) * (a_ - c_) + b_ * b_)
    return Command(
        tf1 + tp1 + g1, tf2 + tp2 + g2, r1, r2, dq1 - r1, dq2 - r2, 0.0, 0.0, g1, g2,
        0.0, 0.0, tp1, tp2, tf1, tf2, 0.0, 0.0, 0.0, 0.0, f_err, xe1, xe2, x1, x2,
        g.stiffness * dx1, abs(det) / math.sqrt(big), False, 0.0, x1s, x2s, Fs, _NO_RATES, None,
        F, F, g.stiffness, 0.0,
    )  # fmt: skip


class RaibertCraigController:
    """The baseline as a :class:`~hfpc.control.command.Controller`; its state is the force integral."""

    def __init__(self, gains: RcGains, arm: TwoLinkArm, reference: PaperReference) -> None:
        self.gains = gains
        self.arm = arm
        self.reference = reference
        self.integral = 0.0
        """I = int (F_s - F) dt [N s], clamped."""
        self._lim = gains.integral_limit / gains.ki_force if gains.ki_force > 0.0 else 0.0

    def command(self, t: float, q1: float, q2: float, dq1: float, dq2: float, force: float) -> Command:
        return rc_command(self.gains, self.arm, self.reference, self.integral, t, q1, q2, dq1, dq2, force)

    def advance(self, cmd: Command, dt: float) -> None:
        """I += dt (F_s - F), then the anti-windup clamp |ki_force I| <= integral_limit."""
        lim = self._lim
        self.integral = min(max(self.integral - dt * cmd.force_error, -lim), lim)

    def reset(self) -> None:
        self.integral = 0.0
