"""Closed-form nominal model of the planar two-link arm, parameters read from Pinocchio.

:class:`hfpc.nominal.PinocchioArm` evaluates M, C, G, x, H and dH with
Pinocchio (about 20 us per call from Python, mostly array handling). For the
project's arm the same terms have a closed form in a handful of float
operations. :class:`TwoLinkNominal` evaluates that closed form with parameters
READ FROM the Pinocchio model (so ``mass_scale``, a changed MJCF mass, length
or link inertia is picked up), and refuses (:class:`hfpc.errors.ModelError`)
any model that is not of this shape, so that a different MJCF falls back to
the general Pinocchio path:

- two revolute joints, a serial chain universe -> joint1 -> joint2, both axes
  (0, -1, 0) in their joint frames (a positive angle lifts the arm in the x-z
  plane), joint frames not rotated;
- joint 2 and each link's centre of mass on the x axis of their parent frame
  (``lever = (lc_i, 0, 0)``); joint 1 anywhere (a constant offset of x);
- the tip frame on joint 2's x axis; gravity (0, 0, -g).

With a_i the link rotational inertia about its centre of mass and the hinge
axis [kg m^2], lc_i the distance joint i -> centre of mass i [m], l1 the
distance joint 1 -> joint 2 [m], lt the distance joint 2 -> tip [m] and
armature r_i [kg m^2] (Pinocchio's crba adds it to the diagonal of M):

    M11 = m1 lc1^2 + a1 + m2 (l1^2 + lc2^2 + 2 l1 lc2 c2) + a2 + r1
    M12 = m2 (lc2^2 + l1 lc2 c2) + a2,      M22 = m2 lc2^2 + a2 + r2
    h = -m2 l1 lc2 s2,   C = [[h dq2, h (dq1 + dq2)], [-h dq1, 0]]
    G1 = (m1 lc1 + m2 l1) g c1 + m2 lc2 g c12,   G2 = m2 lc2 g c12
    x = p0 + (l1 c1 + lt c12, l1 s1 + lt s12)

C is the Christoffel-symbol Coriolis matrix, the one Pinocchio's
``computeCoriolisMatrix`` returns (``dM/dt - 2 C`` skew-symmetric).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from hfpc.dynamics import Terms
from hfpc.errors import ModelError

if TYPE_CHECKING:
    import pinocchio as pin

_AXIS = np.array([0.0, -1.0, 0.0])
_TOL = 1e-12

FloatTerms = tuple[
    float, float, float,  # M11, M12, M22 [kg m^2]
    float,  # Coriolis coefficient h [kg m^2]: C = h [[dq2, dq1 + dq2], [-dq1, 0]]
    float, float,  # G1, G2 [N m]
    float, float,  # x1, x2 [m]
    float, float, float, float,  # H11, H12, H21, H22 [m/rad]
    float, float, float, float,  # dH11, dH12, dH21, dH22 [m/(rad s)]
]
"""What :meth:`TwoLinkNominal.eval` returns, all plain floats."""


@dataclass(frozen=True)
class TwoLinkNominal:
    """The closed form above; build it with :meth:`from_pinocchio`.

    m1, m2 [kg]; lc1, lc2, l1, lt [m]; a1, a2, r1, r2 [kg m^2]; g [m/s^2];
    x0 (x1, x2 offset of joint 1) [m].
    """

    m1: float
    m2: float
    lc1: float
    lc2: float
    l1: float
    lt: float
    a1: float
    a2: float
    r1: float
    r2: float
    g: float
    x0: tuple[float, float] = (0.0, 0.0)
    _consts: tuple[float, ...] = field(init=False, repr=False, compare=False)
    """The constant products of :meth:`eval` (set by __post_init__)."""

    @property
    def n(self) -> int:
        """Number of joints (2)."""
        return 2

    @property
    def m(self) -> int:
        """Task-space dimension (2: the tip's x1, x2)."""
        return 2

    @classmethod
    def from_pinocchio(cls, model: pin.Model, tip_frame: str = "tip") -> TwoLinkNominal:
        """Read the parameters of a Pinocchio model (e.g. ``PinocchioArm(...).model``).

        Raises ModelError, naming what differs, if the model is not the planar
        two-link point-on-axis arm described in the module docstring.
        """

        def refuse(why: str) -> ModelError:
            return ModelError(f"not a planar two-link arm for the closed-form model: {why}")

        if model.nq != 2 or model.nv != 2 or model.njoints != 3:
            raise refuse(f"nq={model.nq}, nv={model.nv}, njoints={model.njoints} (want 2, 2, 3)")
        if list(model.parents) != [0, 0, 1]:
            raise refuse(f"joint parents {list(model.parents)} (want a serial chain [0, 0, 1])")
        for i in (1, 2):
            axis = _revolute_axis(model, i)
            if axis is None or not np.allclose(axis, _AXIS, rtol=0.0, atol=_TOL):
                raise refuse(f"joint {i} is {model.joints[i].shortname()} with axis {axis} "
                             f"(want revolute about (0, -1, 0))")
            placement = model.jointPlacements[i]
            if not np.allclose(placement.rotation, np.eye(3), rtol=0.0, atol=_TOL):
                raise refuse(f"joint {i}'s frame is rotated")
            lever = model.inertias[i].lever
            if abs(lever[1]) > _TOL or abs(lever[2]) > _TOL:
                raise refuse(f"link {i}'s centre of mass {lever.tolist()} is off its x axis")
        p1 = model.jointPlacements[1].translation
        if abs(p1[1]) > _TOL:
            raise refuse(f"joint 1 at {p1.tolist()} is out of the x-z plane")
        p2 = model.jointPlacements[2].translation
        if abs(p2[1]) > _TOL or abs(p2[2]) > _TOL:
            raise refuse(f"joint 2 at {p2.tolist()} is off link 1's x axis")
        if not model.existFrame(tip_frame):
            raise refuse(f"no frame '{tip_frame}'")
        frame = model.frames[model.getFrameId(tip_frame)]
        tip = frame.placement.translation
        if frame.parentJoint != 2 or abs(tip[1]) > _TOL or abs(tip[2]) > _TOL:
            raise refuse(f"tip frame on joint {frame.parentJoint} at {tip.tolist()} "
                         f"(want joint 2, on its x axis)")
        grav = np.asarray(model.gravity.linear, dtype=float)
        if abs(grav[0]) > _TOL or abs(grav[1]) > _TOL:
            raise refuse(f"gravity {grav.tolist()} is not along -z")
        arm = np.asarray(model.armature, dtype=float)
        in1, in2 = model.inertias[1], model.inertias[2]
        return cls(
            m1=float(in1.mass),
            m2=float(in2.mass),
            lc1=float(in1.lever[0]),
            lc2=float(in2.lever[0]),
            l1=float(p2[0]),
            lt=float(tip[0]),
            # rotational inertia about the centre of mass and the hinge (y) axis
            a1=float(in1.inertia[1, 1]),
            a2=float(in2.inertia[1, 1]),
            r1=float(arm[0]),
            r2=float(arm[1]),
            g=float(-grav[2]),
            x0=(float(p1[0]), float(p1[2])),
        )

    def __post_init__(self) -> None:
        # the constant products of eval, each computed as eval's expressions would (Python
        # evaluates left to right, so a constant prefix is the same float)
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
        object.__setattr__(self, "_consts", consts)  # frozen dataclass

    def eval(self, q1: float, q2: float, dq1: float, dq2: float) -> FloatTerms:
        """All terms at q [rad], dq [rad/s] as plain floats (see :data:`FloatTerms`)."""
        a, b, m11_0, m22, na, kg2, kg1, l1, nl1, lt, nlt, r1, x01, x02 = self._consts
        c1, s1 = math.cos(q1), math.sin(q1)
        c2, s2 = math.cos(q2), math.sin(q2)
        c12, s12 = math.cos(q1 + q2), math.sin(q1 + q2)
        ac2 = a * c2
        m12 = b + ac2
        m11 = m11_0 + m12 + ac2 + r1  # m1 lc1^2 + a1 + m2 l1^2 + M12 + a c2 + r1
        h = na * s2
        w = dq1 + dq2
        g2 = kg2 * c12
        g1 = kg1 * c1 + g2
        # tip: x = p0 + l1 (c1, s1) + lt (c12, s12); H = dx/dq; dH = dH/dt
        h12, h22 = nlt * s12, lt * c12
        nl1s1 = nl1 * s1
        h11, h21 = nl1s1 + h12, l1 * c1 + h22  # -l1 s1 + H12, l1 c1 + H22
        dh12, dh22 = -h22 * w, h12 * w
        dh11, dh21 = nl1 * c1 * dq1 + dh12, nl1s1 * dq1 + dh22
        x1 = x01 + h21
        x2 = x02 - h11
        return (m11, m12, m22, h, g1, g2, x1, x2,
                h11, h12, h21, h22, dh11, dh12, dh21, dh22)

    @staticmethod
    def coriolis(h: float, dq1: float, dq2: float) -> tuple[float, float, float, float]:
        """C = (C11, C12, C21, C22) [kg m^2/s] from eval's coefficient h [kg m^2] and dq [rad/s]."""
        return (h * dq2, h * (dq1 + dq2), -h * dq1, 0.0)

    def terms(self, q: np.ndarray, dq: np.ndarray) -> Terms:
        """The same :class:`~hfpc.dynamics.Terms` as ``PinocchioArm.terms`` (slower than eval)."""
        q1, q2, dq1, dq2 = float(q[0]), float(q[1]), float(dq[0]), float(dq[1])
        (m11, m12, m22, h, g1, g2, x1, x2,
         h11, h12, h21, h22, dh11, dh12, dh21, dh22) = self.eval(q1, q2, dq1, dq2)
        c11, c12, c21, c22 = self.coriolis(h, dq1, dq2)
        return Terms(
            M=np.array([[m11, m12], [m12, m22]]),
            C=np.array([[c11, c12], [c21, c22]]),
            G=np.array([g1, g2]),
            x=np.array([x1, x2]),
            H=np.array([[h11, h12], [h21, h22]]),
            dH=np.array([[dh11, dh12], [dh21, dh22]]),
        )


def _revolute_axis(model: pin.Model, i: int) -> np.ndarray | None:
    """The unit axis of revolute joint i in its frame, or None if it is not revolute."""
    name = model.joints[i].shortname()
    fixed = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
             "JointModelRZ": (0.0, 0.0, 1.0)}
    if name in fixed:
        return np.array(fixed[name])
    if name == "JointModelRevoluteUnaligned":
        return np.asarray(model.joints[i].extract().axis, dtype=float)
    return None
