"""What the oracle law knows of the arm: rigid-body matrices at a state, built the obvious way.

:class:`PlanarArm` is a planar serial arm of any number of links, each link's
mass at a point on the link with a rotational inertia about it, plus joint
armature: M from the centre-of-mass Jacobians, the Christoffel-symbol Coriolis
matrix from the analytic dM/dq, G from the potential energy. :class:`PinocchioArm`
is the same set of terms from a Pinocchio model (crba, computeCoriolisMatrix,
computeGeneralizedGravity and the frame Jacobian with its time variation).
Neither evaluates the product's closed form: the tests compare them with it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from hfpc.errors import ConfigError, check_positive

Array = NDArray[np.float64]

TASK_ROWS = (0, 2)
"""World x (the paper's x1) and world z (x2) rows of a 6-D Jacobian."""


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
class PlanarArm:
    """Planar serial arm in the x1-x2 plane (x1 horizontal, x2 up), relative joint angles.

    masses [kg], lengths [m] (joint i -> joint i+1; the last one is joint n ->
    tip), com [m] (joint i -> mass point i, along link i), inertias [kg m^2]
    (about the mass point), armature [kg m^2] (per joint), gravity [m/s^2]
    along -x2, base: (x1, x2) of joint 1 [m].
    """

    masses: tuple[float, ...]
    lengths: tuple[float, ...]
    com: tuple[float, ...]
    inertias: tuple[float, ...]
    armature: tuple[float, ...]
    gravity: float = 9.8
    base: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        n = len(self.masses)
        sizes = {len(self.lengths), len(self.com), len(self.inertias), len(self.armature)}
        if n == 0 or sizes != {n}:
            raise ConfigError(
                f"masses, lengths, com, inertias and armature must be non-empty and of equal length, "
                f"got {n} and {sorted(sizes)}"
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

    def _levers(self, k: int | None) -> Array:
        """Lever lengths of links 0..n-1 for point k (mass point k, or the tip if None)."""
        L = np.array(self.lengths, dtype=float)
        if k is None:
            return L
        out = np.zeros(self.n)
        out[:k] = L[:k]
        out[k] = self.com[k]
        return out

    def point(self, q: Array, k: int | None) -> tuple[Array, Array, Array, Array]:
        """Position (2,), Jacobian (2, n), its dq-derivatives (n, 2, n) [d/dq_k of J] of point k."""
        n = self.n
        th = np.cumsum(q)
        lev = self._levers(k)
        e = np.stack([np.cos(th), np.sin(th)], 1) * lev[:, None]  # (n, 2): link l's lever vector
        e_perp = np.stack([-e[:, 1], e[:, 0]], 1)  # d e_l / d theta_l
        pos = np.array(self.base, dtype=float) + e.sum(0)
        J = np.zeros((2, n))
        dJdq = np.zeros((n, 2, n))
        for j in range(n):  # joint j turns links j..n-1
            J[:, j] = e_perp[j:].sum(0)
            for i in range(n):  # d J[:, j] / d q_i: links l >= max(i, j) turn with q_i
                dJdq[i, :, j] = -e[max(i, j):].sum(0)
        return pos, J, dJdq, th

    def inertia_and_derivative(self, q: Array) -> tuple[Array, Array]:
        """M(q) (n, n) and dM/dq (n, n, n), dM/dq[k] = dM/dq_k."""
        n = self.n
        M = np.diag(np.array(self.armature, dtype=float))
        dM = np.zeros((n, n, n))
        for k in range(n):
            _p, J, dJdq, _th = self.point(q, k)
            Jw = np.zeros(n)
            Jw[: k + 1] = 1.0  # angular velocity of link k (planar): dq_0 + ... + dq_k
            M = M + self.masses[k] * J.T @ J + self.inertias[k] * np.outer(Jw, Jw)
            for i in range(n):
                dM[i] += self.masses[k] * (dJdq[i].T @ J + J.T @ dJdq[i])
        return M, dM

    def terms(self, q: Array, dq: Array) -> Terms:
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        n = self.n
        M, dM = self.inertia_and_derivative(q)
        # Christoffel symbols of the first kind: C_ij = sum_k c_ijk dq_k,
        # c_ijk = (dM_ij/dq_k + dM_ik/dq_j - dM_jk/dq_i) / 2
        C = np.zeros((n, n))
        for i in range(n):
            for j in range(n):
                for k in range(n):
                    C[i, j] += 0.5 * (dM[k, i, j] + dM[j, i, k] - dM[i, j, k]) * dq[k]
        G = np.zeros(n)
        for k in range(n):
            _p, J, _d, _th = self.point(q, k)
            G += self.gravity * self.masses[k] * J[1]  # dV/dq with V = m g x2
        x, H, dHdq, _th = self.point(q, None)
        dH = np.einsum("iaj,i->aj", dHdq, dq)
        return Terms(M=M, C=C, G=G, x=x, H=H, dH=dH)

    def positions(self, q: Array) -> Array:
        """Planar positions of every link end [m], (n, 2); the last row is the tip."""
        th = np.cumsum(q)
        L = np.asarray(self.lengths)
        seg = np.stack([L * np.cos(th), L * np.sin(th)], 1)
        return np.asarray(np.array(self.base) + np.cumsum(seg, axis=0), dtype=float)


def PointMassArm(
    masses: Sequence[float] = (15.61, 11.36), lengths: Sequence[float] = (0.432, 0.432), gravity: float = 9.8
) -> PlanarArm:
    """Each link's mass a point at its distal end (the paper's reference [15]); any number of links."""
    n = len(masses)
    return PlanarArm(tuple(masses), tuple(lengths), tuple(lengths), (0.0,) * n, (0.0,) * n, gravity)


def planar_two_link(arm: Any) -> PlanarArm:
    """The :class:`PlanarArm` of a two-link closed-form arm's parameters (m1, m2, lc1, lc2,
    l1, lt, a1, a2, r1, r2, g, x0, read as attributes): the same arm, other arithmetic."""
    return PlanarArm(
        masses=(arm.m1, arm.m2), lengths=(arm.l1, arm.lt), com=(arm.lc1, arm.lc2),
        inertias=(arm.a1, arm.a2), armature=(arm.r1, arm.r2), gravity=arm.g, base=tuple(arm.x0),
    )  # fmt: skip


def planar_chain(arm: Any) -> PlanarArm:
    """The :class:`PlanarArm` of an n-link chain's parameters (masses, com, lengths, inertias,
    armature, g, x0, read as attributes): the same arm, other arithmetic."""
    return PlanarArm(
        masses=tuple(arm.masses), lengths=tuple(arm.lengths), com=tuple(arm.com),
        inertias=tuple(arm.inertias), armature=tuple(arm.armature), gravity=arm.g, base=tuple(arm.x0),
    )  # fmt: skip


class PinocchioArm:
    """:class:`Dynamics` from a Pinocchio model: M, V_m, G, x, H and dH of ``tip_frame`` at (q, dq)."""

    def __init__(self, model: pin.Model, tip_frame: str = "tip") -> None:
        if not model.existFrame(tip_frame):
            raise ConfigError(f"frame {tip_frame!r} does not exist in the model")
        self.model = model
        self.data = model.createData()
        self.tip_id = model.getFrameId(tip_frame)

    @property
    def n(self) -> int:
        return int(self.model.nv)

    @property
    def m(self) -> int:
        return len(TASK_ROWS)

    def terms(self, q: Array, dq: Array) -> Terms:
        model, data = self.model, self.data
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        M = pin.crba(model, data, q).copy()
        M = np.triu(M) + np.triu(M, 1).T  # crba may fill only the upper triangle
        C = pin.computeCoriolisMatrix(model, data, q, dq).copy()
        G = pin.computeGeneralizedGravity(model, data, q).copy()
        pin.computeJointJacobiansTimeVariation(model, data, q, dq)
        pin.updateFramePlacements(model, data)
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J = pin.getFrameJacobian(model, data, self.tip_id, world)
        dJ = pin.getFrameJacobianTimeVariation(model, data, self.tip_id, world)
        x = data.oMf[self.tip_id].translation
        rows = list(TASK_ROWS)
        return Terms(M=M, C=C, G=G, x=x[rows].copy(), H=J[rows].copy(), dH=dJ[rows].copy())
