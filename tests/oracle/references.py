"""Desired trajectories: what the controller tracks at each instant.

A reference is any callable ``t -> Reference``. :class:`PaperReference` is the
Section 5 scenario, with analytic derivatives (no numerical differentiation).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hfpc.errors import ConfigError, check_finite, check_nonnegative, check_positive
from oracle.dynamics import Array


def _vec(name: str, value: ArrayLike) -> Array:
    a = np.array(value, dtype=float, copy=True)
    if a.ndim != 1:
        raise ConfigError(f"{name} must be a 1-D array, got shape {a.shape}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Reference:
    """Desired values and their first two time derivatives at one instant.

    x_s, dx_s, ddx_s: task position (m,) [m, m/s, m/s^2]; only ``P- x_s``
    matters to the controller. F_s, dF_s, ddF_s: force (s,) [N, N/s, N/s^2].
    q_s, dq_s, ddq_s: joint reference (n,) [rad, rad/s, rad/s^2], used only
    through ``H-`` (redundant arms); zero in the paper. Arrays are read-only.
    """

    x_s: Array
    dx_s: Array
    ddx_s: Array
    F_s: Array
    dF_s: Array
    ddF_s: Array
    q_s: Array
    dq_s: Array
    ddq_s: Array

    def __post_init__(self) -> None:
        for group in (("x_s", "dx_s", "ddx_s"), ("F_s", "dF_s", "ddF_s"),
                      ("q_s", "dq_s", "ddq_s")):
            shape = None
            for name in group:
                a = _vec(name, getattr(self, name))
                if shape is not None and a.shape != shape:
                    raise ConfigError(
                        f"{name} must have shape {shape} like {group[0]}, "
                        f"got shape {a.shape}"
                    )
                shape = a.shape
                object.__setattr__(self, name, a)

    @property
    def m(self) -> int:
        """Task-space dimension."""
        return int(self.x_s.shape[0])

    @property
    def s(self) -> int:
        """Number of force-controlled directions."""
        return int(self.F_s.shape[0])

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(self.q_s.shape[0])


@dataclass(frozen=True)
class PaperReference:
    """The Section 5 references, as a callable ``t [s] -> Reference``.

    F_s(t) = f0 (1 - a sin(w t)) [N]; x2s(t) = x2_final (1 - exp(-t / tau)) [m];
    x1s = x1e constant [m] (P- removes x1, so it only shows in diagnostics);
    q_s = dq_s = ddq_s = 0 in R^n_joints (H- = 0 for the square paper arm).

    f0 [N], a [-] (>= 0), w [rad/s] (>= 0), x2_final [m], tau [s] (> 0),
    x1e [m], n_joints (>= 1).
    """

    f0: float = 20.0
    a: float = 0.5
    w: float = 1.0
    x2_final: float = 0.5
    tau: float = 1.0
    x1e: float = 0.61
    n_joints: int = 2

    def __post_init__(self) -> None:
        check_finite("f0", self.f0, "N")
        check_nonnegative("a", self.a)
        check_nonnegative("w", self.w, "rad/s")
        check_finite("x2_final", self.x2_final, "m")
        check_positive("tau", self.tau, "s")
        check_finite("x1e", self.x1e, "m")
        if (
            isinstance(self.n_joints, bool)
            or not isinstance(self.n_joints, int)
            or self.n_joints < 1
        ):
            raise ConfigError(
                f"n_joints must be an integer >= 1, got {self.n_joints!r}"
            )

    def __call__(self, t: float) -> Reference:
        """The reference at time t [s]."""
        sw, cw = math.sin(self.w * t), math.cos(self.w * t)
        e = math.exp(-t / self.tau)
        fa = self.f0 * self.a
        zq = np.zeros(self.n_joints)
        return Reference(
            x_s=np.array([self.x1e, self.x2_final * (1.0 - e)]),
            dx_s=np.array([0.0, self.x2_final * e / self.tau]),
            ddx_s=np.array([0.0, -self.x2_final * e / (self.tau * self.tau)]),
            F_s=np.array([self.f0 - fa * sw]),
            dF_s=np.array([-fa * self.w * cw]),
            ddF_s=np.array([fa * self.w * self.w * sw]),
            q_s=zq,
            dq_s=zq,
            ddq_s=zq,
        )


def check_reference_sizes(reference: Callable[[float], Reference], m: int, s: int, n: int) -> None:
    """Raise ConfigError unless ``reference`` gives x_s (m,), F_s (s,) and q_s (n,)."""
    r0 = reference(0.0)
    if (r0.m, r0.s, r0.n) != (m, s, n):
        raise ConfigError(
            f"reference must give x_s, F_s, q_s of sizes (m, s, n) = {(m, s, n)}, "
            f"got {(r0.m, r0.s, r0.n)}"
        )
