"""The controller inside MuJoCo's control callback.

``mujoco.set_mjcb_control`` is process-global and runs inside every
``mj_forward`` and ``mj_step1`` as well as ``mj_step`` (four times a step
with RK4). The callback here only computes the torque from the current
(q, dq) and the adaptive state as it stands; :meth:`MujocoSim.step` advances
that state once per physics step, with the command of the step's first
callback. Extra ``mj_forward`` calls (a viewer, a user) therefore change nothing.

Measurement delay: the touch sensor is an acceleration-stage sensor, so
during step k it still holds what step k-1 computed. The controller is given
the force read right after step k-1, i.e. the contact force at the state of
step k-1: one physics step (1 ms) old. Positions and velocities are current.
The same cached value is used by every callback call of a step, so extra
``mj_forward`` calls cannot make the reading fresher.

T_d enters through ``qfrc_applied`` (as -T_d, the paper's (1) has it on the
left), friction as joint damping: neither is known to the controller.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager

import mujoco

from hfpc.control.command import Command, Controller
from hfpc.errors import DivergedError
from hfpc.model.contact import solref_solimp
from hfpc.model.plant import Plant, compiled_arm, joint_damping, no_control_callback
from hfpc.sim.faults import Faults
from hfpc.sim.step import Step
from hfpc.sim.unknowns import Disturbance, ForceSensor, unknown_torque

_new = tuple.__new__  # a NamedTuple without its generated (Python-level) __new__

_WATCHED = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADCTRL,
    mujoco.mjtWarning.mjWARN_CONTACTFULL,
    mujoco.mjtWarning.mjWARN_CNSTRFULL,
)


class MujocoFaultHook:
    """Applies the plant faults (wall retraction, stiffness step) to the compiled model,
    before each ``mj_step``: the wall geom's ``geom_pos`` (x1) and the tip-wall pair's
    ``pair_solref``, which MuJoCo reads at every step without recompiling."""

    def __init__(self, plant: Plant, faults: Faults) -> None:
        self.faults = faults
        self.model = plant.model
        self.wall, self.pair = plant.wall_geom, plant.pair
        self.wall_x0 = float(plant.model.geom_pos[self.wall, 0])
        self.damping = faults.params.wall_damping
        self.inv_weight = plant.inv_weight
        self._offset = 0.0
        self._stiffness: float | None = None

    def apply(self, t: float) -> None:
        """Set the wall's position and stiffness for the step starting at t [s]."""
        off = self.faults.wall_offset(t)
        if off != self._offset:
            self._offset = off
            self.model.geom_pos[self.wall, 0] = self.wall_x0 + off
        k = self.faults.stiffness(t)
        if k is not None and k != self._stiffness:
            self._stiffness = k
            self.model.pair_solref[self.pair, :2] = solref_solimp(k, self.damping, self.inv_weight)[0]


