"""What acts on the plant but is unknown to the controller: T_d and the sensor's errors."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np


class Disturbance(NamedTuple):
    """T_d(t) = amplitude [cos(w t), sin(w t)] [N m], w = freq [rad/s] (the paper: 80, 2)."""

    amplitude: float = 80.0
    freq: float = 2.0

    def __call__(self, t: float) -> tuple[float, float]:
        amp, w = self
        return (amp * math.cos(w * t), amp * math.sin(w * t))


class ForceSensor:
    """Additive Gaussian noise (std [N], drawn once per physics step from a seeded
    stream separate from the RBF centres' one) and a constant bias [N]."""

    def __init__(self, noise: float, bias: float, seed: int) -> None:
        self.noise = noise
        self.bias = bias
        self._rng = np.random.default_rng([seed, 0x5E45])
        # a constant error needs no Python frame per step
        self.error: Callable[[], float] = (
            self._noisy if noise > 0.0 else itertools.repeat(bias + 0.0).__next__)
        """This step's sensor error [N]."""

    def _noisy(self) -> float:
        return self.bias + float(self._rng.normal(0.0, self.noise))
