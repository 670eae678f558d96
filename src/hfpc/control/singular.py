"""The damped least-squares inverse of H near a singularity, and the errors it gives.

Below ``threshold`` = singular_sigma [m/rad] on sigma = sigma_min(H), H+ is
``H^T (H H^T + mu^2 I)^-1`` with (Nakamura-Hanafusa style)
``mu^2 = threshold^2 (1 - (sigma / threshold)^2)^2``: 0 at the threshold
(continuous with zero slope there), ``threshold`` at sigma = 0. The gain of
H+ along the weakest direction, sigma / (sigma^2 + mu^2), is then at most
about 1.07 / threshold [rad/m] instead of 1 / sigma. H+ is then no longer an
exact inverse, so ``H- = I - H+ H`` is not zero. The time derivatives are
exact derivatives of the damped expressions:

    d(H+) = dH^T A^-1 - H+ (dH H^T + H dH^T + d(mu^2) I) A^-1,  A = H H^T + mu^2 I
    d(H-) = -(d(H+) H + H+ dH)

with d(mu^2)/dt from d(sigma)/dt = u^T dH v of the smallest singular triplet.
Rare (the paper's task never comes near it), so plain numpy.
"""

from __future__ import annotations

import numpy as np

Pair = tuple[float, float]
Mat = tuple[Pair, Pair]


def damping(H: np.ndarray, dH: np.ndarray, sigma: float, threshold: float) -> tuple[float, float]:
    """(mu [m/rad], d(mu^2)/dt [m^2/(rad^2 s)]) for sigma = sigma_min(H) < threshold."""
    x = sigma / threshold
    w = 1.0 - x * x
    mu = float(np.sqrt((threshold * w) ** 2))
    U, _s, Vt = np.linalg.svd(H)
    k = H.shape[0] - 1
    dsigma = float(U[:, k] @ dH @ Vt[k])
    # d/dt [threshold^2 w^2] = 2 threshold^2 w dw, dw = -2 x dx, dx = dsigma / threshold
    return mu, -4.0 * w * sigma * dsigma


def damped_errors(H_: Mat, dH_: Mat, sigma: float, threshold: float, u: Pair, e: Pair, du: Pair,
                  dq: Pair) -> tuple[float, float, float, float, float, float, float]:
    """(dq_r1, dq_r2, r1, r2, ddq_r1, ddq_r2, mu) with the damped H+.

    u = P+ v_f + P- v_x, e = P+ (dF - v_f) + P- (dx - v_x), du = du/dt (task
    space), dq the joint rates: dq_r = H+ u, r = H+ e + H- dq, ddq_r = d(H+) u + H+ du.
    """
    H, dH = np.array(H_), np.array(dH_)
    mu, dmu2 = damping(H, dH, sigma, threshold)
    eye = np.eye(2)
    Ainv = np.linalg.inv(H @ H.T + (mu * mu) * eye)
    Hp = H.T @ Ainv
    dA = dH @ H.T
    dHp = dH.T @ Ainv - Hp @ ((dA + dA.T + dmu2 * eye) @ Ainv)
    Hm = eye - Hp @ H
    uu = np.array(u)
    dq_r = Hp @ uu
    r = Hp @ np.array(e) + Hm @ np.array(dq)
    ddq_r = dHp @ uu + Hp @ np.array(du)
    return (float(dq_r[0]), float(dq_r[1]), float(r[0]), float(r[1]),
            float(ddq_r[0]), float(ddq_r[1]), mu)  # fmt: skip
