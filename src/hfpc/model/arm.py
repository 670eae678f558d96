"""The planar arms: the paper's two-link arm in closed form, and the n-link chain.

:class:`TwoLinkArm` is the paper's arm (every two-link result is computed with its closed
form below); :class:`PlanarArm` is a planar serial chain of any number of links (the
redundant three-link arm), whose terms are a recursion over the links
(:func:`hfpc.model.arm_kernel.planar_terms`). :func:`planar_arm` gives the right one for a
link count; both expose ``n``, ``consts``, :meth:`matrices` and :meth:`tip`.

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

from hfpc.control.command import Array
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

    @property
    def n(self) -> int:
        """Joints: 2."""
        return 2

    def matrices(self, q: Array, dq: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
        """(M, C, G, x, H, dH) at q [rad], dq [rad/s] as arrays (see :func:`matrices`)."""
        return matrices(self, q, dq)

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

    def posture(self, x1: float, x2: float) -> Array:
        """The starting posture: joint angles [rad] with the tip at (x1, x2) [m], elbow down."""
        return np.array(self.inverse_kinematics(x1, x2))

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


@dataclass(frozen=True)
class PlanarArm:
    """A planar serial chain of n >= 2 revolute joints in the x1-x2 plane (x1 the wall normal,
    x2 up), relative joint angles, gravity g [m/s^2] along -x2, joint 1 at x0 [m].

    Per link i (tuples of n): masses m_i [kg] at the centre of mass lc_i [m] along the link
    from joint i; lengths l_i [m] from joint i to joint i + 1 (the last: joint n to the tip);
    inertias a_i [kg m^2] about the centre of mass and the hinge axis; armature r_i [kg m^2].
    Its terms (M, Christoffel C, G, tip x, H, dH/dt) are :func:`hfpc.model.arm_kernel.planar_terms`.
    """

    masses: tuple[float, ...]
    com: tuple[float, ...]
    lengths: tuple[float, ...]
    inertias: tuple[float, ...]
    armature: tuple[float, ...]
    g: float = 9.8
    x0: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        n = len(self.masses)
        sizes = {len(self.com), len(self.lengths), len(self.inertias), len(self.armature)}
        # the compiled step tells the two models apart by the joint count: two joints are the
        # closed form's (planar_arm() makes a TwoLinkArm of them)
        if n < 3 or sizes != {n}:
            raise ConfigError(f"a PlanarArm needs n >= 3 links (two are a TwoLinkArm) with a mass, centre "
                              f"of mass, length, inertia and armature each, got {n} masses and sizes "
                              f"{sorted(sizes)}")

    @property
    def n(self) -> int:
        """Joints."""
        return len(self.masses)

    @property
    def consts(self) -> np.ndarray:
        """The compiled terms' constants (:func:`planar_consts`)."""
        return planar_consts(self.masses, self.com, self.lengths, self.inertias, self.armature, self.g,
                             self.x0)

    def matrices(self, q: Array, dq: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
        """(M, C, G, x, H, dH) at q [rad], dq [rad/s] as arrays (see :func:`matrices`)."""
        return matrices(self, q, dq)

    def posture(self, x1: float, x2: float) -> Array:
        """The starting posture: joint angles [rad] with the tip at (x1, x2) [m], links 3..n
        level (pointing along +x1, at the wall) and links 1-2 elbow down (q2 > 0), placing
        joint 3 at (x1 - l3 - ... - ln, x2). ConfigError if that point is out of reach."""
        wrist = TwoLinkArm(m1=1.0, m2=1.0, lc1=self.lengths[0], lc2=self.lengths[1], l1=self.lengths[0],
                           lt=self.lengths[1], x0=self.x0)
        rest = sum(self.lengths[2:])
        try:
            q1, q2 = wrist.inverse_kinematics(x1 - rest, x2)
        except ConfigError:
            raise ConfigError(
                f"tip position ({x1:g}, {x2:g}) m must leave joint 3 ({rest:g} m behind the tip, links 3.. "
                f"level) within reach of links 1-2 ({abs(self.lengths[0] - self.lengths[1]):g} to "
                f"{self.lengths[0] + self.lengths[1]:g} m from joint 1)") from None
        return np.array([q1, q2, -(q1 + q2), *([0.0] * (self.n - 3))])


def planar_consts(masses: tuple[float, ...], com: tuple[float, ...], lengths: tuple[float, ...],
                  inertias: tuple[float, ...], armature: tuple[float, ...], g: float,
                  x0: tuple[float, float]) -> np.ndarray:
    """[n, g, x0, then (m_i, lc_i, l_i, a_i, r_i) per link]: what
    :func:`hfpc.model.arm_kernel.planar_terms` reads (any n >= 1)."""
    links = zip(masses, com, lengths, inertias, armature, strict=True)
    return np.array([float(len(masses)), g, x0[0], x0[1], *(float(v) for link in links for v in link)])


def planar_arm(masses: tuple[float, ...], com: tuple[float, ...], lengths: tuple[float, ...],
               inertias: tuple[float, ...], armature: tuple[float, ...], g: float,
               x0: tuple[float, float]) -> TwoLinkArm | PlanarArm:
    """The arm model of these links (:class:`PlanarArm`'s fields): the paper's closed form for
    two, the n-link chain for more."""
    if len(masses) == 2:
        return TwoLinkArm(m1=masses[0], m2=masses[1], lc1=com[0], lc2=com[1], l1=lengths[0], lt=lengths[1],
                          a1=inertias[0], a2=inertias[1], r1=armature[0], r2=armature[1], g=g, x0=x0)
    return PlanarArm(tuple(masses), tuple(com), tuple(lengths), tuple(inertias), tuple(armature), g, x0)


Arm = TwoLinkArm | PlanarArm
"""An arm model: what the controller's nominal model and the plants' truth are."""


def matrices(arm: Arm, q: Array, dq: Array) -> tuple[Array, Array, Array, Array, Array, Array]:
    """(M (n, n) [kg m^2], C (n, n) [kg m^2/s], G (n,) [N m], tip x (2,) [m], H (2, n) [m/rad],
    dH/dt (2, n) [m/(rad s)]) of ``arm`` at q [rad], dq [rad/s]: the compiled terms."""
    from hfpc.model.arm_kernel import arm_terms, terms_arrays

    out = terms_arrays(arm.n)
    arm_terms(arm.consts, np.asarray(q, dtype=float), np.asarray(dq, dtype=float), *out)
    return out
