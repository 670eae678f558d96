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

import numpy as np

from hfpc.control.law import HybridForcePositionController, Observation
from hfpc.dynamics import TwoLinkTerms
from hfpc.errors import DivergedError
from hfpc.sim.faults import Faults
from hfpc.sim.step import StepRecord
from hfpc.sim.unknowns import Disturbance, ForceSensor


class IdealSim:
    """Analytic plant + controller; friction (N m s/rad) per joint, wall at x1e [m]."""

    def __init__(
        self,
        arm: TwoLinkTerms,
        controller: HybridForcePositionController,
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
        self.state = np.array([q0[0], q0[1], 0.0, 0.0])
        self.faults = faults or Faults()
        self._x1e0 = wall_x
        self._kappa0 = stiffness

    def contact_force(self, x1: float, dx1: float) -> float:
        """F [N] at tip position x1 [m] and rate dx1 [m/s]."""
        pen = x1 - self.x1e
        if pen <= 0.0:
            return 0.0
        return max(0.0, self.kappa * pen + self.c * dx1)

    def _deriv(self, t: float, s: np.ndarray, tau: np.ndarray) -> np.ndarray:
        q1, q2, dq1, dq2 = float(s[0]), float(s[1]), float(s[2]), float(s[3])
        (m11, m12, m22), (c1, c2), (g1, g2), (x1, _x2, dx1, _dx2) = self.arm.eval(q1, q2, dq1, dq2)
        h11, h12, _, _ = self.arm.jacobian(q1, q2)
        f = self.contact_force(x1, dx1)
        td1, td2 = self.disturbance(t)
        # tau_e = H^T [F, 0] = F * first row of H
        b1 = float(tau[0]) - c1 - g1 - self.friction[0] * dq1 - td1 - h11 * f
        b2 = float(tau[1]) - c2 - g2 - self.friction[1] * dq2 - td2 - h12 * f
        det = m11 * m22 - m12 * m12
        a1 = (m22 * b1 - m12 * b2) / det
        a2 = (m11 * b2 - m12 * b1) / det
        return np.array([dq1, dq2, a1, a2])

    def step(self) -> StepRecord:
        s, t, dt = self.state, self.t, self.dt
        if not np.all(np.isfinite(s)):
            raise DivergedError(f"non-finite state at t = {t:.4f} s")
        self.x1e = self._x1e0 + self.faults.wall_offset(t)
        self.kappa = self.faults.stiffness(t) or self._kappa0
        q1, q2, dq1, dq2 = (float(v) for v in s)
        _, _, _, (x1, x2, dx1, _) = self.arm.eval(q1, q2, dq1, dq2)
        force = self.contact_force(x1, dx1)
        measured = self.faults.measure(t, force + self.sensor.error())
        obs = Observation(t=t, q=s[:2], dq=s[2:], force=np.array([measured]))
        cmd = self.controller.command(obs)
        tau = np.array(self.faults.clip(cmd.tau))
        k1 = self._deriv(t, s, tau)
        k2 = self._deriv(t + dt / 2, s + dt / 2 * k1, tau)
        k3 = self._deriv(t + dt / 2, s + dt / 2 * k2, tau)
        k4 = self._deriv(t + dt, s + dt * k3, tau)
        self.state = s + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        self.t = t + dt
        self.controller.advance(cmd, dt)
        return StepRecord(
            t=t,
            q=s[:2].copy(),
            dq=s[2:].copy(),
            x=np.array([x1, x2]),
            force=force,
            measured=measured,
            contact=force > 0.0,
            cmd=cmd,
            tau=tau,
        )

    def warnings(self) -> list[str]:
        return []
