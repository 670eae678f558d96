"""State-dependent joint references of a redundant arm: dq_s = -k grad w(q), the descent of a
quadratic secondary measure w(q) = (q - q_c)^T W (q - q_c) / 2 about a posture q_c.

The :class:`~oracle.references.Reference` of a time is a function of t only; the redundancy
reference depends on the state, so the controller takes it separately (``joint_reference``
of :class:`~oracle.law.HybridForcePositionController`): a callable ``(q, dq) -> (dq_s,
ddq_s)`` whose values replace the reference's dq_s, ddq_s. Along a motion, d/dt dq_s =
-k W dq (W constant), so ddq_s = -k W dq is the exact derivative.

- hold: W = 0 (dq_s = 0, the self-motion held still);
- centre: W = I, w = |q - q_c|^2 / 2 (joint centring);
- orient: W = 1 1^T, w = (1^T (q - q_c))^2 / 2 (the planar last link's angle, the sum of
  the relative joint angles, held at its value at q_c).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hfpc.errors import ConfigError
from oracle.dynamics import Array

KINDS = ("hold", "centre", "orient")


def measure_matrix(kind: str, n: int) -> Array:
    """W (n, n) of the secondary measure ``kind`` (one of :data:`KINDS`)."""
    if kind == "hold":
        return np.zeros((n, n))
    if kind == "centre":
        return np.eye(n)
    if kind == "orient":
        return np.ones((n, n))
    raise ConfigError(f"kind must be one of {KINDS}, got {kind!r}")


@dataclass(frozen=True, eq=False)
class GradientReference:
    """``(q, dq) -> (dq_s, ddq_s)`` = (-k W (q - q_c), -k W dq) [rad/s, rad/s^2]; k [1/s],
    q_c (n,) [rad], W (n, n) symmetric."""

    k: float
    q_c: Array
    W: Array

    @classmethod
    def of(cls, kind: str, k: float, q_c: Array) -> GradientReference:
        q_c = np.array(q_c, dtype=float)
        return cls(float(k), q_c, measure_matrix(kind, q_c.shape[0]))

    def __call__(self, q: Array, dq: Array) -> tuple[Array, Array]:
        return -self.k * (self.W @ (q - self.q_c)), -self.k * (self.W @ dq)

    def measure(self, q: Array) -> float:
        """w(q) [rad^2]."""
        e = q - self.q_c
        return 0.5 * float(e @ self.W @ e)
