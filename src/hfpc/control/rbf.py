"""The RBF network's fixed layer (24)-(25): centres, width and input scale.

zeta_i(y) = exp(-|y/scale - c_i|^2 / sigma), sigma dividing the squared
distance directly, as in (25) (it is not a standard deviation). The weights
W (N x n) are the controller's adaptive state (:mod:`hfpc.control.law`).
"""

from __future__ import annotations

import math
import pickle
from collections.abc import Callable
from typing import Final, NamedTuple

import numpy as np

from hfpc.control.command import Array
from hfpc.control.redundancy import HOLD, redundancy_reference
from hfpc.control.reference import PaperReference
from hfpc.model.arm import Arm, TwoLinkArm

INPUTS: Final = 7
"""Entries of y = [r (2), F (1), q (2), dq (2)] on the paper's arm: 3n + s for n = 2, s = 1
(:func:`inputs` for n joints)."""


def inputs(n: int) -> int:
    """Entries of y = [r (n), F, q (n), dq (n)] for n joints: 3n + 1."""
    return 3 * n + 1

UNDERFLOW_EXPONENT: Final = 760.0
"""If every squared distance / sigma exceeds this, every zeta_i = exp(-that) is exactly
0.0 in IEEE double (exp underflows below about -745.13); the margin covers rounding."""


class RbfLayer(NamedTuple):
    """What the law needs of the layer.

    exponent_rows (N, len(y) + 2): [2 c_i, -|c_i|^2, -1] / sigma, so that
    -|y - c_i|^2 / sigma = rows @ [y, 1, |y|^2] (one product for all N);
    c_max: the largest |c_i|; underflow_gap_sq: UNDERFLOW_EXPONENT sigma, the
    squared distance past which every zeta_i is 0; scale: divisors of y, or None.
    """

    exponent_rows: Array
    c_max: float
    underflow_gap_sq: float
    scale: tuple[float, ...] | None
    centres: Array


def random_centres(n_centres: int, centre_range: float, seed: int, n: int = 2) -> Array:
    """N centres drawn uniformly in [-centre_range, centre_range]^(3n + 1) from
    ``default_rng(seed)`` (n joints)."""
    return np.random.default_rng(seed).uniform(-centre_range, centre_range, size=(n_centres, inputs(n)))


def reference_inputs(times: Array, reference: PaperReference, arm: Arm, kappa: float,
                     redundancy: tuple[int, Array, float] | None = None) -> Array:
    """y = [r, F, q, dq] (len(times), 3n + 1), unscaled, of the nominal arm tracking the reference
    exactly at those times [s]: r = 0, F = F_s, the tip at x = (x1e + F_s / kappa, x2s) moving
    at v = (dF_s / kappa, dx2s). Only what the controller knows (its nominal arm and stiffness,
    its references) enters.

    Two joints: q by the arm's inverse kinematics, dq = H^-1 v. More: the law's own resolution
    of the redundancy, dq = H+ v + H- dq_s with the compiled law's dq_s (``redundancy``: its
    kind, posture q_c [rad] and gain [1/s]; None: dq_s = 0), integrated by RK4 on a grid of
    at most REFERENCE_STEP from the starting posture at t = 0 (the tip's drift from x
    corrected at 100 1/s), q between grid points by cubic Hermite interpolation; the path is
    kept for the next call with the same inputs (:data:`_PATHS`)."""
    times = np.asarray(times, dtype=float)
    out = np.zeros((len(times), inputs(arm.n)))
    if isinstance(arm, TwoLinkArm):
        for k, t in enumerate(times.tolist()):
            x1s, x2s, dx2s, _dd, Fs, dFs, _ddF = reference.values(t)
            q1, q2 = arm.inverse_kinematics(x1s + Fs / kappa, x2s)
            e = arm.terms(q1, q2, 0.0, 0.0)
            det = e.h11 * e.h22 - e.h12 * e.h21
            v1, v2 = dFs / kappa, dx2s
            dq1, dq2 = (e.h22 * v1 - e.h12 * v2) / det, (e.h11 * v2 - e.h21 * v1) / det
            out[k] = (0.0, 0.0, Fs, q1, q2, dq1, dq2)
        return out
    n = arm.n
    end = float(times.max()) if len(times) else 0.0
    grid, qs, dq_grid = _redundant_path(arm, reference, kappa, redundancy, end)
    rate = _resolved_rate(arm, reference, kappa, redundancy)
    steps = len(grid) - 1
    for k, t in enumerate(times.tolist()):
        i = min(max(int(np.searchsorted(grid, t, side="right")) - 1, 0), steps - 1)
        h = float(grid[i + 1] - grid[i])
        s_ = (t - float(grid[i])) / h
        h00, h10, h01, h11 = (2 * s_**3 - 3 * s_**2 + 1, s_**3 - 2 * s_**2 + s_, -2 * s_**3 + 3 * s_**2,
                              s_**3 - s_**2)  # fmt: skip
        qk = h00 * qs[i] + h10 * h * dq_grid[i] + h01 * qs[i + 1] + h11 * h * dq_grid[i + 1]
        out[k, n] = reference.values(t)[4]
        out[k, n + 1:2 * n + 1] = qk
        out[k, 2 * n + 1:] = rate(t, qk)
    return out


