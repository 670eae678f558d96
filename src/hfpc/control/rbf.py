"""The RBF network's fixed layer (24)-(25): centres, width and input scale.

zeta_i(y) = exp(-|y/scale - c_i|^2 / sigma), sigma dividing the squared
distance directly, as in (25) (it is not a standard deviation). The weights
W (N x n) are the controller's adaptive state (:mod:`hfpc.control.law`).
"""

from __future__ import annotations

import math
from typing import Final, NamedTuple

import numpy as np

from hfpc.control.command import Array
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
                     qc: Array | None = None, kc: float = 0.0) -> Array:
    """y = [r, F, q, dq] (len(times), 3n + 1), unscaled, of the nominal arm tracking the reference
    exactly at those times [s]: r = 0, F = F_s, the tip at x = (x1e + F_s / kappa, x2s) moving
    at v = (dF_s / kappa, dx2s). Only what the controller knows (its nominal arm and stiffness,
    its references) enters.

    Two joints: q by the arm's inverse kinematics, dq = H^-1 v. More: the law's own resolution
    of the redundancy, dq = H+ v + H- dq_s with dq_s = -kc (q - qc) (qc: the starting posture,
    kc = 0: hold), integrated by RK4 in steps of at most 1 ms from the posture at t = 0, with
    the tip's drift from x corrected at 100 1/s (it stays below 1e-9 m)."""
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
    zero = np.zeros(n)

    def task(t: float) -> tuple[Array, Array, float]:
        x1s, x2s, dx2s, _dd, Fs, dFs, _ddF = reference.values(t)
        return np.array([x1s + Fs / kappa, x2s]), np.array([dFs / kappa, dx2s]), Fs

    def rate(t: float, q: Array) -> Array:
        x_ref, v, _F = task(t)
        _M, _C, _G, x, H, _dH = arm.matrices(q, zero)
        Hp = np.linalg.pinv(H)
        dq_s = -kc * (q - qc) if qc is not None else zero
        return np.asarray(Hp @ (v + 100.0 * (x_ref - x)) + (np.eye(n) - Hp @ H) @ dq_s)

    x0, _v0, _F0 = task(0.0)
    q, t = arm.posture(float(x0[0]), float(x0[1])), 0.0
    order = np.argsort(times, kind="stable")
    for k in order.tolist():
        target = float(times[k])
        steps = max(1, int(math.ceil((target - t) / 1e-3 - 1e-9))) if target > t else 0
        h = (target - t) / steps if steps else 0.0
        for _ in range(steps):
            k1 = rate(t, q)
            k2 = rate(t + h / 2, q + h / 2 * k1)
            k3 = rate(t + h / 2, q + h / 2 * k2)
            k4 = rate(t + h, q + h * k3)
            q, t = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), t + h
        _x, _v, Fs = task(target)
        out[k, n] = Fs
        out[k, n + 1:2 * n + 1] = q
        out[k, 2 * n + 1:] = rate(target, q)
    return out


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
