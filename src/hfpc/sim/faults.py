"""Injected faults, shared by both plants (MuJoCo and the ideal one).

Every fault is off by default (its amplitude or window is zero), so a scenario
without faults runs exactly as before. All times are simulation times [s];
windows are half-open, ``start <= t < end``; a fault is evaluated once per
physics step at the step's start time t and held over the step.

- Sensor dropout, ``dropout_start <= t < dropout_end`` [s]: the force reading
  the controller receives is exactly 0 N (a disconnected or failed sensor
  reads zero; noise and bias are dropped too). The true contact force is
  unaffected.
- Force spikes, ``spike_amplitude`` [N] every ``spike_period`` [s]: at the
  first step with ``t >= k * spike_period`` (k = 1, 2, ...) the reading gets
  ``+ spike_amplitude`` for that one physics step.
- Contact loss, ``retract_distance`` [m] for ``retract_start <= t <
  retract_end`` [s]: the wall moves away from the arm (+x1) by that distance,
  then returns. MuJoCo: the wall geom's ``model.geom_pos`` is moved; ideal
  plant: x1e is shifted. The controller is not told (its reference keeps x1e).
- Torque saturation, ``tau_limit`` [N m] (0 = unlimited): each applied joint
  torque is clipped to [-tau_limit, tau_limit]. The controller's command is
  unchanged (it does not know); the log and metrics record the applied torque.
- Stiffness step, ``stiffness_step`` [N/m] at ``stiffness_step_time`` [s]
  (0 N/m = none): from that time on the true wall stiffness is the new value.
  MuJoCo: ``model.pair_solref`` is recomputed with
  :func:`hfpc.plant.contact.solref_solimp`; ideal plant: kappa changes. The
  controller's nominal stiffness stays.

No fault can inject NaN: every value is validated finite here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

from hfpc.dynamics import Array
from hfpc.errors import ConfigError, check_nonnegative

if TYPE_CHECKING:
    from hfpc.plant.model import Plant

DROPOUT_READING = 0.0
"""What the force sensor reads during a dropout [N]."""


@dataclass(frozen=True)
class FaultParams:
    """The faults of one episode (see the module docstring); all off by default.

    dropout_start, dropout_end [s]; spike_amplitude [N] (any sign),
    spike_period [s] (0 = no spikes); retract_distance [m] (>= 0),
    retract_start, retract_end [s]; tau_limit [N m] (0 = unlimited);
    stiffness_step [N/m] (0 = none), stiffness_step_time [s].
    """

    dropout_start: float = 0.0
    dropout_end: float = 0.0
    spike_amplitude: float = 0.0
    spike_period: float = 0.0
    retract_distance: float = 0.0
    retract_start: float = 0.0
    retract_end: float = 0.0
    tau_limit: float = 0.0
    stiffness_step: float = 0.0
    stiffness_step_time: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "spike_amplitude":
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ConfigError(f"spike_amplitude must be a finite number [N], got {v!r}")
                object.__setattr__(self, f.name, float(v))
            else:
                object.__setattr__(self, f.name, check_nonnegative(f.name, v))
        for a, b in (("dropout_start", "dropout_end"), ("retract_start", "retract_end")):
            if getattr(self, b) < getattr(self, a):
                raise ConfigError(
                    f"{b} must be >= {a} = {getattr(self, a):g} s (window [start, end)), "
                    f"got {getattr(self, b)!r}"
                )
        if self.spike_amplitude != 0.0 and self.spike_period == 0.0:
            raise ConfigError(
                f"spike_period must be > 0 [s] when spike_amplitude is set, got {self.spike_period!r}"
            )

    @property
    def any(self) -> bool:
        """Whether any fault is switched on."""
        return (
            self.dropout_end > self.dropout_start
            or (self.spike_amplitude != 0.0 and self.spike_period > 0.0)
            or (self.retract_distance > 0.0 and self.retract_end > self.retract_start)
            or self.tau_limit > 0.0
            or self.stiffness_step > 0.0
        )


FAULT_FIELDS = tuple(f.name for f in fields(FaultParams))
"""Scenario fields that make up FaultParams (same names)."""


class Faults:
    """The faults' state during one episode; each sim calls the hooks once per step.

    ``notes`` collects (t [s], message) at every transition (a window opening or
    closing, a spike, the stiffness step) for the runner to log on /events;
    ``wall_moves`` the (t [s], offset [m]) of each wall retraction and return, which
    the runner hands to the log so that /scene draws the wall where it is. Every
    wall move also adds a note.
    """

    def __init__(self, params: FaultParams | None = None) -> None:
        self.params = params or FaultParams()
        self.notes: list[tuple[float, str]] = []
        self.wall_moves: list[tuple[float, float]] = []
        self._next_spike = self.params.spike_period
        self._in_dropout = False
        self._in_retract = False
        self._stepped = False

    def measure(self, t: float, reading: float) -> float:
        """The force reading [N] the controller gets at t [s], given the sensor's reading."""
        p = self.params
        dropout = p.dropout_start <= t < p.dropout_end
        if dropout != self._in_dropout:
            self._in_dropout = dropout
            self.notes.append(
                (t, f"fault: force sensor dropout {'begins (reads 0 N)' if dropout else 'ends'}")
            )
        out = DROPOUT_READING if dropout else reading
        if p.spike_amplitude != 0.0 and p.spike_period > 0.0 and t >= self._next_spike - 1e-12:
            while self._next_spike <= t + 1e-12:
                self._next_spike += p.spike_period
            self.notes.append((t, f"fault: force spike {p.spike_amplitude:+g} N"))
            out += p.spike_amplitude
        return out

    def clip(self, tau: Array) -> Array:
        """The applied torque [N m]: ``tau`` clipped to +-tau_limit (unchanged if 0)."""
        lim = self.params.tau_limit
        if lim <= 0.0:
            return tau
        return np.clip(tau, -lim, lim)

    def wall_offset(self, t: float) -> float:
        """How far the wall has moved away from the arm (+x1) at t [s] [m]."""
        p = self.params
        on = p.retract_distance > 0.0 and p.retract_start <= t < p.retract_end
        if on != self._in_retract:
            self._in_retract = on
            what = f"retracts by {p.retract_distance:g} m" if on else "returns"
            self.notes.append((t, f"fault: wall {what}"))
            self.wall_moves.append((t, p.retract_distance if on else 0.0))
        return p.retract_distance if on else 0.0

    def stiffness(self, t: float) -> float | None:
        """The true wall stiffness [N/m] once the step has happened (t >= its time), else None."""
        p = self.params
        if p.stiffness_step <= 0.0 or t < p.stiffness_step_time:
            return None
        if not self._stepped:
            self._stepped = True
            self.notes.append((t, f"fault: wall stiffness steps to {p.stiffness_step:g} N/m"))
        return p.stiffness_step

    def pop_notes(self) -> list[tuple[float, str]]:
        """The transitions since the last call, oldest first."""
        out, self.notes = self.notes, []
        return out

    def pop_wall_moves(self) -> list[tuple[float, float]]:
        """The wall moves (t [s], offset [m] from its place) since the last call, oldest first."""
        out, self.wall_moves = self.wall_moves, []
        return out


