"""The RBF network's fixed layer (24)-(25): centres, width and input scale.

zeta_i(y) = exp(-|y/scale - c_i|^2 / sigma), sigma dividing the squared
distance directly, as in (25) (it is not a standard deviation). The weights
W (N x n) are the controller's adaptive state (:mod:`hfpc.control.law`).
"""

from __future__ import annotations

from typing import Final, NamedTuple

import numpy as np

from hfpc.control.command import Array

INPUTS: Final = 7
"""Entries of y = [r (2), F (1), q (2), dq (2)]: 3n + s for n = 2, s = 1."""

UNDERFLOW_EXPONENT: Final = 760.0
"""If every squared distance / sigma exceeds this, every zeta_i = exp(-that) is exactly
0.0 in IEEE double (exp underflows below about -745.13); the margin covers rounding."""


class RbfLayer(NamedTuple):
    """What the law needs of the layer.

    exponent_rows (N, 9): [2 c_i, -|c_i|^2, -1] / sigma, so that
    -|y - c_i|^2 / sigma = rows @ [y, 1, |y|^2] (one product for all N);
    c_max: the largest |c_i|; underflow_gap_sq: UNDERFLOW_EXPONENT sigma, the
    squared distance past which every zeta_i is 0; scale: divisors of y, or None.
    """

    exponent_rows: Array
    c_max: float
    underflow_gap_sq: float
    scale: tuple[float, ...] | None
    centres: Array


def random_centres(n_centres: int, centre_range: float, seed: int) -> Array:
    """N centres drawn uniformly in [-centre_range, centre_range]^7 from ``default_rng(seed)``."""
    return np.random.default_rng(seed).uniform(-centre_range, centre_range, size=(n_centres, INPUTS))


def rbf_layer(centres: Array, sigma: float, scale: tuple[float, ...] | None) -> RbfLayer:
    """The layer of these centres (N, 7), width sigma and input divisors."""
    c_sq = np.einsum("ij,ij->i", centres, centres)
    rows = np.hstack([2.0 * centres, -c_sq[:, None], -np.ones((centres.shape[0], 1))]) / sigma
    rows.setflags(write=False)
    return RbfLayer(rows, float(np.sqrt(np.max(c_sq))), UNDERFLOW_EXPONENT * sigma, scale, centres)
