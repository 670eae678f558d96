"""Pseudo-inverses and null-space projectors of the task decomposition (7)-(12).

For a force-selection matrix P (s x m, full row rank) and a task Jacobian
H (m x n, full row rank), with s <= m <= n:

- ``P+ = P^T (P P^T)^-1`` (m x s) and ``P- = I_m - P+ P`` (m x m);
- ``H+ = H^T (H H^T)^-1`` (n x m) and ``H- = I_n - H+ H`` (n x n);
- their time derivatives along a motion with known ``dH = dH/dt``:
  ``d(H+) = dH^T A^-1 - H^T A^-1 (dH H^T + H dH^T) A^-1`` with ``A = H H^T``,
  and ``d(H-) = -(d(H+) H + H+ dH)``.

A damped variant replaces ``A`` by ``H H^T + mu^2 I`` (mu [m/rad] constant):
``H+`` is then no longer an exact right inverse near a singularity, but stays
bounded; ``H- = I - H+ H`` and both derivative formulas stay exact derivatives
of the damped expressions. ``mu = 0`` gives the exact pseudo-inverse.

Nothing here is specific to 2 x 2 shapes.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hfpc.errors import ConfigError
from oracle.dynamics import Array


class ForceProjections(NamedTuple):
    """``P+`` (m, s) and ``P-`` (m, m) of a constant force-selection matrix P."""

    P_pinv: Array
    P_null: Array


class JacobianProjections(NamedTuple):
    """``H+`` (n, m), ``H-`` (n, n) and their time derivatives (same shapes)."""

    H_pinv: Array
    H_null: Array
    dH_pinv: Array
    dH_null: Array


def check_full_row_rank(name: str, A: object, rows: int | None = None,
                        cols: int | None = None) -> Array:
    """Return ``A`` as a read-only float array (r x c) with r <= c and rank r.

    ``rows`` / ``cols`` fix the expected shape when given. Raises ConfigError
    otherwise, naming ``name``.
    """
    a = np.array(A, dtype=float, copy=True)
    if a.ndim != 2 or a.shape[0] < 1 or a.shape[0] > a.shape[1]:
        raise ConfigError(
            f"{name} must be a 2-D array of shape (r, c) with 1 <= r <= c, "
            f"got shape {a.shape}"
        )
    if (rows is not None and a.shape[0] != rows) or (
        cols is not None and a.shape[1] != cols
    ):
        want = f"({'r' if rows is None else rows}, {'c' if cols is None else cols})"
        raise ConfigError(f"{name} must have shape {want}, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} must contain only finite numbers, got {a.tolist()}")
    if np.linalg.matrix_rank(a) < a.shape[0]:
        raise ConfigError(
            f"{name} must have full row rank {a.shape[0]}, got rank "
            f"{np.linalg.matrix_rank(a)} for {a.tolist()}"
        )
    a.setflags(write=False)
    return a


def pinv_rows(A: Array, mu: float = 0.0) -> Array:
    """Right pseudo-inverse ``A^T (A A^T + mu^2 I)^-1`` of a full-row-rank A."""
    gram = A @ A.T
    if mu != 0.0:
        gram = gram + (mu * mu) * np.eye(gram.shape[0])
    # gram is symmetric, so (gram^-1 A)^T = A^T gram^-1.
    return np.asarray(np.linalg.solve(gram, A).T, dtype=float)


def force_projections(P: Array) -> ForceProjections:
    """``P+`` and ``P-`` of P (s x m, full row rank), as read-only arrays."""
    P = np.asarray(P, dtype=float)
    Pp = pinv_rows(P)
    Pm = np.eye(P.shape[1]) - Pp @ P
    Pp.setflags(write=False)
    Pm.setflags(write=False)
    return ForceProjections(Pp, Pm)


def jacobian_projections(
    H: Array, dH: Array, mu: float = 0.0, dmu2: float = 0.0
) -> JacobianProjections:
    """``H+``, ``H-``, ``d(H+)/dt`` and ``d(H-)/dt`` for H (m x n) and dH = dH/dt.

    H [m/rad], dH [m/(rad s)]; H+ [rad/m], d(H+) [rad/(m s)], H- [-],
    d(H-) [1/s]. ``mu`` >= 0 [m/rad] is the damping (0 = exact); ``dmu2`` =
    d(mu^2)/dt [m^2/(rad^2 s)] when the damping varies along the motion (0 for a
    constant mu), so the derivatives stay exact. Raises
    numpy.linalg.LinAlgError if ``H H^T + mu^2 I`` is exactly singular.
    """
    m, n = H.shape
    A = H @ H.T
    if mu != 0.0:
        A = A + (mu * mu) * np.eye(m)
    Ainv = np.linalg.inv(A)
    Hp = H.T @ Ainv
    dA = dH @ H.T
    dA = dA + dA.T  # dH H^T + H dH^T
    if dmu2 != 0.0:
        dA = dA + dmu2 * np.eye(m)
    dHp = dH.T @ Ainv - Hp @ (dA @ Ainv)
    Hm = np.eye(n) - Hp @ H
    dHm = -(dHp @ H + Hp @ dH)
    return JacobianProjections(Hp, Hm, dHp, dHm)


def singular_damping(
    H: Array, dH: Array, sigma: float, threshold: float, mu0: float = 0.0
) -> tuple[float, float]:
    """Damping (mu [m/rad], d(mu^2)/dt) of the damped least-squares inverse near a singularity.

    Nakamura-Hanafusa style: exact (mu = mu0, the constant damping) while
    sigma = sigma_min(H) >= threshold [m/rad]; below it
    ``mu^2 = mu0^2 + threshold^2 (1 - (sigma / threshold)^2)^2``, growing from 0 at
    the threshold (continuous with zero slope there) to ``threshold`` at sigma = 0.
    The gain of H+ along the weakest direction, sigma / (sigma^2 + mu^2), is then at
    most about 1.07 / threshold [rad/m] instead of 1 / sigma. d(mu^2)/dt uses
    d(sigma)/dt = u^T dH v of the smallest singular triplet (u, v). threshold = 0: off.
    """
    if not sigma < threshold:
        return mu0, 0.0
    x = sigma / threshold
    w = 1.0 - x * x
    mu = float(np.sqrt(mu0 * mu0 + (threshold * w) ** 2))
    U, _s, Vt = np.linalg.svd(H)
    k = H.shape[0] - 1
    dsigma = float(U[:, k] @ dH @ Vt[k])
    # d/dt [threshold^2 w^2] = 2 threshold^2 w dw, dw = -2 x dx, dx = dsigma / threshold
    dmu2 = -4.0 * w * sigma * dsigma
    return mu, dmu2


def sigma_min(H: Array) -> float:
    """Smallest singular value of H (m x n, m <= n) [units of H].

    Zero at a kinematic singularity; the runner can warn when it gets small
    relative to the link lengths.
    """
    s = np.linalg.svd(np.asarray(H, dtype=float), compute_uv=False)
    return float(s[-1]) if s.size else 0.0


def sigma_min_from_gram(gram: Array) -> float:
    """Smallest singular value of H given its Gram matrix ``H H^T`` (undamped)."""
    lam = float(np.linalg.eigvalsh(gram)[0])
    return float(np.sqrt(lam)) if lam > 0.0 else 0.0
