"""The controller inside MuJoCo's control callback, compiled.

``mujoco.set_mjcb_control`` is process-global and runs inside every ``mj_forward`` and
``mj_step1`` as well as ``mj_step`` (four times a step with RK4). The callback is a numba
``cfunc`` (:func:`callback`): MuJoCo calls it from C and ``mj_step(m, d, nstep=k)`` runs a
batch of k steps without Python. The callback's first call of a step (a call at a new
simulation time; with RK4, whose stages call it at three times, the call Python arms
before each single step) closes the previous step's row (its true force, then the
adaptive state moves once with that row's rates), reads the sensor, computes the
command and writes the step's row; other calls (RK4's stages, a user's ``mj_forward``)
only recompute the torque from the state as it stands, with the same reading and the
same adaptive state, into a scratch row, and leave the last torque in the step's row.

Measurement delay: the touch sensor is an acceleration-stage sensor, so during step k
it still holds what step k-1 computed: the controller gets the contact force of the
state of step k-1, one physics step (1 ms) old. Positions and velocities are current.

T_d enters through ``qfrc_applied`` (as -T_d, the paper's (1) has it on the left),
friction as joint damping: neither is known to the controller. The wall's faults are
written into the compiled model (the wall geom's ``geom_pos`` and the tip-wall pair's
``pair_solref``, which MuJoCo reads at every step) for the next step, by the callback.

The callback reaches the episode's arrays through one table of addresses (:data:`TABLE`,
one per process, rewritten by each episode); it compares MuJoCo's data pointer with the
episode's and does nothing for any other MjData.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, Final

import mujoco
import numpy as np
from numba import carray, cfunc, types
from numba.extending import intrinsic

from hfpc.control.command import Array, Ints
from hfpc.control.kernel import C_Q, C_QD, C_T, C_TAU, C_X, adapt, command
from hfpc.jit import jit
from hfpc.model.plant import Plant, no_control_callback
from hfpc.sim.blob import Blob, unpack
from hfpc.sim.record import WIDTH
from hfpc.sim.stepper import (
    MUJOCO_WARNING,
    NON_FINITE,
    OK,
    P_ARMING,
    P_KIND,
    P_SOLREF0,
    P_SOLREF1,
    P_WALL_X,
    PS_ARMED,
    PS_K,
    PS_K_MAX,
    PS_MEAS,
    PS_PENDING,
    PS_READING,
    PS_STATUS,
    PS_T,
    PS_T_LAST,
    PS_WARN0,
    SINGULAR_H,
    clip,
    close_row,
    disturbance,
    sense,
    unknown_torque,
    wall_state,
)  # fmt: skip

_WATCHED = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADCTRL,
    mujoco.mjtWarning.mjWARN_CONTACTFULL,
    mujoco.mjtWarning.mjWARN_CNSTRFULL,
)

(T_DATA, T_NDATA, T_LAYOUT, T_NBLOCKS, T_ROWS, T_KMAX, T_FLAGS, T_ERRORS, T_QPOS, T_QVEL, T_CTRL, T_QFRC,
 T_SENSOR, T_SITE, T_TIME, T_WARN, T_NWARN, T_GEOM, T_SOLREF, T_MJDATA) = range(20)  # fmt: skip
TABLE: Final = np.zeros(20, dtype=np.int64)
"""The addresses (and sizes) the callback reads: the episode's buffer and layout, the
batch's rows, flags and sensor errors, MjData's arrays, the model's wall entries."""


def _pointer(dtype: Any, name: str) -> Any:
    """An intrinsic: a pointer to ``dtype`` values from an address (int64)."""

    def typer(typingctx: Any, addr: Any) -> Any:
        sig = types.CPointer(dtype)(types.int64)

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            return builder.inttoptr(args[0], context.get_value_type(signature.return_type))

        return sig, codegen

    typer.__name__ = typer.__qualname__ = name
    return intrinsic(typer)


_f64, _i64, _i32 = (_pointer(t, n) for t, n in ((types.float64, "f64_pointer"), (types.int64, "i64_pointer"),
                                                (types.int32, "i32_pointer")))


def _address_(typingctx: Any, ptr: Any) -> Any:
    """The address (int64) of a pointer."""
    sig = types.int64(types.voidptr)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.ptrtoint(args[0], context.get_value_type(types.int64))

    return sig, codegen


_address: Any = intrinsic(_address_)