class MujocoFaultHook:
    """Applies the plant faults (wall retraction, stiffness step) to a compiled MuJoCo model.

    Call :meth:`apply` once per physics step, before ``mj_step``. The model is
    edited in place at runtime: ``geom_pos`` of the wall geom (x1 component) and
    ``pair_solref`` of the tip-wall pair, which MuJoCo reads at every step without
    recompiling. Only what changes is written.
    """

    def __init__(self, plant: Plant, faults: Faults) -> None:
        import mujoco

        from hfpc.plant.model import CONTACT_PAIR, WALL_GEOM

        self.faults = faults
        self.model = plant.model
        self.wall = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_GEOM, WALL_GEOM)
        self.pair = _pair_id(plant.model, CONTACT_PAIR)
        self.wall_x0 = float(plant.model.geom_pos[self.wall, 0])
        self.contact = plant.params.contact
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
            from dataclasses import replace

            from hfpc.plant.contact import solref_solimp

            self._stiffness = k
            solref, _ = solref_solimp(replace(self.contact, stiffness=k), self.inv_weight)
            self.model.pair_solref[self.pair, :2] = solref


def _pair_id(model: object, name: str) -> int:
    import mujoco

    pid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PAIR, name)
    if pid < 0:  # pragma: no cover - build_plant requires the pair
        raise ConfigError(f"contact pair must exist in the model, got none named {name!r}")
    return int(pid)
