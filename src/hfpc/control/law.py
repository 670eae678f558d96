"""The paper's law (19)-(32) set up from a scenario: its gains, its RBF layer and its arrays.

The law itself is compiled (:mod:`hfpc.control.kernel`, where its sign conventions and
equations are written); this module builds what it reads: the constants of
:class:`Law` (gains, RBF layer, nominal arm, reference) and the controller's blocks of the
episode's buffer (:func:`law_blocks`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hfpc.control.command import Array
from hfpc.control.gains import Gains, gains_of, needs_path, redundancy_of, reference_path
from hfpc.control.rbf import RbfLayer, centre_spacing, inputs, random_centres, rbf_layer, reference_inputs
from hfpc.control.reference import PaperReference
from hfpc.model.arm import Arm
from hfpc.scenario import Scenario


class Law(NamedTuple):
    """Everything fixed over an episode: gains, RBF layer, nominal arm, reference."""

    gains: Gains
    rbf: RbfLayer
    arm: Arm
    reference: PaperReference


def rbf_input_scale(s: Scenario, n: int = 2) -> tuple[float, ...] | None:
    """Divisors of y = [r, F, q, dq] for n joints: rbf_scale_r, rbf_scale_force (0: |F_mean|,
    at least 1 N), rbf_scale_q, rbf_scale_dq; ``input_norm`` sets F's to |F_mean| (at least
    1 N). None (y unscaled, the paper) when every divisor is 1."""
    f_mean = max(abs(s.force_mean), 1.0)
    sf = f_mean if (s.input_norm or s.rbf_scale_force == 0.0) else s.rbf_scale_force
    scale = ((s.rbf_scale_r,) * n + (sf,) + (s.rbf_scale_q,) * n + (s.rbf_scale_dq,) * n)
    return None if all(v == 1.0 for v in scale) else scale


def rbf_of(s: Scenario, arm: Arm, path: tuple[Array, Array] | None = None) -> RbfLayer:
    """The RBF layer of scenario ``s``: its centres (in scaled y), width and input scale;
    ``path``: :func:`~hfpc.control.gains.reference_path` of ``s``, if already computed."""
    scale = rbf_input_scale(s, arm.n)
    if s.rbf_centres == "random":
        centres = random_centres(s.n_centres, s.centre_range, s.seed, arm.n)
    else:
        ref, div = PaperReference.of(s), np.asarray(scale if scale is not None else (1.0,) * inputs(arm.n))
        # the scaled reference on a fine time grid, and its arc length
        fine, y = path if path is not None else reference_path(s, arm)
        y = y / div
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(y, axis=0), axis=1))])
        if s.rbf_centres == "reference":  # equally spaced along the arc
            at = np.linspace(0.0, arc[-1], s.n_centres)
        else:  # reference-random: seeded uniform along the arc
            at = np.sort(np.random.default_rng(s.seed).uniform(0.0, arc[-1], s.n_centres))
        times = np.interp(at, arc, fine)
        centres = reference_inputs(times, ref, arm, s.nominal_stiffness, redundancy_of(s, arm)) / div
    sigma = (s.rbf_width * centre_spacing(centres)) ** 2
    if not sigma > 0.0:  # rbf_width = 0 (use sigma), or centres that coincide
        sigma = s.sigma
    return rbf_layer(centres, sigma, scale)


def make_law(s: Scenario, arm: Arm) -> Law:
    """The law of scenario ``s`` (a controller of kind LAW) on the nominal ``arm``."""
    path = reference_path(s, arm) if needs_path(s) else None
    rbf = rbf_of(s, arm, path)
    return Law(gains_of(s, arm, rbf, path[1] if path is not None else None), rbf, arm, PaperReference.of(s))


def law_blocks(s: Scenario, arm: Arm) -> dict[str, Array]:
    """The controller's blocks of the episode buffer (:mod:`hfpc.sim.blob`) for scenario ``s``
    on the nominal ``arm``: gains, reference, arm constants, RBF rows and [c_max, underflow
    gap^2, input divisors], the adaptive state (W^ = 0, phi^ = 0) and its scratch."""
    from hfpc.control.kernel import SCRATCH_EXTRA, initial_state

    law = make_law(s, arm)
    rbf = law.rbf
    scale = rbf.scale if rbf.scale is not None else (1.0,) * inputs(arm.n)
    n_centres = rbf.exponent_rows.shape[0]
    return {
        "g": np.array(law.gains, dtype=float), "ref": reference_block(s, arm),
        "arm": law.arm.consts, "rbf": np.array(rbf.exponent_rows),
        "info": np.array((rbf.c_max, rbf.underflow_gap_sq, *scale)),
        "S": initial_state(law.gains.nominal_stiffness),
        "W": np.zeros((n_centres, arm.n)), "Z": np.zeros(n_centres + SCRATCH_EXTRA),
        "Zs": np.zeros(n_centres + SCRATCH_EXTRA),
    }  # fmt: skip


def reference_block(s: Scenario, arm: Arm) -> Array:
    """The compiled law's reference block: the references' constants
    (:class:`~hfpc.control.reference.PaperReference`), then the centring posture q_c [rad]."""
    return np.concatenate([np.array(PaperReference.of(s), dtype=float), redundancy_of(s, arm)[1]])