class MujocoSim:
    """MuJoCo plant + controller; call :meth:`step` inside :meth:`running`."""

    def __init__(self, plant: Plant, controller: Controller, q0: tuple[float, float],
                 disturbance: Disturbance, sensor: ForceSensor, faults: Faults) -> None:
        self.plant = plant
        self.model = plant.model
        self.model_xml = plant.xml
        self.data = d = mujoco.MjData(self.model)
        d.qpos[:] = q0
        d.qvel[:] = 0.0
        with no_control_callback():
            mujoco.mj_forward(self.model, d)
        self.controller = controller
        self.disturbance = disturbance
        self.sensor = sensor
        self.faults = faults
        self.dt = float(self.model.opt.timestep)
        self._fault_hook = MujocoFaultHook(plant, faults) if faults.on else None
        self._adr = plant.touch_adr
        self._force_prev = float(d.sensordata[self._adr])  # the contact force at t0
        self._measured = self._force_prev
        self._pending: Command | None = None
        self._at = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
        # the truth for the unknown torque u: the compiled model (payload included), its
        # joint damping and the applied T_d
        self._true_eval = compiled_arm(plant).eval
        self._damping = joint_damping(plant)
        self._installed = False
        self.warning_texts: list[str] = []
        self._warn_count = d.warning.number  # a live view of MuJoCo's warning counters
        self._no_warning = bytes(self._warn_count.nbytes)
        # MjData's attributes build a new array view on every access; these stay valid
        self._views = (d.qpos, d.qvel, d.ctrl, d.qfrc_applied)
        self._command = controller.command
        self._sensordata, self._tip_xpos = d.sensordata, d.site_xpos[plant.tip_site]

    def _callback(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        qpos, qvel, ctrl, qfrc = self._views if d is self.data else (d.qpos, d.qvel, d.ctrl, d.qfrc_applied)
        t = d.time
        q1, q2 = qpos.tolist()
        dq1, dq2 = qvel.tolist()
        cmd = self._command(t, q1, q2, dq1, dq2, self._measured)
        tau1, tau2 = cmd.tau1, cmd.tau2
        if self._fault_hook is not None:
            tau1, tau2 = self.faults.clip(tau1, tau2)
        ctrl[0] = tau1
        ctrl[1] = tau2
        td1, td2 = self.disturbance(t)
        qfrc[0] = -td1
        qfrc[1] = -td2
        if self._pending is None:  # the step's first call: the state at the step's start
            self._pending = cmd
            self._at = (t, q1, q2, dq1, dq2, td1, td2)

    @contextmanager
    def running(self) -> Iterator[MujocoSim]:
        """Install the control callback; restore the previous one afterwards, on error too.

        MuJoCo's own warning printer (stderr) is replaced for the block by one that
        keeps the text: :meth:`warnings` reports it and the episode logs it on /events.
        """
        previous = mujoco.get_mjcb_control()
        previous_warning = mujoco.get_mju_user_warning()
        mujoco.set_mjcb_control(self._callback)
        mujoco.set_mju_user_warning(self._on_warning)
        if self._warn_count.tobytes() != self._no_warning:  # raised before the printer was ours
            self.warning_texts.append("raised while the plant was set up")
        self._installed = True
        try:
            yield self
        finally:
            mujoco.set_mjcb_control(previous)
            mujoco.set_mju_user_warning(previous_warning)
            self._installed = False

    def _on_warning(self, text: str) -> None:
        self.warning_texts.append(" ".join(str(text).split()))

    def step(self) -> Step:
        if not self._installed:
            raise RuntimeError("MujocoSim.step() must run inside `with sim.running():`")
        d = self.data
        measured = self._force_prev + self.sensor.error()
        if self._fault_hook is not None:
            measured = self.faults.measure(d.time, measured)
            self._fault_hook.apply(d.time)
        self._measured = measured
        self._pending = None
        mujoco.mj_step(self.model, d)
        cmd = self._pending
        if cmd is None:  # pragma: no cover - mj_step always runs the callback
            raise RuntimeError("the control callback did not run during mj_step")
        t, q1, q2, dq1, dq2, td1, td2 = self._at  # what the step's first callback read and applied
        if not (math.isfinite(q1) and math.isfinite(q2) and math.isfinite(dq1) and math.isfinite(dq2)):
            raise DivergedError(f"non-finite state at t = {t:.4f} s")
        self.controller.advance(cmd, self.dt)
        # after mj_step, kinematics and sensors are those of the pre-step state
        force = float(self._sensordata[self._adr])
        self._force_prev = force
        x1, _, x2 = self._tip_xpos.tolist()
        tau1, tau2 = self._views[2].tolist()  # the last callback's (RK4 calls it four times)
        fr1, fr2 = self._damping
        u1, u2 = unknown_torque(self._true_eval(q1, q2, dq1, dq2), dq1, dq2, cmd, fr1, fr2, td1, td2)
        return _new(Step, (t, q1, q2, dq1, dq2, x1, x2, force, measured, d.ncon > 0 and force > 0.0,
                           tau1, tau2, cmd, u1, u2))  # fmt: skip

    def warnings(self) -> list[str]:
        # MuJoCo calls the warning printer the first time each warning is raised in this
        # MjData, so no text caught means no warning
        if not self.warning_texts or self._warn_count.tobytes() == self._no_warning:
            return []
        out = []
        for w in _WATCHED:
            info = self.data.warning[int(w)]
            if info.number > 0:
                out.append(f"MuJoCo warning {w.name} (x{info.number}, info {info.lastinfo})")
        if out and self.warning_texts:
            out[0] += f": {self.warning_texts[0]}"
        return out
