"""Wall stiffness [N/m] and damping [N s/m] as MuJoCo soft-contact parameters.

MuJoCo's soft constraint, in the direct format solref = (-S, -D) with a
constant impedance d (solimp dmin = dmax = d), gives the normal contact force

    f = [S * pen + D * pen_rate - d * a_n] / ((1 - d) * A)

where pen is the penetration [m], pen_rate its rate [m/s], a_n the
unconstrained normal acceleration and A MuJoCo's diagonal approximation of
the inverse inertia along the normal. For a wall fixed to the world that is
the tip body's ``body_invweight0[body, 0]`` [1/kg], computed once at qpos0,
so it does not change with configuration. Hence

    S = kappa (1 - d) A,   D = c (1 - d) A,

and the last term is a virtual mass d / ((1 - d) A) [kg] added to the wall.
MuJoCo's default d ~ 0.9 makes it tens of kilograms and the wall stops being
a spring in motion; IMPEDANCE = 1e-4 (MuJoCo's minimum) makes it grams.
"""

from __future__ import annotations

from typing import Final

IMPEDANCE: Final = 1e-4
"""MuJoCo's mjMINIMP: the constant solimp d of the wall contact."""


def solref_solimp(stiffness: float, damping: float, inv_weight: float) -> tuple[list[float], list[float]]:
    """MuJoCo (solref, solimp) for a wall of ``stiffness`` [N/m] and ``damping`` [N s/m].

    inv_weight: A, the tip body's translational ``body_invweight0`` [1/kg] (> 0).
    """
    scale = (1.0 - IMPEDANCE) * inv_weight
    return [-stiffness * scale, -damping * scale], [IMPEDANCE, IMPEDANCE, 0.001, 0.5, 2.0]


def virtual_mass(inv_weight: float, impedance: float = IMPEDANCE) -> float:
    """Mass [kg] the soft constraint adds along the normal, for A = inv_weight [1/kg]
    and a constant impedance d (default the wall's)."""
    return impedance / ((1.0 - impedance) * inv_weight)
