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

from hfpc.dynamics import Array
from hfpc.errors import ConfigError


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


def jacobian_projections(H: Array, dH: Array, mu: float = 0.0) -> JacobianProjections:
    """``H+``, ``H-``, ``d(H+)/dt`` and ``d(H-)/dt`` for H (m x n) and dH = dH/dt.

    H [m/rad], dH [m/(rad s)]; H+ [rad/m], d(H+) [rad/(m s)], H- [-],
    d(H-) [1/s]. ``mu`` >= 0 [m/rad] is the damping (0 = exact). Raises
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
    dHp = dH.T @ Ainv - Hp @ (dA @ Ainv)
    Hm = np.eye(n) - Hp @ H
    dHm = -(dHp @ H + Hp @ dH)
    return JacobianProjections(Hp, Hm, dHp, dHm)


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
