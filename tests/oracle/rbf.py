"""Radial basis function network (24)-(25) and its weight update (31).

The network is stateless: it holds the centres and width; the weights W
(N x n) are the controller's adaptive state, passed in. Activations
``zeta_i(y) = exp(-|y/scale - c_i|^2 / sigma)`` (note: sigma divides the
squared distance directly, as in (25), it is not a standard deviation).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from hfpc.errors import ConfigError, check_positive
from oracle.dynamics import Array


@dataclass(frozen=True, eq=False)
class RbfNetwork:
    """Gaussian RBF layer with fixed centres (N, dim) and width sigma.

    centres: (N, dim) in the units of the (scaled) input y. sigma: width, in
    units of |y|^2. input_scale: None (literal paper: y used as is) or a
    positive vector (dim,) dividing y elementwise before the distance, so each
    input is measured in its own natural unit.
    """

    centres: Array
    sigma: float
    input_scale: Array | None = None

    def __post_init__(self) -> None:
        c = np.array(self.centres, dtype=float, copy=True)
        if c.ndim != 2 or c.shape[0] < 1 or c.shape[1] < 1:
            raise ConfigError(
                f"centres must be a 2-D array (N, dim) with N, dim >= 1, "
                f"got shape {c.shape}"
            )
        if not np.all(np.isfinite(c)):
            raise ConfigError("centres must contain only finite numbers, got non-finite")
        c.setflags(write=False)
        object.__setattr__(self, "centres", c)
        object.__setattr__(self, "sigma", check_positive("sigma", self.sigma))
        if self.input_scale is not None:
            object.__setattr__(
                self, "input_scale", check_scale(self.input_scale, c.shape[1])
            )

    @classmethod
    def random(
        cls,
        n_centres: int,
        dim: int,
        centre_range: float,
        sigma: float,
        rng: np.random.Generator | int,
        input_scale: ArrayLike | None = None,
    ) -> RbfNetwork:
        """Centres drawn uniformly in [-centre_range, centre_range]^dim.

        ``rng`` is a numpy Generator or an integer seed; no global state.
        """
        for name, v in (("n_centres", n_centres), ("dim", dim)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {v!r}")
        c = check_positive("centre_range", centre_range)
        gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
        centres = gen.uniform(-c, c, size=(n_centres, dim))
        scale = None if input_scale is None else np.asarray(input_scale, dtype=float)
        return cls(centres=centres, sigma=sigma, input_scale=scale)

    @property
    def n_centres(self) -> int:
        """Number of nodes N."""
        return int(self.centres.shape[0])

    @property
    def dim(self) -> int:
        """Input dimension (3n + s for y = [r, F, q, dq])."""
        return int(self.centres.shape[1])

    def activations(self, y: Array) -> Array:
        """zeta(y), shape (N,), each in [0, 1]; underflows to 0 far from all centres."""
        z = y if self.input_scale is None else y / self.input_scale
        d = self.centres - z
        return np.asarray(np.exp(-np.einsum("ij,ij->i", d, d) / self.sigma))

    @staticmethod
    def output(W: Array, zeta: Array) -> Array:
        """Network output ``W^T zeta``, shape (n,)."""
        return np.asarray(W.T @ zeta)

    @staticmethod
    def weight_rate(zeta: Array, r: Array, gamma_w: float) -> Array:
        """Update law (31): ``dW = -Gamma_W zeta r^T`` with Gamma_W = gamma_w I."""
        return np.asarray(np.multiply.outer(-gamma_w * zeta, r))


def check_scale(value: ArrayLike, dim: int) -> Array:
    """``input_scale`` as a read-only positive finite vector of length dim."""
    s = np.array(value, dtype=float, copy=True)
    if s.shape != (dim,) or not np.all(np.isfinite(s)) or not np.all(s > 0):
        raise ConfigError(
            f"input_scale must be None or {dim} finite numbers > 0, got {s.tolist()}"
        )
    s.setflags(write=False)
    return s