@jit
def _warnings(tab: Ints) -> int:
    """The sum of MuJoCo's warning counters of the episode's MjData."""
    w = carray(_i32(tab[T_WARN]), (2 * tab[T_NWARN],))
    total = 0
    for i in range(tab[T_NWARN]):
        total += w[2 * i]
    return total


@jit
def _wall(tab: Ints, P: Array, t: float) -> None:
    """The wall's position and stiffness for the step at t [s], into the compiled model."""
    offset, stiff, _bits = wall_state(P, t)
    carray(_f64(tab[T_GEOM]), (1,))[0] = P[P_WALL_X] + offset
    if stiff > 0.0:
        solref = carray(_f64(tab[T_SOLREF]), (2,))
        solref[0], solref[1] = P[P_SOLREF0], P[P_SOLREF1]


@jit
def finish(tab: Ints) -> None:
    """Close the last row written (its force is the sensor's value after the step) and move
    the adaptive state with it, if a row is pending."""
    data, lay = carray(_f64(tab[T_DATA]), (tab[T_NDATA],)), carray(_i64(tab[T_LAYOUT]), (tab[T_NBLOCKS], 4))
    (g, _ref, _arm, _true, _rbf, _info, S, W, Z, _Zs, _wk, _mats, P, PS, _sc, _q, _dq) = unpack(data, lay)
    if PS[PS_PENDING] == 0.0:
        return
    rows = carray(_f64(tab[T_ROWS]), (tab[T_KMAX], WIDTH))
    row = rows[int(PS[PS_K]) - 1]
    force = carray(_f64(tab[T_SENSOR]), (1,))[0]
    PS[PS_READING] = force
    close_row(row, force, force > 0.0)
    adapt(int(P[P_KIND]), g, S, W, Z, row, P[1])
    PS[PS_PENDING] = 0.0


@jit
def _apply(tab: Ints, P: Array, t: float, tau: Array, n: int) -> None:
    """The row's torque [N m] into ctrl, and -T_d(t) into qfrc_applied (n joints)."""
    ctrl, qfrc = carray(_f64(tab[T_CTRL]), (n,)), carray(_f64(tab[T_QFRC]), (n,))
    for j in range(n):
        ctrl[j] = tau[C_TAU + j]
        qfrc[j] = -disturbance(P, t, j)


@jit
def _halt(tab: Ints, PS: Array, t: float, status: int, n: int) -> None:
    """Stop writing rows: why and when into PS, no torque."""
    PS[PS_STATUS], PS[PS_T] = status, t
    ctrl = carray(_f64(tab[T_CTRL]), (n,))
    for j in range(n):
        ctrl[j] = 0.0


@jit
def control(tab: Ints, d_address: int) -> None:
    """One callback call (see the module docstring) on the episode of ``tab``."""
    if d_address != tab[T_MJDATA]:
        return
    data, lay = carray(_f64(tab[T_DATA]), (tab[T_NDATA],)), carray(_i64(tab[T_LAYOUT]), (tab[T_NBLOCKS], 4))
    (g, ref, arm, true_arm, rbf, info, S, W, Z, Zs, wk, mats, P, PS, scratch, q, dq) = unpack(data, lay)
    n = q.shape[0]
    qpos, qvel = carray(_f64(tab[T_QPOS]), (n,)), carray(_f64(tab[T_QVEL]), (n,))
    t = carray(_f64(tab[T_TIME]), (1,))[0]
    kind, K = int(P[P_KIND]), int(PS[PS_K])
    first = PS[PS_ARMED] != 0.0 if P[P_ARMING] != 0.0 else t != PS[PS_T_LAST]
    finite = True
    for j in range(n):
        q[j], dq[j] = qpos[j], qvel[j]
        finite = finite and math.isfinite(q[j]) and math.isfinite(dq[j])
    rows = carray(_f64(tab[T_ROWS]), (tab[T_KMAX], WIDTH))
    if not first or K >= tab[T_KMAX]:  # a later call, or one outside a batch: the torque only
        if PS[PS_STATUS] == OK:
            command(kind, g, ref, arm, rbf, info, S, W, Zs, wk, mats, t, q, dq, PS[PS_MEAS], scratch)
            clip(P, scratch, n)
            _apply(tab, P, t, scratch, n)
            if PS[PS_PENDING] != 0.0:  # the step's torque is its last call's
                rows[K - 1, C_TAU:C_TAU + n] = scratch[C_TAU:C_TAU + n]
        return
    PS[PS_ARMED], PS[PS_T_LAST] = 0.0, t
    finish(tab)
    if PS[PS_STATUS] != OK:
        return
    if not finite:
        return _halt(tab, PS, t, NON_FINITE, n)
    if _warnings(tab) != PS[PS_WARN0]:
        return _halt(tab, PS, t, MUJOCO_WARNING, n)
    row = rows[K]
    # inside a batch nothing runs between two steps; across batches, the value saved then
    reading = carray(_f64(tab[T_SENSOR]), (1,))[0] if K > 0 else PS[PS_READING]
    measured, sbits = sense(P, PS, t, reading, carray(_f64(tab[T_ERRORS]), (tab[T_KMAX],))[K])
    if not command(kind, g, ref, arm, rbf, info, S, W, Z, wk, mats, t, q, dq, measured, row):
        return _halt(tab, PS, t, SINGULAR_H, n)
    clip(P, row, n)
    _apply(tab, P, t, row, n)
    site = carray(_f64(tab[T_SITE]), (3,))
    row[C_T] = t
    for j in range(n):
        row[C_Q + j], row[C_QD + j] = q[j], dq[j]
    row[C_X], row[C_X + 1] = site[0], site[2]
    unknown_torque(true_arm, mats, P, wk, q, dq, t, row)
    carray(_f64(tab[T_FLAGS]), (tab[T_KMAX],))[K] = wall_state(P, t)[2] | sbits
    _wall(tab, P, t + P[1])
    PS[PS_MEAS], PS[PS_K], PS[PS_PENDING] = measured, K + 1, 1.0


