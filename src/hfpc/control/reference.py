"""The Section 5 references, with analytic derivatives (no numerical differentiation).

F_s(t) = f0 (1 - a sin(w t)) [N]; x2s(t) = x2_final (1 - exp(-t / tau)) [m];
x1s = x1e [m], constant (P- removes x1, so it shows only in diagnostics).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from hfpc.scenario import Scenario


class Target(NamedTuple):
    """The reference at one instant: x1s, x2s [m], dx2s [m/s], ddx2s [m/s^2],
    F_s [N], dF_s [N/s], ddF_s [N/s^2] (dx1s = ddx1s = 0)."""

    x1s: float
    x2s: float
    dx2s: float
    ddx2s: float
    F_s: float
    dF_s: float
    ddF_s: float


class PaperReference(NamedTuple):
    """The constants of the references: f0 [N], a [-], w [rad/s], x2_final [m], tau [s], x1e [m].

    Calling it at t [s] gives the :class:`Target`.
    """

    f0: float = 20.0
    a: float = 0.5
    w: float = 1.0
    x2_final: float = 0.5
    tau: float = 1.0
    x1e: float = 0.61

    @classmethod
    def of(cls, s: Scenario) -> PaperReference:
        """The references of scenario ``s``."""
        return cls(s.force_mean, s.force_amp, s.force_freq, s.x2_final, s.x2_tau, s.wall_x)

    def __call__(self, t: float) -> Target:
        return Target(*self.values(t))

    def values(self, t: float) -> tuple[float, float, float, float, float, float, float]:
        """The :class:`Target` at t [s] as a plain tuple, in its field order (the per-step
        path unpacks it at once; building a NamedTuple would copy it)."""
        f0, a, w, x2f, tau, x1e = self
        sw, cw = math.sin(w * t), math.cos(w * t)
        e = math.exp(-t / tau)
        fa = f0 * a
        return (x1e, x2f * (1.0 - e), x2f * e / tau, -x2f * e / (tau * tau),
                f0 - fa * sw, -fa * w * cw, fa * w * w * sw)  # fmt: skip
