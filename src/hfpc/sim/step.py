"""What the episode loop needs of a plant: batches of step rows, and what stopped them."""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import TYPE_CHECKING, Protocol

import numpy as np

from hfpc.control.command import Array
from hfpc.errors import DivergedError, HfpcError
from hfpc.scenario import Scenario
from hfpc.sim.blob import Blob
from hfpc.sim.stepper import MUJOCO_WARNING, NON_FINITE, PS_STATUS, PS_T, SINGULAR_H

if TYPE_CHECKING:
    from hfpc.model.plant import Plant


class Sim(Protocol):
    """A plant with a controller attached, stepped in batches by the episode loop."""

    model_xml: str
    blob: Blob
    n: int
    """The arm's joints."""
    plant: Plant
    """The compiled scene it simulates (the ideal plant: whose arm it integrates); its link
    lengths draw the episode's log."""

    def running(self) -> AbstractContextManager[object]:
        """The block inside which :meth:`steps` may be called (MuJoCo's callback installed)."""
        ...

    def steps(self, rows: Array, flags: Array, k: int) -> int:
        """Advance up to k physics steps, each writing one row of ``rows`` (a (>= k, WIDTH)
        float64 buffer) and its fault bits into ``flags``; returns the rows written (fewer
        when the step halted: :func:`halted`)."""
        ...

    def warnings(self) -> list[str]:
        """Simulator warnings raised so far (empty if none)."""
        ...


class SensorErrors:
    """Each physics step's sensor error [N]: a constant bias plus Gaussian noise (std [N]),
    drawn from a seeded stream separate from the RBF centres' one, in batches."""

    def __init__(self, s: Scenario) -> None:
        self.noise, self.bias = s.sensor_noise, s.sensor_bias
        self._rng = np.random.default_rng([s.seed, 0x5E45])

    def draw(self, k: int) -> Array:
        """The errors of the next k steps [N]."""
        if self.noise > 0.0:
            return self.bias + self._rng.normal(0.0, self.noise, size=k)
        return np.full(k, self.bias + 0.0)


def halted(blob: Blob) -> HfpcError | None:
    """Why the compiled step stopped writing rows, as the error that ends the episode (a
    DivergedError for a non-finite state: status "diverged"; else status "error"), or None."""
    status, t = int(blob["PS"][PS_STATUS]), float(blob["PS"][PS_T])
    if status == NON_FINITE:
        return DivergedError(f"non-finite state at t = {t:.4f} s")
    if status == SINGULAR_H:
        return HfpcError(f"H is exactly singular at t = {t:.4f} s (no inverse)")
    if status == MUJOCO_WARNING:
        return HfpcError(f"MuJoCo raised a warning before t = {t:.4f} s")
    return None
