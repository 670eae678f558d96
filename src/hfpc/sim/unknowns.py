"""What acts on the plant but is unknown to the controller: T_d and the sensor's errors."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

from hfpc.control.command import Command


class Disturbance(NamedTuple):
    """T_d(t) = amplitude (cos(w t), sin(w t)) [N m], w = freq [rad/s] (the paper: 80, 2)."""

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



def unknown_torque(e: tuple[float, ...], dq1: float, dq2: float, cmd: Command, fr1: float, fr2: float,
                   td1: float, td2: float) -> tuple[float, float]:
    """u = (h(y) - h^(y)) + F_e dq + T_d [N m]: what the law does not know, from (22) and (29).

    e: the TRUE arm's :class:`~hfpc.model.arm.ArmTerms` at (q, dq) [rad, rad/s]; h = M ddq_r
    + C dq_r + G with C = h [[dq2, dq1 + dq2], [-dq1, 0]] and the command's dq_r, ddq_r;
    h^: the command's; fr: the true viscous friction [N m s/rad]; td: the applied T_d
    [N m]. With r = dq - dq_r the plant (1) and the torque (29) give the closed loop
    M r' = -(K_d + C) r + W^T zeta - beta r/|r| - u (plus the contact term's mismatch
    H^T [F, 0] - H^^T [F_meas, 0], zero when the kinematics are exact and F is read
    without delay or noise).
    """
    m11, m12, m22, hc, g1, g2 = e[:6]
    dqr1, dqr2, ddqr1, ddqr2, hh1, hh2 = cmd.dq_r1, cmd.dq_r2, cmd.ddq_r1, cmd.ddq_r2, cmd.h_hat1, cmd.h_hat2
    h1 = m11 * ddqr1 + m12 * ddqr2 + (hc * dq2 * dqr1 + hc * (dq1 + dq2) * dqr2) + g1
    h2 = m12 * ddqr1 + m22 * ddqr2 + (-hc * dq1 * dqr1) + g2
    return (h1 - hh1 + fr1 * dq1 + td1, h2 - hh2 + fr2 * dq2 + td2)
