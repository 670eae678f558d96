"""The general n-joint hybrid force/position law in matrix form: the slow, obvious reference.

The product (:mod:`oracle.law`) evaluates the paper's case (n = m = 2,
s = 1, P = [kappa, 0]) in plain floats; this package is the law (19)-(32) as
written, for any n >= m >= s, any full-row-rank P, a matrix K_d, the damped
H+ near a singularity, phi0, and any nominal model given as rigid-body
matrices. The tests compare the product against it step by step. It imports
only numpy, pinocchio and :mod:`hfpc.errors` from the product. Apart from it,
:mod:`oracle.metrics` adds the episode metrics up row by row into the product's
accumulator state.
"""

from oracle.bound import K_BOUND, AdaptiveBound
from oracle.dynamics import (
    Dynamics,
    PinocchioArm,
    PlanarArm,
    PointMassArm,
    Terms,
    planar_chain,
    planar_two_link,
)
from oracle.law import Command, Diagnostics, HybridForcePositionController, Observation
from oracle.params import DFORCE_MODES, HfpcParams
from oracle.projections import (
    check_full_row_rank,
    force_projections,
    jacobian_projections,
    pinv_rows,
    sigma_min,
    sigma_min_from_gram,
    singular_damping,
)
from oracle.rbf import RbfNetwork
from oracle.redundancy import GradientReference
from oracle.references import PaperReference, Reference, check_reference_sizes

__all__ = [
    "DFORCE_MODES",
    "K_BOUND",
    "AdaptiveBound",
    "Command",
    "Diagnostics",
    "Dynamics",
    "GradientReference",
    "HfpcParams",
    "HybridForcePositionController",
    "Observation",
    "PaperReference",
    "PinocchioArm",
    "PlanarArm",
    "PointMassArm",
    "RbfNetwork",
    "Reference",
    "Terms",
    "check_full_row_rank",
    "check_reference_sizes",
    "force_projections",
    "jacobian_projections",
    "pinv_rows",
    "planar_chain",
    "planar_two_link",
    "sigma_min",
    "sigma_min_from_gram",
    "singular_damping",
]
