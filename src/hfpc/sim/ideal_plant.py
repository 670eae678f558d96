"""The paper's own plant: the analytic two-link arm and the spring wall.

    M(q) ddq + V_m(q, dq) dq + F_e dq + G(q) + T_d(t) = tau - H^T [F, 0]^T,
    F = kappa max(0, x1 - x1e) (+ c dx1 while in contact, never pulling),

with point masses at the link ends (:class:`~hfpc.model.arm.TwoLinkArm`),
integrated by classical RK4 with the torque held over the step (fixed step
dt). The controller reads F of the current state without delay (it is the
paper's plant, not a sensor), plus the scenario's sensor noise and bias. It
separates what the controller does from what MuJoCo's contact does.
"""

from __future__ import annotations

import math
from contextlib import AbstractContextManager, nullcontext

from hfpc.control.command import Controller
from hfpc.errors import DivergedError
from hfpc.model.arm import TwoLinkArm
from hfpc.scenario import Scenario
from hfpc.sim.faults import Faults
from hfpc.sim.step import Step
from hfpc.sim.unknowns import Disturbance, ForceSensor, unknown_torque

State = tuple[float, float, float, float]
"""(q1, q2, dq1, dq2) [rad, rad/s]."""


class IdealSim:
    """Analytic plant + controller, the wall and friction of scenario ``s``."""

    def __init__(self, arm: TwoLinkArm, controller: Controller, q0: tuple[float, float], s: Scenario,
                 disturbance: Disturbance, sensor: ForceSensor, faults: Faults, model_xml: str = "") -> None:
        self.arm = arm
        self.controller = controller
        self.dt = s.dt
        self.kappa = self._kappa0 = s.wall_stiffness
        self.c = s.wall_damping
        self.x1e = self._x1e0 = s.wall_x
        self.friction = (s.friction1, s.friction2)
        self.disturbance = disturbance
        self.sensor = sensor
        self.faults = faults
        self.model_xml = model_xml
        self.t = 0.0
        self._s: State = (float(q0[0]), float(q0[1]), 0.0, 0.0)

    @property
    def state(self) -> State:
        """(q1, q2, dq1, dq2) [rad, rad/s]."""
        return self._s

    def running(self) -> AbstractContextManager[object]:
        return nullcontext(self)

    def contact_force(self, x1: float, dx1: float) -> float:
        """F [N] at tip position x1 [m] and rate dx1 [m/s]."""
        pen = x1 - self.x1e
        if pen <= 0.0:
            return 0.0
        return max(0.0, self.kappa * pen + self.c * dx1)

    def _deriv(self, t: float, q1: float, q2: float, dq1: float, dq2: float,
               tau1: float, tau2: float) -> tuple[float, float]:
        """Joint accelerations [rad/s^2] at (t, state) with the torque held [N m]."""
        (m11, m12, m22, h, g1, g2, x1, _x2,
         h11, h12, _h21, _h22, _dh11, _dh12, _dh21, _dh22) = self.arm.eval(q1, q2, dq1, dq2)  # fmt: skip
        f = self.contact_force(x1, h11 * dq1 + h12 * dq2)
        td1, td2 = self.disturbance(t)
        # C dq with C = h [[dq2, dq1 + dq2], [-dq1, 0]]; tau_e = H^T [F, 0] = F * first row of H
        b1 = tau1 - (h * dq2 * dq1 + h * (dq1 + dq2) * dq2) - g1 - self.friction[0] * dq1 - td1 - h11 * f
        b2 = tau2 + h * dq1 * dq1 - g2 - self.friction[1] * dq2 - td2 - h12 * f
        det = m11 * m22 - m12 * m12
        return (m22 * b1 - m12 * b2) / det, (m11 * b2 - m12 * b1) / det

    def integrate(self, t: float, s: State, tau1: float, tau2: float) -> State:
        """Classical RK4 over dt: ``s + dt / 6 (k1 + 2 k2 + 2 k3 + k4)``, ``k = (dq, ddq)``."""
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

    def step(self) -> Step:
        s, t, dt = self._s, self.t, self.dt
        q1, q2, dq1, dq2 = s
        if not (math.isfinite(q1) and math.isfinite(q2) and math.isfinite(dq1) and math.isfinite(dq2)):
            raise DivergedError(f"non-finite state at t = {t:.4f} s")
        faults = self.faults
        if faults.on:
            self.x1e = self._x1e0 + faults.wall_offset(t)
            self.kappa = faults.stiffness(t) or self._kappa0
        e = self.arm.terms(q1, q2, dq1, dq2)
        x1, x2 = e.x1, e.x2
        force = self.contact_force(x1, e.h11 * dq1 + e.h12 * dq2)
        measured = force + self.sensor.error()
        if faults.on:
            measured = faults.measure(t, measured)
        cmd = self.controller.command(t, q1, q2, dq1, dq2, measured)
        tau1, tau2 = faults.clip(cmd.tau1, cmd.tau2) if faults.on else (cmd.tau1, cmd.tau2)
        self._s = self.integrate(t, s, tau1, tau2)
        self.t = t + dt
        self.controller.advance(cmd, dt)
        td1, td2 = self.disturbance(t)
        fr1, fr2 = self.friction
        u1, u2 = unknown_torque(e, dq1, dq2, cmd, fr1, fr2, td1, td2)
        return Step(t, q1, q2, dq1, dq2, x1, x2, force, measured, force > 0.0, tau1, tau2, cmd, u1, u2)

    def warnings(self) -> list[str]:
        return []
