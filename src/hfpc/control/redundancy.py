"""The redundant velocity reference dq_s of (19), compiled: what the law asks of the self-motion.

``hold``: dq_s = 0. ``centre``: dq_s = -k_c (q - q_c), the descent of |q - q_c|^2 / 2 about
the starting posture q_c. ``orient``: dq_s = -k_c 1^T (q - q_c) 1, the descent of
(1^T (q - q_c))^2 / 2 (the planar last link's angle held at its start). Each with its exact
derivative ddq_s along the motion, which ddq_r needs. The law (:mod:`hfpc.control.kernel`)
and the redundant reference path of the RBF centres (:mod:`hfpc.control.rbf`) evaluate it.
"""

from __future__ import annotations

from hfpc.control.command import Array
from hfpc.jit import jit

HOLD, CENTRE, ORIENT = 0, 1, 2
"""The kinds, in the order of :data:`hfpc.scenario.REDUNDANCY` (the gains' ``redundancy``)."""


@jit
def redundancy_reference(kind: float, kc: float, q: Array, dq: Array, qc: Array, dqs: Array,
                         ddqs: Array) -> tuple[float, float]:
    """dq_s [rad/s] and ddq_s [rad/s^2] of the redundancy reference ``kind`` (HOLD, CENTRE,
    ORIENT; gain kc [1/s], starting posture qc [rad]; the module docstring) into dqs, ddqs at
    q [rad], dq [rad/s]; returns (|q - qc|^2 / 2 [rad^2], 1^T (q - qc) [rad])."""
    n = q.shape[0]
    post = tilt = dtilt = 0.0
    for j in range(n):
        e = q[j] - qc[j]
        post += e * e
        tilt += e
        dtilt += dq[j]
    for j in range(n):
        if kind == CENTRE:
            dqs[j], ddqs[j] = -kc * (q[j] - qc[j]), -kc * dq[j]
        elif kind == ORIENT:
            dqs[j], ddqs[j] = -kc * tilt, -kc * dtilt
        else:
            dqs[j], ddqs[j] = 0.0, 0.0
    return 0.5 * post, tilt
