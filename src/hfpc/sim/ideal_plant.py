"""The paper's own plant: the analytic two-link arm and the spring wall, compiled.

    M(q) ddq + V_m(q, dq) dq + F_e dq + G(q) + T_d(t) = tau - H^T [F, 0]^T,
    F = kappa max(0, x1 - x1e) (+ c dx1 while in contact, never pulling),

with point masses at the link ends (:class:`~hfpc.model.arm.TwoLinkArm`, or the n-link
:class:`~hfpc.model.arm.PlanarArm` of a three-link scene), integrated
by classical RK4 with the torque held over the step (fixed step dt): the whole step,
controller included, is :func:`hfpc.sim.stepper.ideal_steps`. The controller reads F of
the current state without delay (it is the paper's plant, not a sensor), plus the
scenario's sensor noise and bias. It separates what the controller does from what
MuJoCo's contact does.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from typing import TYPE_CHECKING

import numpy as np

from hfpc.control.command import Array
from hfpc.sim.blob import Blob
from hfpc.sim.stepper import PS_K, ideal_steps, work_size

if TYPE_CHECKING:
    from hfpc.model.plant import Plant


class IdealSim:
    """Analytic plant + compiled controller: the blocks of ``blob`` (the wall, friction and
    faults in its P block, the state in PS); errors: the sensor's error stream; plant: the
    compiled scene whose arm the blocks hold (its MJCF, its link lengths)."""

    def __init__(self, blob: Blob, errors: Callable[[int], Array], plant: Plant) -> None:
        self.blob = blob
        self.errors = errors
        self.plant = plant
        self.model_xml = plant.xml
        self.n = int(blob["q"].size)
        self._work = np.zeros(work_size(self.n))

    def running(self) -> AbstractContextManager[object]:
        return nullcontext(self)

    def steps(self, rows: Array, flags: Array, k: int) -> int:
        n = ideal_steps(self.blob.data, self.blob.layout, rows, flags, self.errors(k), k, self._work)
        self.blob["PS"][PS_K] = n
        return int(n)

    def warnings(self) -> list[str]:
        return []