def _resolved_rate(arm: Arm, reference: PaperReference, kappa: float,
                   redundancy: tuple[int, Array, float] | None) -> Callable[[float, Array], Array]:
    """dq(t, q) = H+ (v + 100 (x_ref - x)) + H- dq_s(q) [rad/s] of the nominal arm tracking the
    reference (see :func:`reference_inputs`)."""
    n = arm.n
    kind, qc, kc = redundancy if redundancy is not None else (HOLD, np.zeros(n), 0.0)
    zero, dqs, ddqs = np.zeros(n), np.zeros(n), np.zeros(n)

    def rate(t: float, q: Array) -> Array:
        x1s, x2s, dx2s, _dd, Fs, dFs, _ddF = reference.values(t)
        _M, _C, _G, x, H, _dH = arm.matrices(q, zero)
        Hp = np.linalg.solve(H @ H.T, H).T
        redundancy_reference(float(kind), kc, q, zero, qc, dqs, ddqs)
        drift = np.array([x1s + Fs / kappa, x2s]) - x
        return np.asarray(Hp @ (np.array([dFs / kappa, dx2s]) + 100.0 * drift) + dqs - Hp @ (H @ dqs))

    return rate


_PATHS: dict[bytes, tuple[Array, Array, Array]] = {}
"""The redundant reference paths integrated so far, by their inputs (a law is built from one
path twice: its gains and its centres)."""


def _redundant_path(arm: Arm, reference: PaperReference, kappa: float,
                    redundancy: tuple[int, Array, float] | None, end: float) -> tuple[Array, Array, Array]:
    """(grid [s], q (len, n) [rad], dq (len, n) [rad/s]) of :func:`_resolved_rate` integrated by
    RK4 from the starting posture over [0, end rounded up to a whole second]."""
    span = max(1.0, float(math.ceil(end - 1e-9)))
    kc = redundancy[2] if redundancy is not None else 0.0
    key = pickle.dumps((arm, tuple(reference), kappa, None if redundancy is None else
                        (redundancy[0], tuple(np.asarray(redundancy[1]).tolist()), redundancy[2]), span))
    if key in _PATHS:
        return _PATHS[key]
    rate = _resolved_rate(arm, reference, kappa, redundancy)
    steps = int(math.ceil(span / min(REFERENCE_STEP, 1.0 / (100.0 + kc)) - 1e-9))
    grid = np.linspace(0.0, span, steps + 1)
    x1s0, x2s0, _d, _dd, Fs0, _dF, _ddF = reference.values(0.0)
    qs, dq_grid = np.zeros((steps + 1, arm.n)), np.zeros((steps + 1, arm.n))
    q = arm.posture(x1s0 + Fs0 / kappa, x2s0)
    for i, t in enumerate(grid.tolist()):
        qs[i], dq_grid[i] = q, rate(t, q)
        if i == steps:
            break
        h = float(grid[i + 1] - t)
        k1 = dq_grid[i]
        k2 = rate(t + h / 2, q + h / 2 * k1)
        k3 = rate(t + h / 2, q + h / 2 * k2)
        k4 = rate(t + h, q + h * k3)
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    if len(_PATHS) >= 16:
        _PATHS.clear()
    _PATHS[key] = (grid, qs, dq_grid)
    return _PATHS[key]


REFERENCE_STEP: Final = 0.01
"""The redundant reference path's RK4 step [s] (the references' time constants are 1 s)."""


def centre_spacing(centres: Array) -> float:
    """The median distance between consecutive centres (rows), the spacing along the
    curve they were placed on; 1 for fewer than 2 (no spacing to measure)."""
    if centres.shape[0] < 2:
        return 1.0
    return float(np.median(np.linalg.norm(np.diff(centres, axis=0), axis=1)))


def rbf_layer(centres: Array, sigma: float, scale: tuple[float, ...] | None) -> RbfLayer:
    """The layer of these centres (N, len(y)), width sigma and input divisors."""
    c_sq = np.einsum("ij,ij->i", centres, centres)
    rows = np.hstack([2.0 * centres, -c_sq[:, None], -np.ones((centres.shape[0], 1))]) / sigma
    rows.setflags(write=False)
    return RbfLayer(rows, float(np.sqrt(np.max(c_sq))), UNDERFLOW_EXPONENT * sigma, scale, centres)


def activations(y: Array, rbf: RbfLayer) -> Array:
    """zeta (k, N) of the inputs y (k, len(y)), unscaled: the layer over a path or a log at once
    (the episode's step evaluates it in :func:`hfpc.control.kernel.rbf_activations`)."""
    y = y / np.asarray(rbf.scale if rbf.scale is not None else (1.0,) * y.shape[1])
    ext = np.hstack([y, np.ones((len(y), 1)), np.einsum("ij,ij->i", y, y)[:, None]])
    return np.exp(ext @ rbf.exponent_rows.T)
