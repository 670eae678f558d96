"""What a controller knows of the arm: the nominal rigid-body terms at a state.

A controller sees the arm only through :class:`Dynamics`, so the same
controller drives MuJoCo, the paper's ideal plant, or any other plant.
:class:`PointMassArm` is the analytic planar arm with point masses at the
distal link ends (the paper's reference [15]); :mod:`hfpc.nominal` builds the
same terms with Pinocchio from the MJCF.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from hfpc.errors import ConfigError, check_positive

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Terms:
    """Rigid-body terms at one state (q, dq).

    M: joint-space inertia [kg m^2], (n, n). C: Coriolis matrix V_m with
    dM/dt - 2 C skew-symmetric [kg m^2/s], (n, n). G: gravity torque [N m], (n,).
    x: task position of the tip [m], (m,). H: task Jacobian dx/dq [m/rad], (m, n).
    dH: its time derivative [m/(rad s)], (m, n).
    """

    M: Array
    C: Array
    G: Array
    x: Array
    H: Array
    dH: Array


class Dynamics(Protocol):
    """Nominal model of an n-joint arm with an m-dimensional task space."""

    @property
    def n(self) -> int:
        """Number of joints."""
        ...

    @property
    def m(self) -> int:
        """Task-space dimension."""
        ...

    def terms(self, q: Array, dq: Array) -> Terms:
        """All rigid-body terms at joint angles q [rad] and rates dq [rad/s]."""
        ...


@dataclass(frozen=True)
class PointMassArm:
    """Planar serial arm, each link's mass a point at its distal end.

    masses [kg] and lengths [m] per link, gravity [m/s^2] along -x2. Angles are
    relative (q_i measured from link i-1), the task is the tip (x1, x2) in the
    plane: x1 horizontal (the wall normal), x2 vertical. Any number of links,
    so redundant arms (n > m) are covered too.
    """

    masses: tuple[float, ...] = (15.61, 11.36)
    lengths: tuple[float, ...] = (0.432, 0.432)
    gravity: float = 9.8

    def __post_init__(self) -> None:
        if len(self.masses) != len(self.lengths) or not self.masses:
            raise ConfigError(
                f"masses and lengths must be non-empty and of equal length, "
                f"got {len(self.masses)} and {len(self.lengths)}"
            )
        for i, (mi, li) in enumerate(zip(self.masses, self.lengths, strict=True)):
            check_positive(f"masses[{i}]", mi, "kg")
            check_positive(f"lengths[{i}]", li, "m")
        if self.gravity < 0 or not np.isfinite(self.gravity):
            raise ConfigError(f"gravity must be a finite number >= 0 [m/s^2], got {self.gravity!r}")

    @property
    def n(self) -> int:
        return len(self.masses)

    @property
    def m(self) -> int:
        return 2

    def positions(self, q: Array) -> Array:
        """Planar positions of every link end [m], (n, 2); the last row is the tip."""
        th = np.cumsum(q)
        seg = np.stack([np.asarray(self.lengths) * np.cos(th), np.asarray(self.lengths) * np.sin(th)], 1)
        return np.asarray(np.cumsum(seg, axis=0), dtype=float)

    def point_jacobians(self, q: Array, dq: Array) -> tuple[Array, Array]:
        """Jacobians of every link-end point, (n, 2, n), and their time derivatives."""
        n = self.n
        th = np.cumsum(q)
        w = np.cumsum(dq)
        L = np.asarray(self.lengths)
        J = np.zeros((n, 2, n))
        dJ = np.zeros((n, 2, n))
        for k in range(n):  # point k (end of link k)
            for j in range(k + 1):  # joint j moves links j..k
                s = th[j : k + 1]
                ll = L[j : k + 1]
                ww = w[j : k + 1]
                J[k, 0, j] = -np.sum(ll * np.sin(s))
                J[k, 1, j] = np.sum(ll * np.cos(s))
                dJ[k, 0, j] = -np.sum(ll * np.cos(s) * ww)
                dJ[k, 1, j] = -np.sum(ll * np.sin(s) * ww)
        return J, dJ

    def terms(self, q: Array, dq: Array) -> Terms:
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        J, dJ = self.point_jacobians(q, dq)
        mass = np.asarray(self.masses)
        M = np.einsum("k,kai,kaj->ij", mass, J, J)
        # Christoffel-consistent C: C = sum_k m_k J_k^T dJ_k (point masses), so
        # dM = sum m_k (dJ^T J + J^T dJ) = C + C^T and dM - 2C is skew.
        C = np.einsum("k,kai,kaj->ij", mass, J, dJ)
        G = self.gravity * np.einsum("k,ki->i", mass, J[:, 1, :])
        pos = self.positions(q)
        return Terms(M=M, C=C, G=G, x=pos[-1].copy(), H=J[-1].copy(), dH=dJ[-1].copy())


def two_link_ik(
    x: tuple[float, float], lengths: tuple[float, float] = (0.432, 0.432), elbow_down: bool = True
) -> Array:
    """Joint angles [rad] placing a two-link tip at x = (x1, x2) [m].

    elbow_down picks q2 > 0 with the elbow below the shoulder-tip line (the
    ``home`` pose). Raises ConfigError if x is outside the reachable annulus.
    """
    l1, l2 = lengths
    x1, x2 = float(x[0]), float(x[1])
    r2 = x1 * x1 + x2 * x2
    c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    if not -1.0 <= c2 <= 1.0:
        raise ConfigError(
            f"tip position ({x1:g}, {x2:g}) m must lie within the reachable workspace "
            f"{abs(l1 - l2):g} m <= |x| <= {l1 + l2:g} m, got |x| = {np.sqrt(r2):g} m"
        )
    q2 = float(np.arccos(c2)) * (1.0 if elbow_down else -1.0)
    q1 = float(np.arctan2(x2, x1) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2)))
    return np.array([q1, q2])


@dataclass(frozen=True)
class TwoLinkTerms:
    """Closed-form :class:`PointMassArm` for two links, in plain floats (fast).

    The same terms as ``PointMassArm(masses, lengths, gravity).terms`` (a test
    compares them), about ten times faster: used by the ideal plant, whose
    dynamics are evaluated four times a step.
    """

    m1: float = 15.61
    m2: float = 11.36
    l1: float = 0.432
    l2: float = 0.432
    gravity: float = 9.8

    def eval(
        self, q1: float, q2: float, dq1: float, dq2: float
    ) -> tuple[
        tuple[float, float, float],
        tuple[float, float],
        tuple[float, float],
        tuple[float, float, float, float],
    ]:
        """(M11, M12, M22), C dq, G, tip (x1, x2, dx1, dx2)."""
        m1, m2, l1, l2, g = self.m1, self.m2, self.l1, self.l2, self.gravity
        c1, s1 = math.cos(q1), math.sin(q1)
        c12, s12 = math.cos(q1 + q2), math.sin(q1 + q2)
        c2, s2 = math.cos(q2), math.sin(q2)
        a = m2 * l1 * l2
        m11 = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * a * c2
        m12 = m2 * l2 * l2 + a * c2
        m22 = m2 * l2 * l2
        cdq1 = -a * s2 * (2.0 * dq1 * dq2 + dq2 * dq2)
        cdq2 = a * s2 * dq1 * dq1
        g1 = (m1 + m2) * g * l1 * c1 + m2 * g * l2 * c12
        g2 = m2 * g * l2 * c12
        x1 = l1 * c1 + l2 * c12
        x2 = l1 * s1 + l2 * s12
        w = dq1 + dq2
        dx1 = -l1 * s1 * dq1 - l2 * s12 * w
        dx2 = l1 * c1 * dq1 + l2 * c12 * w
        return (m11, m12, m22), (cdq1, cdq2), (g1, g2), (x1, x2, dx1, dx2)

    def jacobian(self, q1: float, q2: float) -> tuple[float, float, float, float]:
        """Tip Jacobian (H11, H12, H21, H22) [m/rad]."""
        s1, c1 = math.sin(q1), math.cos(q1)
        s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
        return (-self.l1 * s1 - self.l2 * s12, -self.l2 * s12, self.l1 * c1 + self.l2 * c12, self.l2 * c12)
