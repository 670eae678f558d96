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

from typing import NamedTuple

import numpy as np

from hfpc.control.command import Array
from hfpc.model.arm import Arm
from hfpc.scenario import Scenario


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


def rc_blocks(s: Scenario, arm: Arm) -> dict[str, Array]:
    """The baseline's blocks of the episode buffer (:mod:`hfpc.sim.blob`): its gains
    (:class:`RcGains` order), the reference, the nominal arm; its state is the force
    integral (compiled in :func:`hfpc.control.kernel.rc_command`)."""
    from hfpc.control.kernel import SCRATCH_EXTRA, initial_state
    from hfpc.control.law import reference_block
    from hfpc.control.rbf import inputs

    y = inputs(arm.n)
    return {
        "g": np.array(RcGains.of(s), dtype=float), "ref": reference_block(s, arm),
        "arm": arm.consts, "rbf": np.zeros((0, y + 2)), "info": np.ones(2 + y),
        "S": initial_state(s.nominal_stiffness), "W": np.zeros((0, arm.n)), "Z": np.zeros(SCRATCH_EXTRA),
        "Zs": np.zeros(SCRATCH_EXTRA),
    }  # fmt: skip
