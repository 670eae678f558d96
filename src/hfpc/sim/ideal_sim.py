"""The paper's own plant: the analytic two-link arm and the spring wall.

    M(q) ddq + V_m(q, dq) dq + F_e dq + G(q) + T_d(t) = tau - H^T [F, 0]^T,
    F = kappa max(0, x1 - x1e) (+ c dx1 while in contact, never pulling),

with point masses at the link ends, integrated by classical RK4 with the
torque held over the step (fixed step dt). The controller reads F of the
current state without delay (it is the paper's plant, not a sensor), plus
the scenario's sensor noise and bias. It separates what the controller does
from what MuJoCo's contact does.
"""

from __future__ import annotations

import math

import numpy as np

from hfpc.control.fast import FastPaperController
from hfpc.control.law import HybridForcePositionController, Observation
from hfpc.dynamics import TwoLinkTerms
from hfpc.errors import DivergedError
from hfpc.sim.faults import Faults
from hfpc.sim.step import StepRecord
from hfpc.sim.unknowns import Disturbance, ForceSensor

State = tuple[float, float, float, float]
"""(q1, q2, dq1, dq2) [rad, rad/s]."""


class IdealSim:
    """Analytic plant + controller; friction (N m s/rad) per joint, wall at x1e [m].

    The plant is integrated in plain floats; with a FastPaperController the
    controller runs in floats too (``compute``), otherwise ``command(Observation)``.
    """

    def __init__(
        self,
        arm: TwoLinkTerms,
        controller: HybridForcePositionController | FastPaperController,
        q0: np.ndarray,
        *,
        dt: float,
        stiffness: float,
        damping: float,
        wall_x: float,
        friction: tuple[float, float],
        disturbance: Disturbance,
        sensor: ForceSensor,
        model_xml: str = "",
        faults: Faults | None = None,
    ) -> None:
        self.arm = arm
        self.controller = controller
        self.dt = dt
        self.kappa = stiffness
        self.c = damping
        self.x1e = wall_x
        self.friction = friction
        self.disturbance = disturbance
        self.sensor = sensor
        self.model_xml = model_xml
        self.t = 0.0
        self._s: State = (float(q0[0]), float(q0[1]), 0.0, 0.0)
        self.faults = faults or Faults()
        self._x1e0 = wall_x
        self._kappa0 = stiffness
        self._fast = controller if isinstance(controller, FastPaperController) else None

    @property
    def state(self) -> np.ndarray:
        """(q1, q2, dq1, dq2) [rad, rad/s], a copy."""
        return np.array(self._s)

    def contact_force(self, x1: float, dx1: float) -> float:
        """F [N] at tip position x1 [m] and rate dx1 [m/s]."""
        pen = x1 - self.x1e
        if pen <= 0.0:
            return 0.0
        return max(0.0, self.kappa * pen + self.c * dx1)

    def _deriv(self, t: float, q1: float, q2: float, dq1: float, dq2: float,
               tau1: float, tau2: float) -> tuple[float, float]:
        """Joint accelerations [rad/s^2] at (t, state) with the torque held [N m]."""
        (m11, m12, m22), (c1, c2), (g1, g2), (x1, _x2, dx1, _dx2) = self.arm.eval(q1, q2, dq1, dq2)
        h11, h12, _, _ = self.arm.jacobian(q1, q2)
        f = self.contact_force(x1, dx1)
        td1, td2 = self.disturbance(t)
        # tau_e = H^T [F, 0] = F * first row of H
        b1 = tau1 - c1 - g1 - self.friction[0] * dq1 - td1 - h11 * f
        b2 = tau2 - c2 - g2 - self.friction[1] * dq2 - td2 - h12 * f
        det = m11 * m22 - m12 * m12
        return (m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det

    def _rk4(self, t: float, s: State, tau1: float, tau2: float) -> State:
        """Classical RK4 over dt, in the same order of float operations as the array form
        ``s + dt / 6 (k1 + 2 k2 + 2 k3 + k4)``, ``k = (dq, ddq)``."""
        dt = self.dt
        h = dt / 2
        q1, q2, v1, v2 = s
        a1, a2 = self._deriv(t, q1, q2, v1, v2, tau1, tau2)
        b = (v1 + h * a1, v2 + h * a2)
        c1, c2 = self._deriv(t + h, q1 + h * v1, q2 + h * v2, b[0], b[1], tau1, tau2)
        c = (v1 + h * c1, v2 + h * c2)
        e1, e2 = self._deriv(t + h, q1 + h * b[0], q2 + h * b[1], c[0], c[1], tau1, tau2)
        e = (v1 + dt * e1, v2 + dt * e2)
        g1, g2 = self._deriv(t + dt, q1 + dt * c[0], q2 + dt * c[1], e[0], e[1], tau1, tau2)
        w = dt / 6.0
        return (
            q1 + w * (v1 + 2 * b[0] + 2 * c[0] + e[0]),
            q2 + w * (v2 + 2 * b[1] + 2 * c[1] + e[1]),
            v1 + w * (a1 + 2 * c1 + 2 * e1 + g1),
            v2 + w * (a2 + 2 * c2 + 2 * e2 + g2),
        )

    def step(self) -> StepRecord:
        s, t, dt = self._s, self.t, self.dt
        q1, q2, dq1, dq2 = s
        if not (math.isfinite(q1) and math.isfinite(q2) and math.isfinite(dq1) and math.isfinite(dq2)):
            raise DivergedError(f"non-finite state at t = {t:.4f} s")
        self.x1e = self._x1e0 + self.faults.wall_offset(t)
        self.kappa = self.faults.stiffness(t) or self._kappa0
        _, _, _, (x1, x2, dx1, _) = self.arm.eval(q1, q2, dq1, dq2)
        force = self.contact_force(x1, dx1)
        measured = self.faults.measure(t, force + self.sensor.error())
        fast = self._fast
        if fast is not None:
            st = fast.compute(t, q1, q2, dq1, dq2, measured)
            tau1, tau2 = st.tau1, st.tau2
            lim = self.faults.params.tau_limit
            if lim > 0.0:  # Faults.clip in floats
                tau1, tau2 = min(max(tau1, -lim), lim), min(max(tau2, -lim), lim)
        else:
            obs = Observation(t=t, q=np.array(s[:2]), dq=np.array(s[2:]), force=np.array([measured]))
            cmd = self.controller.command(obs)
            tau = self.faults.clip(cmd.tau)
            tau1, tau2 = float(tau[0]), float(tau[1])
        self._s = self._rk4(t, s, tau1, tau2)
        self.t = t + dt
        contact = force > 0.0
        if fast is not None:
            fast.advance_last(dt, st)
            return StepRecord(
                t, q1, q2, dq1, dq2, x1, x2, force, measured, contact, tau1, tau2,
                st.r1, st.r2, st.beta_hat, st.w_norm, st.zeta_max, st.x_s1, st.x_s2, st.F_s,
                st.singular, lazy=(fast.command_from, st),
            )
        self.controller.advance(cmd, dt)
        ref = self.controller.reference(t)
        return StepRecord.from_command(
            t, np.array(s[:2]), np.array(s[2:]), np.array([x1, x2]), force, measured, contact,
            cmd, np.array([tau1, tau2]), ref.x_s, float(ref.F_s[0]),
        )

    def warnings(self) -> list[str]:
        return []
