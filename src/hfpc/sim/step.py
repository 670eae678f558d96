"""What one physics step of any plant produced, and what the episode loop needs of a plant."""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import NamedTuple, Protocol

from hfpc.control.command import Command
from hfpc.sim.faults import Faults


class Step(NamedTuple):
    """The state at the start of a physics step and what happened during it.

    t [s]; q1, q2 [rad]; dq1, dq2 [rad/s]; x1, x2: tip [m]; force: contact
    normal force at that state [N] (the truth, not the controller's delayed
    or noisy reading); measured: what the controller was given [N]; contact:
    tip on the wall; tau1, tau2: torque applied [N m] (after any saturation);
    cmd: the controller's command of this step (reference, diagnostics, rates);
    u1, u2: the unknown torque u = (h - h^) + F_e dq + T_d [N m] of the step's state,
    from the plant's true parameters (:func:`hfpc.sim.unknowns.unknown_torque`).
    """

    t: float
    q1: float
    q2: float
    dq1: float
    dq2: float
    x1: float
    x2: float
    force: float
    measured: float
    contact: bool
    tau1: float
    tau2: float
    cmd: Command
    u1: float = 0.0
    u2: float = 0.0


class Sim(Protocol):
    """A plant with a controller attached, stepped by the episode loop."""

    model_xml: str
    faults: Faults

    def running(self) -> AbstractContextManager[object]:
        """The block inside which :meth:`step` may be called (MuJoCo's callback installed)."""
        ...

    def step(self) -> Step:
        """Advance one physics step; the controller's adaptive state once."""
        ...

    def warnings(self) -> list[str]:
        """Simulator warnings raised so far (empty if none)."""
        ...
