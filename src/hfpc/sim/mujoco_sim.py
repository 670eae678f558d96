"""The controller inside MuJoCo's control callback.

``mujoco.set_mjcb_control`` is process-global and runs inside every
``mj_forward`` and ``mj_step1`` as well as ``mj_step`` (four times a step
with RK4). The callback here only computes the torque from the current
(q, dq) and the adaptive state as it stands; the adaptive state is advanced
by :meth:`MujocoSim.step`, once per physics step, with the command computed
at the start of that step. Extra ``mj_forward`` calls (a viewer, a user)
therefore change nothing.

Measurement delay: the touch sensor is an acceleration-stage sensor, so
during step k it still holds what step k-1 computed. The controller is given
the force read right after step k-1, i.e. the contact force at the state of
step k-1: one physics step (1 ms) old. Positions and velocities are current.
The same cached value is used by every callback call of a step, so extra
``mj_forward`` calls cannot make the reading fresher.

T_d enters through ``qfrc_applied`` (as -T_d, the paper's (1) has it on the
left), friction as joint damping: neither is known to the controller.

Fast path: with a :class:`~hfpc.control.fast.FastPaperController` the
callback calls its float entry point ``compute`` (no Observation, no Command)
and the step keeps the first call's :class:`~hfpc.control.fast.FastStep`, with
the same once-per-step semantics; the record's ``cmd`` is built only if asked.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import mujoco
import numpy as np

from hfpc.control.fast import FastPaperController, FastStep
from hfpc.control.law import Command, HybridForcePositionController, Observation
from hfpc.errors import DivergedError
from hfpc.plant.model import Plant, no_control_callback
from hfpc.sim.faults import Faults, MujocoFaultHook
from hfpc.sim.step import StepRecord
from hfpc.sim.unknowns import Disturbance, ForceSensor

StepValues = tuple[
    float, float, float, float, float, float, float, float, float, bool, float, float, FastStep
]
"""What :meth:`MujocoSim.step_values` returns: t [s], q1, q2 [rad], dq1, dq2 [rad/s],
x1, x2 [m], force, measured [N], contact, tau1, tau2 [N m] and the FastStep."""

_WATCHED = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADCTRL,
    mujoco.mjtWarning.mjWARN_CONTACTFULL,
    mujoco.mjtWarning.mjWARN_CNSTRFULL,
)


class MujocoSim:
    """MuJoCo plant + controller. Use :meth:`running` around the steps."""

    def __init__(
        self,
        plant: Plant,
        controller: HybridForcePositionController | FastPaperController,
        q0: np.ndarray,
        disturbance: Disturbance,
        sensor: ForceSensor,
        faults: Faults | None = None,
    ) -> None:
        self.plant = plant
        self.model = plant.model
        self.data = mujoco.MjData(self.model)
        self.data.qpos[:] = q0
        self.data.qvel[:] = 0.0
        with no_control_callback():
            mujoco.mj_forward(self.model, self.data)
        self.controller = controller
        self.disturbance = disturbance
        self.sensor = sensor
        self.model_xml = plant.xml
        self.dt = float(self.model.opt.timestep)
        self._adr = plant.touch_adr
        self._site = plant.tip_site
        self._force_prev = float(self.data.sensordata[self._adr])  # the state at t0
        self._measured = self._force_prev
        self._pending: Command | None = None
        self._installed = False
        self.warning_texts: list[str] = []
        self.faults = faults or Faults()
        self._fault_hook = MujocoFaultHook(plant, self.faults) if self.faults.params.any else None
        self._warn_count = self.data.warning.number  # a live view of MuJoCo's counters
        self._no_warning = bytes(self._warn_count.nbytes)
        self._fast = controller if isinstance(controller, FastPaperController) else None
        self._fast_pending: FastStep | None = None
        if self._fast is not None:
            self._compute = self._fast.compute
            self._command_from = self._fast.command_from
        # views into this MjData's buffers (they never move): ~0.1 us saved per access
        d = self.data
        self._qpos, self._qvel, self._ctrl, self._qfrc = d.qpos, d.qvel, d.ctrl, d.qfrc_applied
        self._views = (self._qpos, self._qvel, self._ctrl, self._qfrc)
        self._sensordata, self._tip_xpos = d.sensordata, d.site_xpos[self._site]
        self._faults_on = self.faults.params.any
        self._sensor_error = sensor.constant_error  # None: draw sensor.error() every step
        # T_d's (amplitude, frequency) for the callback, when it is the paper's Disturbance
        self._td = (disturbance.amplitude, disturbance.freq) if type(disturbance) is Disturbance else None

    @property
    def fast(self) -> bool:
        """Whether the controller is a FastPaperController (:meth:`step_values` works)."""
        return self._fast is not None

    def _fast_callback(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        if d is self.data:  # the bindings pass the same object for our MjData
            qpos, qvel, ctrl, qfrc = self._views
        else:
            qpos, qvel, ctrl, qfrc = d.qpos, d.qvel, d.ctrl, d.qfrc_applied
        t = d.time
        q1, q2 = qpos.tolist()
        dq1, dq2 = qvel.tolist()
        st = self._compute(t, q1, q2, dq1, dq2, self._measured)
        tau1, tau2 = st.tau1, st.tau2
        if self._faults_on:
            lim = self.faults.params.tau_limit
            if lim > 0.0:  # Faults.clip in floats
                tau1, tau2 = min(max(tau1, -lim), lim), min(max(tau2, -lim), lim)
        ctrl[0] = tau1
        ctrl[1] = tau2
        if self._td is not None:  # Disturbance.__call__ inline (the same two products)
            amp, w = self._td
            td1, td2 = amp * math.cos(w * t), amp * math.sin(w * t)
        else:
            td1, td2 = self.disturbance(t)
        qfrc[0] = -td1
        qfrc[1] = -td2
        if self._fast_pending is None:
            self._fast_pending = st

    def _callback(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        obs = Observation(t=d.time, q=d.qpos, dq=d.qvel, force=np.array([self._measured]))
        cmd = self.controller.command(obs)
        d.ctrl[:] = self.faults.clip(cmd.tau)
        td = self.disturbance(d.time)
        d.qfrc_applied[0] = -td[0]
        d.qfrc_applied[1] = -td[1]
        if self._pending is None:
            self._pending = cmd

    @contextmanager
    def running(self) -> Iterator[MujocoSim]:
        """Install the control callback; restore the previous one afterwards, on error too.

        MuJoCo's own warning printer (stderr) is replaced for the block by one that
        keeps the text: :meth:`warnings` reports it and the runner logs it on /events.
        """
        previous = mujoco.get_mjcb_control()
        previous_warning = mujoco.get_mju_user_warning()
        mujoco.set_mjcb_control(self._callback if self._fast is None else self._fast_callback)
        mujoco.set_mju_user_warning(self._on_warning)
        self._installed = True
        try:
            yield self
        finally:
            mujoco.set_mjcb_control(previous)
            mujoco.set_mju_user_warning(previous_warning)
            self._installed = False

    def _on_warning(self, text: str) -> None:
        self.warning_texts.append(" ".join(str(text).split()))

    def step(self) -> StepRecord:
        if not self._installed:
            raise RuntimeError("MujocoSim.step() must run inside `with sim.running():`")
        if self._fast is not None:
            return self._fast_step()
        d = self.data
        t = float(d.time)
        q = d.qpos.copy()
        dq = d.qvel.copy()
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
            raise DivergedError(f"non-finite state at t = {t:.4f} s")
        self._measured = self.faults.measure(t, self._force_prev + self.sensor.error())
        measured = self._measured
        self._pending = None
        if self._fault_hook is not None:
            self._fault_hook.apply(t)
        mujoco.mj_step(self.model, d)
        cmd = self._pending
        if cmd is None:  # pragma: no cover - mj_step always runs the callback
            raise RuntimeError("the control callback did not run during mj_step")
        self.controller.advance(cmd, self.dt)
        # after mj_step, kinematics and sensors are those of the pre-step state
        force = float(d.sensordata[self._adr])
        self._force_prev = force
        x = d.site_xpos[self._site][[0, 2]].copy()
        ref = self.controller.reference(t)
        return StepRecord.from_command(
            t, q, dq, x, force, measured, bool(d.ncon > 0 and force > 0.0), cmd,
            np.array(d.ctrl), ref.x_s, float(ref.F_s[0]),
        )

    def _fast_step(self) -> StepRecord:
        """:meth:`step` with the controller's float entry points (same order of events)."""
        t, q1, q2, dq1, dq2, x1, x2, force, measured, contact, tau1, tau2, st = self._step_values()
        return StepRecord(
            t, q1, q2, dq1, dq2, x1, x2, force, measured, contact,
            tau1, tau2, st.r1, st.r2, st.beta_hat, st.w_norm, st.zeta_max,
            st.x_s1, st.x_s2, st.F_s, st.singular, lazy=(self._command_from, st),
        )

    def step_values(self) -> StepValues:
        """:meth:`step` on the fast path, as plain values instead of a StepRecord.

        Returns ``(t, q1, q2, dq1, dq2, x1, x2, force, measured, contact, tau1, tau2, st)``,
        the StepRecord fields of the same names and ``st``, the controller's
        :class:`~hfpc.control.fast.FastStep` of this step (r, beta_hat, w_norm, zeta_max,
        the reference x_s, F_s, singular). For a caller that needs no StepRecord (the
        episode loop's lean path); only with a FastPaperController.
        """
        if not self._installed:
            raise RuntimeError("MujocoSim.step_values() must run inside `with sim.running():`")
        if self._fast is None:
            raise RuntimeError("MujocoSim.step_values() needs a FastPaperController")
        return self._step_values()

    def value_stepper(self) -> Callable[[], StepValues]:
        """:meth:`step_values` with its checks done once, as a bare callable (the
        episode loop's lean path calls it every step). Valid inside this
        :meth:`running` block only."""
        if not self._installed:
            raise RuntimeError("MujocoSim.value_stepper() must run inside `with sim.running():`")
        if self._fast is None:
            raise RuntimeError("MujocoSim.value_stepper() needs a FastPaperController")
        return self._step_values

    def _step_values(self) -> StepValues:
        d = self.data
        t = d.time
        q1, q2 = self._qpos.tolist()
        dq1, dq2 = self._qvel.tolist()
        if not (math.isfinite(q1) and math.isfinite(q2) and math.isfinite(dq1) and math.isfinite(dq2)):
            raise DivergedError(f"non-finite state at t = {t:.4f} s")
        err = self._sensor_error if self._sensor_error is not None else self.sensor.error()
        measured = self._force_prev + err
        if self._faults_on:
            measured = self.faults.measure(t, measured)
        self._measured = measured
        self._fast_pending = None
        if self._fault_hook is not None:
            self._fault_hook.apply(t)
        mujoco.mj_step(self.model, d)
        st = self._fast_pending
        if st is None:  # pragma: no cover - mj_step always runs the callback
            raise RuntimeError("the control callback did not run during mj_step")
        self._fast.advance_last(self.dt, st)
        # after mj_step, kinematics and sensors are those of the pre-step state
        force = float(self._sensordata[self._adr])
        self._force_prev = force
        x1, _, x2 = self._tip_xpos.tolist()
        tau1, tau2 = self._ctrl.tolist()
        return t, q1, q2, dq1, dq2, x1, x2, force, measured, d.ncon > 0 and force > 0.0, tau1, tau2, st

    def warnings(self) -> list[str]:
        if self._warn_count.tobytes() == self._no_warning:  # the common case, in ~0.2 us
            return []
        out = []
        for w in _WATCHED:
            info = self.data.warning[int(w)]
            if info.number > 0:
                out.append(f"MuJoCo warning {w.name} (x{info.number}, info {info.lastinfo})")
        if out and self.warning_texts:
            out[0] += f": {self.warning_texts[0]}"
        return out
