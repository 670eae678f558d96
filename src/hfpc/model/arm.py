"""The planar two-link arm in closed form: the one model of the arm's rigid-body terms.

Both the controller's nominal model (parameters read from Pinocchio, see
:mod:`hfpc.model.nominal`) and the paper's ideal plant (point masses, see
:mod:`hfpc.sim.ideal`) evaluate these expressions. With m_i the link masses
[kg], a_i their rotational inertia about the centre of mass and the hinge axis
[kg m^2], lc_i the distance joint i -> centre of mass i [m], l1 the distance
joint 1 -> joint 2 [m], lt the distance joint 2 -> tip [m] and armature r_i
[kg m^2]:

    M11 = m1 lc1^2 + a1 + m2 (l1^2 + lc2^2 + 2 l1 lc2 c2) + a2 + r1
    M12 = m2 (lc2^2 + l1 lc2 c2) + a2,      M22 = m2 lc2^2 + a2 + r2
    h = -m2 l1 lc2 s2,   C = [[h dq2, h (dq1 + dq2)], [-h dq1, 0]]
    G1 = (m1 lc1 + m2 l1) g c1 + m2 lc2 g c12,   G2 = m2 lc2 g c12
    x = p0 + (l1 c1 + lt c12, l1 s1 + lt s12),   H = dx/dq,   dH = dH/dt

C is the Christoffel-symbol Coriolis matrix (dM/dt - 2 C skew-symmetric), the
one Pinocchio's ``computeCoriolisMatrix`` returns. The paper's arm (ref. [15])
is the point-mass case lc_i = l_i, lt = l2, a_i = r_i = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from hfpc.errors import ConfigError


class ArmTerms(NamedTuple):
    """The rigid-body terms at one state, in plain floats.

    m11, m12, m22: inertia M [kg m^2]; h: Coriolis coefficient [kg m^2]
    (C = h [[dq2, dq1 + dq2], [-dq1, 0]]); g1, g2: gravity torque G [N m];
    x1, x2: tip [m]; h11..h22: tip Jacobian H [m/rad]; dh11..dh22: dH/dt
    [m/(rad s)].
    """

    m11: float
    m12: float
    m22: float
    h: float
    g1: float
    g2: float
    x1: float
    x2: float
    h11: float
    h12: float
    h21: float
    h22: float
    dh11: float
    dh12: float
    dh21: float
    dh22: float


@dataclass(frozen=True)
class TwoLinkArm:
    """The closed form above. m1, m2 [kg]; lc1, lc2, l1, lt [m]; a1, a2, r1, r2
    [kg m^2]; g [m/s^2] along -x2; x0: (x1, x2) of joint 1 [m]."""

    m1: float
    m2: float
    lc1: float
    lc2: float
    l1: float
    lt: float
    a1: float = 0.0
    a2: float = 0.0
    r1: float = 0.0
    r2: float = 0.0
    g: float = 9.8
    x0: tuple[float, float] = (0.0, 0.0)
    _k: tuple[float, ...] = field(init=False, repr=False, compare=False)

    @classmethod
    def point_masses(cls, m1: float, m2: float, l1: float, l2: float, g: float) -> TwoLinkArm:
        """The paper's arm: each link's mass m_i [kg] a point at its distal end, lengths l_i [m]."""
        return cls(m1=m1, m2=m2, lc1=l1, lc2=l2, l1=l1, lt=l2, g=g)

    def __post_init__(self) -> None:
        # the constant products of the closed form, in the order the compiled terms read
        # them (:func:`hfpc.model.arm_kernel.two_link_terms`); Python evaluates left to right,
        # so a constant prefix computed here is the same float as inside the full expression
        m1, m2, lc1, lc2, l1, lt, g = self.m1, self.m2, self.lc1, self.lc2, self.l1, self.lt, self.g
        a = m2 * l1 * lc2
        b = m2 * lc2 * lc2 + self.a2
        consts = (
            a, b,
            m1 * lc1 * lc1 + self.a1 + m2 * l1 * l1,  # the first terms of M11
            b + self.r2,  # M22
            -a,  # h = -a s2
            m2 * lc2 * g,  # G2 = m2 lc2 g c12
            (m1 * lc1 + m2 * l1) * g,  # G1 = that c1 + G2
            l1, -l1, lt, -lt, self.r1, self.x0[0], self.x0[1],
        )  # fmt: skip
        object.__setattr__(self, "_k", consts)

    @property
    def consts(self) -> np.ndarray:
        """The constant products the compiled terms read (14,)."""
        return np.array(self._k)

    @property
    def lengths(self) -> tuple[float, float]:
        """(l1, lt): joint 1 -> joint 2 and joint 2 -> tip [m]."""
        return (self.l1, self.lt)

    def terms(self, q1: float, q2: float, dq1: float, dq2: float) -> ArmTerms:
        """All terms at q [rad], dq [rad/s], by name (the compiled closed form)."""
        from hfpc.model.arm_kernel import terms_arrays, two_link_terms

        M, C, G, x, H, dH = terms_arrays()
        two_link_terms(self.consts, np.array([q1, q2]), np.array([dq1, dq2]), M, C, G, x, H, dH)
        h = self._k[4] * math.sin(q2)  # C = h [[dq2, dq1 + dq2], [-dq1, 0]]
        return ArmTerms(M[0, 0], M[0, 1], M[1, 1], h, G[0], G[1], x[0], x[1], H[0, 0], H[0, 1],
                        H[1, 0], H[1, 1], dH[0, 0], dH[0, 1], dH[1, 0], dH[1, 1])

    def tip(self, q1: float, q2: float) -> tuple[float, float]:
        """Tip position (x1, x2) [m] at q [rad]."""
        e = self.terms(q1, q2, 0.0, 0.0)
        return e.x1, e.x2

    def inverse_kinematics(self, x1: float, x2: float) -> tuple[float, float]:
        """Joint angles [rad] placing the tip at (x1, x2) [m], elbow down (q2 > 0).

        Raises ConfigError if the point is outside the reachable annulus.
        """
        l1, l2 = self.l1, self.lt
        px, pz = x1 - self.x0[0], x2 - self.x0[1]
        r2 = px * px + pz * pz
        c2 = (r2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if not -1.0 <= c2 <= 1.0:
            raise ConfigError(
                f"tip position ({x1:g}, {x2:g}) m must lie within the reachable workspace "
                f"{abs(l1 - l2):g} m <= |x| <= {l1 + l2:g} m, got |x| = {math.sqrt(r2):g} m"
            )
        q2 = float(np.arccos(c2))
        q1 = float(np.arctan2(pz, px) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2)))
        return q1, q2
