"""What a plant simulation reports after each physics step."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from hfpc.control.law import Command, HybridForcePositionController
from hfpc.dynamics import Array


@dataclass(frozen=True, eq=False)
class StepRecord:
    """State at the start of step k and what happened during it.

    t [s], q [rad], dq [rad/s], x: tip (x1, x2) [m], force: contact normal
    force at that state [N] (the truth, not the controller's delayed or noisy
    reading), measured: what the controller was given [N], contact: tip on
    the wall, cmd: the controller's command (torque and diagnostics), tau:
    torque applied [N m] (after any saturation).
    """

    t: float
    q: Array
    dq: Array
    x: Array
    force: float
    measured: float
    contact: bool
    cmd: Command
    tau: Array


class PlantSim(Protocol):
    """A plant that steps itself with a controller attached."""

    model_xml: str
    controller: HybridForcePositionController

    def step(self) -> StepRecord:
        """Advance one physics step; the controller's adaptive state once."""
        ...

    def warnings(self) -> list[str]:
        """Simulator warnings raised so far (empty if none)."""
        ...
