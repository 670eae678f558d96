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
from hfpc.control.gains import Gains, gains_of, needs_path, reference_path
from hfpc.control.rbf import INPUTS, RbfLayer, centre_spacing, random_centres, rbf_layer, reference_inputs
from hfpc.control.reference import PaperReference
from hfpc.model.arm import TwoLinkArm
from hfpc.scenario import Scenario


class Law(NamedTuple):
    """Everything fixed over an episode: gains, RBF layer, nominal arm, reference."""

    gains: Gains
    rbf: RbfLayer
    arm: TwoLinkArm
    reference: PaperReference


def rbf_input_scale(s: Scenario) -> tuple[float, ...] | None:
    """Divisors of y = [r, F, q, dq]: rbf_scale_r, rbf_scale_force (0: |F_mean|, at least
    1 N), rbf_scale_q, rbf_scale_dq; ``input_norm`` sets F's to |F_mean| (at least 1 N).
    None (y unscaled, the paper) when every divisor is 1."""
    f_mean = max(abs(s.force_mean), 1.0)
    sf = f_mean if (s.input_norm or s.rbf_scale_force == 0.0) else s.rbf_scale_force
    scale = (s.rbf_scale_r, s.rbf_scale_r, sf, s.rbf_scale_q, s.rbf_scale_q, s.rbf_scale_dq, s.rbf_scale_dq)
    return None if all(v == 1.0 for v in scale) else scale


def rbf_of(s: Scenario, arm: TwoLinkArm, path: tuple[Array, Array] | None = None) -> RbfLayer:
    """The RBF layer of scenario ``s``: its centres (in scaled y), width and input scale;
    ``path``: :func:`~hfpc.control.gains.reference_path` of ``s``, if already computed."""
    scale = rbf_input_scale(s)
    if s.rbf_centres == "random":
        centres = random_centres(s.n_centres, s.centre_range, s.seed)
    else:
        ref, div = PaperReference.of(s), np.asarray(scale if scale is not None else (1.0,) * INPUTS)
        # the scaled reference on a fine time grid, and its arc length
        fine, y = path if path is not None else reference_path(s, arm)
        y = y / div
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(y, axis=0), axis=1))])
        if s.rbf_centres == "reference":  # equally spaced along the arc
            at = np.linspace(0.0, arc[-1], s.n_centres)
        else:  # reference-random: seeded uniform along the arc
            at = np.sort(np.random.default_rng(s.seed).uniform(0.0, arc[-1], s.n_centres))
        times = np.interp(at, arc, fine)
        centres = reference_inputs(times, ref, arm, s.nominal_stiffness) / div
    sigma = (s.rbf_width * centre_spacing(centres)) ** 2
    if not sigma > 0.0:  # rbf_width = 0 (use sigma), or centres that coincide
        sigma = s.sigma
    return rbf_layer(centres, sigma, scale)


def make_law(s: Scenario, arm: TwoLinkArm) -> Law:
    """The law of scenario ``s`` (a controller of kind LAW) on the nominal ``arm``."""
    path = reference_path(s, arm) if needs_path(s) else None
    rbf = rbf_of(s, arm, path)
    return Law(gains_of(s, arm, rbf, path[1] if path is not None else None), rbf, arm, PaperReference.of(s))


def law_blocks(s: Scenario, arm: TwoLinkArm) -> dict[str, Array]:
    """The controller's blocks of the episode buffer (:mod:`hfpc.sim.blob`) for scenario ``s``
    on the nominal ``arm``: gains, reference, arm constants, RBF rows and [c_max, underflow
    gap^2, input divisors], the adaptive state (W^ = 0, phi^ = 0) and its scratch."""
    from hfpc.control.kernel import SCRATCH_EXTRA, initial_state

    law = make_law(s, arm)
    rbf = law.rbf
    scale = rbf.scale if rbf.scale is not None else (1.0,) * INPUTS
    n_centres = rbf.exponent_rows.shape[0]
    return {
        "g": np.array(law.gains, dtype=float), "ref": np.array(law.reference, dtype=float),
        "arm": law.arm.consts, "rbf": np.array(rbf.exponent_rows),
        "info": np.array((rbf.c_max, rbf.underflow_gap_sq, *scale)),
        "S": initial_state(law.gains.nominal_stiffness),
        "W": np.zeros((n_centres, 2)), "Z": np.zeros(n_centres + SCRATCH_EXTRA),
        "Zs": np.zeros(n_centres + SCRATCH_EXTRA),
    }  # fmt: skip
