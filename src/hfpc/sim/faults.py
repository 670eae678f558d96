"""Injected faults, shared by both plants (MuJoCo and the ideal one).

Every fault is off by default (its amplitude or window is zero). All times
are simulation times [s]; windows are half-open, ``start <= t < end``; a fault
is evaluated once per physics step at the step's start time t and held over
the step. The parameters are the scenario's fault fields (validated there).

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
  MuJoCo: ``model.pair_solref`` is recomputed; ideal plant: kappa changes.
  The controller's nominal stiffness stays.
"""

from __future__ import annotations

import math
from typing import Final

from hfpc.scenario import Scenario

DROPOUT_READING: Final = 0.0
"""What the force sensor reads during a dropout [N]."""


class Faults:
    """The faults' state during one episode; each sim calls the hooks once per step.

    ``notes`` collects (t [s], message) at every transition (a window opening or
    closing, a spike, the stiffness step) for the runner to log on /events;
    ``wall_moves`` the (t [s], offset [m]) of each wall retraction and return, which
    the runner hands to the log so that /scene draws the wall where it is. Every
    wall move also adds a note.
    """

    def __init__(self, s: Scenario) -> None:
        self.params = s
        self.on = s.faults_on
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
            # the next multiple of the period after t, in one step (a loop adding the period
            # could run for ever when the period is below the spacing of floats near t)
            k = math.floor((t + 1e-12) / p.spike_period) + 1
            self._next_spike = max(k * p.spike_period, math.nextafter(t, math.inf))
            self.notes.append((t, f"fault: force spike {p.spike_amplitude:+g} N"))
            out += p.spike_amplitude
        return out

    def clip(self, tau1: float, tau2: float) -> tuple[float, float]:
        """The applied torque [N m]: each joint's clipped to +-tau_limit (unchanged if 0)."""
        lim = self.params.tau_limit
        if lim <= 0.0:
            return tau1, tau2
        return min(max(tau1, -lim), lim), min(max(tau2, -lim), lim)

    def wall_offset(self, t: float) -> float:
        """How far [m] the wall has moved away from the arm (+x1) at t [s]."""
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
