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
a spring in motion; a small d (default 1e-4, MuJoCo's minimum) makes it
grams.
"""

from __future__ import annotations

from dataclasses import dataclass

from hfpc.errors import ConfigError, check_nonnegative, check_positive

MJ_MIN_IMPEDANCE = 1e-4  # MuJoCo's mjMINIMP


@dataclass(frozen=True)
class ContactParams:
    """Wall contact as a linear spring-damper.

    stiffness: kappa [N/m] (the paper: 1e4). damping: c [N s/m] (the paper: 0).
    impedance: MuJoCo's constant solimp d, in [1e-4, 0.99]; small keeps the
    virtual mass of the soft constraint negligible.
    """

    stiffness: float = 1.0e4
    damping: float = 0.0
    impedance: float = MJ_MIN_IMPEDANCE

    def __post_init__(self) -> None:
        check_positive("wall_stiffness", self.stiffness, "N/m")
        check_nonnegative("wall_damping", self.damping, "N s/m")
        if not (MJ_MIN_IMPEDANCE <= self.impedance <= 0.99):
            raise ConfigError(
                f"contact impedance must be in [{MJ_MIN_IMPEDANCE}, 0.99], got {self.impedance!r}"
            )

    def virtual_mass(self, inv_weight: float) -> float:
        """Mass [kg] the soft constraint adds along the normal."""
        return self.impedance / ((1.0 - self.impedance) * inv_weight)


def solref_solimp(params: ContactParams, inv_weight: float) -> tuple[list[float], list[float]]:
    """MuJoCo (solref, solimp) giving params' stiffness and damping.

    inv_weight: A, the tip body's translational ``body_invweight0`` [1/kg].
    """
    check_positive("inv_weight", inv_weight, "1/kg")
    scale = (1.0 - params.impedance) * inv_weight
    solref = [-params.stiffness * scale, -params.damping * scale]
    d = params.impedance
    solimp = [d, d, 0.001, 0.5, 2.0]
    return solref, solimp
