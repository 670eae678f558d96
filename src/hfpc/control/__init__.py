"""The paper's controller: projections, references, RBF network, adaptive
bound and the control law. Simulator-free: drives any :class:`Dynamics`."""

from __future__ import annotations

from hfpc.control.bound import K_BOUND, AdaptiveBound
from hfpc.control.law import (
    Command,
    Diagnostics,
    HybridForcePositionController,
    Observation,
)
from hfpc.control.params import DFORCE_MODES, HfpcParams
from hfpc.control.projections import (
    ForceProjections,
    JacobianProjections,
    check_full_row_rank,
    force_projections,
    jacobian_projections,
    pinv_rows,
    sigma_min,
    sigma_min_from_gram,
)
from hfpc.control.rbf import RbfNetwork
from hfpc.control.references import PaperReference, Reference

__all__ = [
    "DFORCE_MODES",
    "K_BOUND",
    "AdaptiveBound",
    "Command",
    "Diagnostics",
    "ForceProjections",
    "HfpcParams",
    "HybridForcePositionController",
    "JacobianProjections",
    "Observation",
    "PaperReference",
    "RbfNetwork",
    "Reference",
    "check_full_row_rank",
    "force_projections",
    "jacobian_projections",
    "pinv_rows",
    "sigma_min",
    "sigma_min_from_gram",
]