@jit
def wall_now(tab: Ints, t: float) -> None:
    """The wall's faults for the step at t [s] (the episode's first; the callback sets the rest)."""
    data, lay = carray(_f64(tab[T_DATA]), (tab[T_NDATA],)), carray(_i64(tab[T_LAYOUT]), (tab[T_NBLOCKS], 4))
    _wall(tab, unpack(data, lay)[12], t)


def _control_c(table: int, d_address: int) -> None:  # pragma: no cover - runs compiled, from C
    control(carray(_i64(table), (20,)), d_address)


_COMPILED: list[Any] = []


def compiled_control() -> Any:
    """:func:`control` as a C function of (table address, mjData address), compiled and
    cached on disk on first use (it bakes in no address, so one compilation serves every
    process)."""
    if not _COMPILED:
        _COMPILED.append(cfunc(types.void(types.int64, types.int64), cache=True)(_control_c))
    return _COMPILED[0]


_CALLBACK: list[Any] = []


def callback() -> Any:
    """The process's control callback (a ctypes function pointer), built on first use: a
    trampoline that hands :data:`TABLE`'s address and MuJoCo's data pointer to the cached
    compiled step (:func:`control`); only the trampoline compiles in each process."""
    if not _CALLBACK:
        table = int(TABLE.ctypes.data)
        step = ctypes.CFUNCTYPE(None, ctypes.c_int64, ctypes.c_int64)(compiled_control().address)

        @cfunc(types.void(types.voidptr, types.voidptr))
        def _cb(m: Any, d: Any) -> None:  # pragma: no cover - runs compiled, from C
            step(table, _address(d))

        _CALLBACK.append((_cb, step))
    return _CALLBACK[0][0].ctypes


def time_address(d: mujoco.MjData) -> int:
    """The address of ``d.time`` inside MuJoCo's mjData struct (the bindings expose the struct's
    address, not the field's): found by writing two markers into it in turn and searching the
    struct's bytes from its start, a page at a time, so nothing past the field is read.
    RuntimeError if it is not found."""
    saved = d.time
    base = int(d._address)
    try:
        for size in range(4096, STRUCT_SEARCH_BYTES + 1, 4096):
            d.time = 1.2345678901234567e-300
            at = ctypes.string_at(base, size).find(np.float64(d.time).tobytes())
            if at >= 0:
                d.time = 7.654321e-299
                if ctypes.c_double.from_address(base + at).value == d.time:
                    return base + at
    finally:
        d.time = saved
    raise RuntimeError("cannot locate mjData.time in this MuJoCo build")


STRUCT_SEARCH_BYTES: Final = 1 << 20
"""Bytes of mjData searched for its time field at most (the struct holds large solver
statistics arrays before it: about 160 kB in MuJoCo 4.0)."""


