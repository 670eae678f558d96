"""Injected faults, shared by both plants (MuJoCo and the ideal one): their events.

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

The faults are data: the scenario's fields are the schedule, which the compiled step
reads (:mod:`hfpc.sim.stepper`) and marks on each step's fault bits; the events (a window
opening or closing, a spike, the stiffness step, each wall move) are read back from those
bits here.
"""

from __future__ import annotations

from typing import Final

import numpy as np

from hfpc.sim.stepper import FLAG_DROPOUT, FLAG_RETRACT, FLAG_SPIKE, FLAG_STIFF

DROPOUT_READING: Final = 0.0
"""What the force sensor reads during a dropout [N] (the compiled step writes 0.0)."""


def fault_events(t: np.ndarray, flags: np.ndarray, before: int, *, retract: float = 0.0,
                 spike: float = 0.0, stiffness: float = 0.0) -> tuple[list[tuple[float, str]],
                                                                   list[tuple[float, float]], int]:
    """(notes, wall moves, the last step's bits) of a batch of steps at times t [s] with
    their fault bits, ``before`` the bits of the step before the batch: a note (t, text) at
    every transition and every spike, a wall move (t, offset [m]) at each retraction and
    return. retract [m], spike [N], stiffness [N/m]: the amounts, for the texts."""
    bits = flags.astype(np.int64)
    prev = np.concatenate([[before], bits[:-1]])
    notes: list[tuple[float, str]] = []
    moves: list[tuple[float, float]] = []
    for k in np.flatnonzero((bits != prev) | (bits & FLAG_SPIKE != 0)).tolist():
        b, p, at = int(bits[k]), int(prev[k]), float(t[k])
        if (b ^ p) & FLAG_DROPOUT:
            what = "begins (reads 0 N)" if b & FLAG_DROPOUT else "ends"
            notes.append((at, f"fault: force sensor dropout {what}"))
        if b & FLAG_SPIKE:
            notes.append((at, f"fault: force spike {spike:+g} N"))
        if (b ^ p) & FLAG_RETRACT:
            on = bool(b & FLAG_RETRACT)
            notes.append((at, f"fault: wall {f'retracts by {retract:g} m' if on else 'returns'}"))
            moves.append((at, retract if on else 0.0))
        if b & FLAG_STIFF and not p & FLAG_STIFF:
            notes.append((at, f"fault: wall stiffness steps to {stiffness:g} N/m"))
    return notes, moves, int(bits[-1]) if len(bits) else before
