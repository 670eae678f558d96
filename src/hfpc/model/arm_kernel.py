"""The planar two-link arm's rigid-body terms, compiled: the one evaluation of
:class:`hfpc.model.arm.TwoLinkArm`'s closed form (its docstring has the formulas).

``k`` is the arm's constant products (:attr:`TwoLinkArm.consts`); the terms are
written into the caller's arrays, so one set of arrays serves every step.
"""

from __future__ import annotations

import math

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