class MujocoSim:
    """MuJoCo plant + compiled controller; call :meth:`steps` inside :meth:`running`.

    blob: the episode's arrays (controller, plant constants and state); q0 [rad] the
    initial pose at rest; errors: the sensor's error stream."""

    def __init__(self, plant: Plant, blob: Blob, q0: Array, errors: Callable[[int], Array]) -> None:
        self.plant = plant
        self.model = plant.model
        self.model_xml = plant.xml
        self.blob = blob
        self.data = d = mujoco.MjData(self.model)
        d.qpos[:] = q0
        d.qvel[:] = 0.0
        with no_control_callback():
            mujoco.mj_forward(self.model, d)
        self.errors = errors
        self.dt = float(self.model.opt.timestep)
        self.arming = bool(blob["P"][P_ARMING])
        self._installed = False
        self.warning_texts: list[str] = []
        self._warn_count = d.warning.number  # a live view of MuJoCo's warning counters
        self._no_warning = bytes(self._warn_count.nbytes)
        blob["PS"][PS_WARN0] = float(self._warn_count.sum())
        blob["PS"][PS_READING] = float(d.sensordata[plant.touch_adr])  # the contact force at t0
        self._views = (d.qpos, d.qvel, d.ctrl, d.qfrc_applied, d.sensordata[plant.touch_adr:],
                       d.site_xpos[plant.tip_site], self._warn_count, self.model.geom_pos[plant.wall_geom],
                       self.model.pair_solref[plant.pair])  # kept alive: TABLE holds their addresses
        self._time = time_address(d)
        self._idle = (np.zeros((0, WIDTH)), np.zeros(0), np.zeros(0))  # no batch: the torque only
        self.n = plant.n

    def _bind(self, rows: Array, flags: Array, errors: Array) -> None:
        """Point :data:`TABLE` at this episode and this batch's buffers."""
        qpos, qvel, ctrl, qfrc, sensor, site, warn, geom, solref = self._views
        TABLE[:] = (self.blob.data.ctypes.data, self.blob.data.size, self.blob.layout.ctypes.data,
                    self.blob.layout.shape[0], rows.ctypes.data, rows.shape[0], flags.ctypes.data,
                    errors.ctypes.data, qpos.ctypes.data, qvel.ctypes.data, ctrl.ctypes.data,
                    qfrc.ctypes.data,
                    sensor.ctypes.data, site.ctypes.data, self._time, warn.ctypes.data, warn.size,
                    geom.ctypes.data, solref.ctypes.data, int(self.data._address))  # fmt: skip

    @contextmanager
    def running(self) -> Iterator[MujocoSim]:
        """Install the compiled control callback; restore the previous one afterwards, on error
        too. MuJoCo's own warning printer (stderr) is replaced for the block by one that keeps
        the text: :meth:`warnings` reports it and the episode logs it on /events."""
        previous = mujoco.get_mjcb_control()
        previous_warning = mujoco.get_mju_user_warning()
        cb = callback()
        # bound to this episode with no batch open before the callback can run: a call before
        # the first batch recomputes the torque only, and never reads another episode's
        # arrays (a new MjData can sit at the address of one freed since)
        self._bind(*self._idle)
        mujoco.set_mjcb_control(cb)
        mujoco.set_mju_user_warning(self._on_warning)
        if self._warn_count.tobytes() != self._no_warning:  # raised before the printer was ours
            self.warning_texts.append("raised while the plant was set up")
        self._installed = True
        try:
            yield self
        finally:
            mujoco.set_mjcb_control(previous)
            mujoco.set_mju_user_warning(previous_warning)
            TABLE[T_MJDATA] = 0  # no MjData is this episode's any more
            self._installed = False

    def _on_warning(self, text: str) -> None:
        self.warning_texts.append(" ".join(str(text).split()))

    def steps(self, rows: Array, flags: Array, k: int) -> int:
        if not self._installed:
            raise RuntimeError("MujocoSim.steps() must run inside `with sim.running():`")
        PS = self.blob["PS"]
        errors = self.errors(k)
        PS[PS_K], PS[PS_K_MAX] = 0.0, float(k)
        self._bind(rows, flags, errors)
        if self.data.time == 0.0 and PS[PS_T_LAST] != PS[PS_T_LAST]:
            wall_now(TABLE, 0.0)
        m, d = self.model, self.data
        if self.arming:
            for _ in range(k):
                PS[PS_ARMED] = 1.0
                mujoco.mj_step(m, d)
                if PS[PS_STATUS] != OK:
                    break
        else:
            mujoco.mj_step(m, d, k)
        finish(TABLE)
        self._bind(*self._idle)  # this batch's buffers may go; a call until the next is the torque only
        return int(PS[PS_K])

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
