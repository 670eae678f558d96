"""Adaptive bound (28), its update (32) and the robust term of (29).

beta = b + c|dq| + d + eps_N = Q(dq)^T phi with Q = [1, |dq|, 1, 1] (k = 4):
phi's entries carry the units that make Q^T phi a torque [N m]. The robust
term ``-beta r / |r|`` is discontinuous at r = 0; an optional boundary layer
eps [rad/s] smooths it to ``-beta r / (|r| + eps)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hfpc.errors import check_nonnegative, check_positive
from oracle.dynamics import Array

K_BOUND = 4
"""Length k of the regressor Q and of phi."""


@dataclass(frozen=True)
class AdaptiveBound:
    """Adaptive bound with Gamma_phi = gamma_phi I_4.

    gamma_phi (> 0): adaptation gain. boundary_layer eps (>= 0) [rad/s]: 0 is
    the literal paper. leakage sigma_phi (>= 0) [1/s-like]: 0 is the literal
    paper, where phi can only grow; > 0 gives
    ``dphi = Gamma_phi (Q |r| - sigma_phi phi)``.
    """

    gamma_phi: float = 5.0
    boundary_layer: float = 0.0
    leakage: float = 0.0
    max_slope: float = 0.0
    """The robust term's largest slope beta / den [N m s/rad] (0: no limit)."""

    def __post_init__(self) -> None:
        check_positive("gamma_phi", self.gamma_phi)
        check_nonnegative("boundary_layer", self.boundary_layer, "rad/s")
        check_nonnegative("leakage", self.leakage)

    @staticmethod
    def regressor(dq: Array) -> Array:
        """Q(dq) = [1, |dq|, 1, 1]."""
        return np.array([1.0, math.sqrt(float(dq @ dq)), 1.0, 1.0])

    @staticmethod
    def beta(phi: Array, Q: Array) -> float:
        """beta_hat = Q^T phi_hat [N m]."""
        return float(Q @ phi)

    def robust_term(self, beta: float, r: Array) -> Array:
        """``-(beta / |r|) r`` (or ``-beta r / (|r| + eps)``), and with max_slope k at most
        ``-k r`` in magnitude: ``-min(beta / (|r| + eps), k) r``; zeros where the
        denominator is 0, never NaN."""
        den = math.sqrt(float(r @ r)) + self.boundary_layer
        slope = beta / den if den != 0.0 else 0.0
        if self.max_slope > 0.0:
            slope = min(slope, self.max_slope) if den != 0.0 else self.max_slope
        return np.asarray(-slope * r, dtype=float)

    def rate(self, phi: Array, Q: Array, r: Array) -> Array:
        """Update law (32): ``dphi = Gamma_phi (Q |r| - sigma_phi phi)``."""
        g = Q * math.sqrt(float(r @ r))
        if self.leakage != 0.0:
            g = g - self.leakage * phi
        return np.asarray(self.gamma_phi * g, dtype=float)
