"""A planar arm's rigid-body terms, compiled: the one evaluation of each arm model of
:mod:`hfpc.model.arm` (its docstrings have the formulas).

``k`` is the arm's constants (:attr:`TwoLinkArm.consts` for two joints, :attr:`PlanarArm.consts`
for more); the terms are written into the caller's arrays, so one set of arrays serves every
step. :func:`arm_terms` is what the step calls: the paper's closed form for two joints, the
n-link recursion for more (the two agree to rounding on a two-link arm, tested; every
two-link result was computed with the closed form, which stays its arithmetic).
"""

from __future__ import annotations

import math
from typing import Final

import numpy as np

from hfpc.control.command import Array
from hfpc.jit import jit


@jit
def two_link_terms(k: Array, q: Array, dq: Array, M: Array, C: Array, G: Array, x: Array, H: Array,
                   dH: Array) -> None:
    """M (2, 2) [kg m^2], C (2, 2) [kg m^2/s] (C dq the Coriolis torque), G (2,) [N m], tip x (2,)
    [m], H = dx/dq (2, 2) [m/rad] and dH/dt (2, 2) [m/(rad s)] at q [rad], dq [rad/s]."""
    a, b, m11_0, m22, na, kg2, kg1, l1, nl1, lt, nlt, r1, x01, x02 = (
        k[0], k[1], k[2], k[3], k[4], k[5], k[6], k[7], k[8], k[9], k[10], k[11], k[12], k[13])
    q1, q2, dq1, dq2 = q[0], q[1], dq[0], dq[1]
    c1, s1 = math.cos(q1), math.sin(q1)
    c2, s2 = math.cos(q2), math.sin(q2)
    c12, s12 = math.cos(q1 + q2), math.sin(q1 + q2)
    ac2 = a * c2
    m12 = b + ac2
    M[0, 0], M[0, 1], M[1, 0], M[1, 1] = m11_0 + m12 + ac2 + r1, m12, m12, m22
    h = na * s2
    w = dq1 + dq2
    C[0, 0], C[0, 1], C[1, 0], C[1, 1] = h * dq2, h * w, -h * dq1, 0.0
    G[1] = kg2 * c12
    G[0] = kg1 * c1 + G[1]
    h12, h22 = nlt * s12, lt * c12
    nl1s1 = nl1 * s1
    h11, h21 = nl1s1 + h12, l1 * c1 + h22
    H[0, 0], H[0, 1], H[1, 0], H[1, 1] = h11, h12, h21, h22
    dh12, dh22 = -h22 * w, h12 * w
    dH[0, 0], dH[0, 1], dH[1, 0], dH[1, 1] = nl1 * c1 * dq1 + dh12, dh12, nl1s1 * dq1 + dh22, dh22
    x[0], x[1] = x01 + h21, x02 - h11


def terms_arrays(n: int = 2) -> tuple[Array, Array, Array, Array, Array, Array]:
    """Fresh (M, C, G, x, H, dH) arrays for an n-joint arm with a 2-D task."""
    return (np.zeros((n, n)), np.zeros((n, n)), np.zeros(n), np.zeros(2), np.zeros((2, n)),
            np.zeros((2, n)))  # fmt: skip


PLANAR_HEADER: Final = 4
"""PlanarArm constants before the links: n, g [m/s^2], x0 (x1, x2) [m]; then per link i:
m_i [kg], lc_i [m], l_i [m], a_i [kg m^2], r_i [kg m^2] (:attr:`PlanarArm.consts`)."""
PLANAR_LINK: Final = 5


@jit
def planar_terms(k: Array, q: Array, dq: Array, M: Array, C: Array, G: Array, x: Array, H: Array,
                 dH: Array) -> None:
    """M (n, n), C (n, n), G (n,), tip x (2,), H (2, n) and dH/dt (2, n) of the planar n-link arm
    of constants k (:class:`hfpc.model.arm.PlanarArm`) at q [rad], dq [rad/s].

    With theta_l = q_0 + ... + q_l, e_l = (cos theta_l, sin theta_l), e_l' = (-sin, cos) and
    omega_l = dq_0 + ... + dq_l, the centre of mass of link b has the Jacobian J_b[:, j] =
    sum_{l=j..b} lev_l e_l' (lev_l = l_l for l < b, lc_b for l = b) and dJ_b/dt[:, j] =
    -sum_{l=j..b} lev_l omega_l e_l. Then M = sum_b m_b J_b^T J_b + a_b w_b w_b^T + diag(r)
    (w_b[j] = 1 for j <= b), C = sum_b m_b J_b^T dJ_b/dt (dM/dt - 2 C skew: it is the
    Christoffel-symbol matrix of a planar chain, tested against it), G_j = g sum_b m_b J_b[1, j];
    the tip is link n's end (lev = l_l for every l)."""
    n = q.shape[0]
    g = k[1]
    tmp = np.empty(7 * n)
    cs, sn, om = tmp[0:n], tmp[n:2 * n], tmp[2 * n:3 * n]
    jx, jy, djx, djy = tmp[3 * n:4 * n], tmp[4 * n:5 * n], tmp[5 * n:6 * n], tmp[6 * n:7 * n]
    th = w = 0.0
    for i in range(n):
        th += q[i]
        w += dq[i]
        cs[i], sn[i], om[i] = math.cos(th), math.sin(th), w
    for i in range(n):
        G[i] = 0.0
        for j in range(n):
            M[i, j] = k[PLANAR_HEADER + PLANAR_LINK * i + 4] if i == j else 0.0
            C[i, j] = 0.0
    for b in range(n + 1):  # the links' centres of mass, then the tip (b = n)
        last = b if b < n else n - 1
        ax = ay = dax = day = 0.0
        for li in range(last, -1, -1):  # suffix sums: column j holds links j..last
            o = PLANAR_HEADER + PLANAR_LINK * li
            lev = k[o + 1] if (li == b) else k[o + 2]
            ax -= lev * sn[li]
            ay += lev * cs[li]
            dax -= lev * om[li] * cs[li]
            day -= lev * om[li] * sn[li]
            jx[li], jy[li], djx[li], djy[li] = ax, ay, dax, day
        if b == n:
            px, pz = k[2], k[3]
            for li in range(n):
                o = PLANAR_HEADER + PLANAR_LINK * li
                px += k[o + 2] * cs[li]
                pz += k[o + 2] * sn[li]
                H[0, li], H[1, li], dH[0, li], dH[1, li] = jx[li], jy[li], djx[li], djy[li]
            x[0], x[1] = px, pz
            break
        o = PLANAR_HEADER + PLANAR_LINK * b
        m, a = k[o], k[o + 3]
        for i in range(b + 1):
            G[i] += g * m * jy[i]
            for j in range(b + 1):
                M[i, j] += m * (jx[i] * jx[j] + jy[i] * jy[j]) + a
                C[i, j] += m * (jx[i] * djx[j] + jy[i] * djy[j])


@jit
def arm_terms(k: Array, q: Array, dq: Array, M: Array, C: Array, G: Array, x: Array, H: Array,
              dH: Array) -> None:
    """The terms of the arm of constants k at q [rad], dq [rad/s] (see the module docstring)."""
    if q.shape[0] == 2:
        two_link_terms(k, q, dq, M, C, G, x, H, dH)
    else:
        planar_terms(k, q, dq, M, C, G, x, H, dH)
