"""The law a scenario builds: the RBF layer's input divisors, where the reference centres go
(span, spread along the path, unscaled case), the width rbf_width gives; and the law at a
singular H with the damped inverse off."""

from __future__ import annotations

import numpy as np
import pytest

from helpers import PAPER_ARM
from hfpc.control.controller import Controller
from hfpc.control.kernel import S_PHI, S_WSQ
from hfpc.control.law import make_law, rbf_input_scale, rbf_of
from hfpc.control.rbf import UNDERFLOW_EXPONENT, RbfLayer, reference_inputs
from hfpc.control.reference import PaperReference
from hfpc.presets import preset
from hfpc.scenario import Scenario


def _paper(**over: object) -> Scenario:
    return preset("paper").with_overrides(dict(over))


def _path(s: Scenario, span: float, points: int = 2001) -> np.ndarray:
    """The reference path in y over [0, span] s, unscaled."""
    times = np.linspace(0.0, span, points)
    return reference_inputs(times, PaperReference.of(s), PAPER_ARM, s.nominal_stiffness)


def _sigma(layer: RbfLayer) -> float:
    """The layer's width (stored as UNDERFLOW_EXPONENT sigma: equal to sigma to rounding)."""
    return layer.underflow_gap_sq / UNDERFLOW_EXPONENT


def test_input_divisors() -> None:
    assert rbf_input_scale(_paper()) is None  # the paper: y unscaled
    assert rbf_input_scale(_paper(rbf_scale_r=1.0, rbf_scale_q=1.0)) is None
    assert rbf_input_scale(_paper(input_norm=True)) == (1.0, 1.0, 20.0, 1.0, 1.0, 1.0, 1.0)
    assert rbf_input_scale(_paper(input_norm=True, force_mean=-30.0)) == (1, 1, 30, 1, 1, 1, 1)
    assert rbf_input_scale(_paper(rbf_scale_force=0.0, force_mean=25.0)) == (1, 1, 25, 1, 1, 1, 1)
    # |F_mean| below 1 N divides by 1 N, so y is left as it is
    assert rbf_input_scale(_paper(input_norm=True, force_mean=0.5)) is None
    assert rbf_input_scale(_paper(rbf_scale_q=2.0, rbf_scale_dq=4.0, rbf_scale_r=0.5)) == (
        0.5, 0.5, 1.0, 2.0, 2.0, 4.0, 4.0)


def test_unscaled_reference_centres_span_the_unscaled_path() -> None:
    s = _paper(rbf_centres="reference", duration=3.0)
    layer = rbf_of(s, PAPER_ARM)
    assert layer.scale is None and layer.centres.shape == (s.n_centres, 7) == (10, 7)
    path = _path(s, 3.0)
    np.testing.assert_allclose(layer.centres[0], path[0], atol=1e-9)
    np.testing.assert_allclose(layer.centres[-1], path[-1], atol=1e-9)


def test_rbf_span_sets_the_last_centre() -> None:
    """A span (even below 1 s) ends the centres at the reference at that time; 0 means the
    episode's duration."""
    for span, end in ((0.5, 0.5), (2.0, 2.0), (0.0, 3.0)):
        s = _paper(rbf_centres="reference", duration=3.0, rbf_span=span)
        np.testing.assert_allclose(rbf_of(s, PAPER_ARM).centres[-1], _path(s, end)[-1], atol=1e-9)


def test_reference_random_centres_spread_over_the_whole_path() -> None:
    """1,000 seeded uniform draws along the arc: sorted along the path, from its start to its
    end."""
    s = _paper(rbf_centres="reference-random", duration=3.0, n_centres=1000)
    c = rbf_of(s, PAPER_ARM).centres
    path = _path(s, 3.0)
    nearest = np.argmin(np.linalg.norm(c[:, None, :] - path[None, :, :], axis=2), axis=1)
    assert np.all(np.diff(nearest) >= 0)
    assert nearest[0] < 0.01 * len(path) and nearest[-1] > 0.99 * len(path)


def test_reference_random_centres_are_the_seeded_fractions_of_the_arc() -> None:
    """What "N seeded uniform random points along the arc" means, so that a seed gives the same
    centres: centre k sits at arc length L u_k, u = sorted(default_rng(seed).random(N)), L the
    path's whole length. Each centre's arc position is found on a 0.2 ms grid of the path."""
    s = _paper(rbf_centres="reference-random", duration=3.0, n_centres=50, seed=3)
    c = rbf_of(s, PAPER_ARM).centres
    path = _path(s, 3.0, points=15001)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
    nearest = np.argmin(np.linalg.norm(c[:, None, :] - path[None, :, :], axis=2), axis=1)
    u = np.sort(np.random.default_rng(3).random(50))
    assert np.abs(arc[nearest] / arc[-1] - u).max() < 1e-3


def test_width_from_the_centre_spacing() -> None:
    """sigma = (rbf_width d)^2 with d the median distance of consecutive centres; 0 keeps
    sigma, and so do centres that all coincide (a reference that does not move)."""
    for width in (0.2, 1.0, 1.5):  # sigma below and above 1 (d is about 2)
        layer = rbf_of(_paper(rbf_centres="reference", duration=3.0, rbf_width=width), PAPER_ARM)
        d = np.median(np.linalg.norm(np.diff(layer.centres, axis=0), axis=1))
        assert (width * d) ** 2 != 0.2
        assert _sigma(layer) == pytest.approx((width * d) ** 2, rel=1e-12)
    plain = rbf_of(_paper(rbf_centres="reference", duration=3.0), PAPER_ARM)
    assert _sigma(plain) == pytest.approx(0.2, rel=1e-12)
    still = _paper(rbf_centres="reference", duration=3.0, rbf_width=2.0, force_amp=0.0, x2_final=0.0)
    layer = rbf_of(still, PAPER_ARM)
    assert np.ptp(layer.centres, axis=0).max() == 0.0
    assert _sigma(layer) == pytest.approx(still.sigma, rel=1e-12)


def test_a_singular_h_without_the_damped_inverse_is_an_error() -> None:
    """singular_sigma = 0 turns the damped inverse off; at q2 = 0 (arm straight) H has no
    inverse and the law says so, naming q, instead of dividing by zero."""
    c = Controller(_paper(singular_sigma=0.0), PAPER_ARM)
    row = c.command(0.1, np.array([0.3, 0.2]), np.zeros(2), 20.0)  # a regular q: a command
    assert np.isfinite(row["tau"]).all() and row["damping"] == 0.0
    with pytest.raises(ValueError, match=r"^H is singular at q = \(0.3, 0.0\)$"):
        c.command(0.1, np.array([0.3, 0.0]), np.zeros(2), 20.0)


def test_the_robust_term_is_zero_at_r_zero_without_a_boundary_layer() -> None:
    """-beta r / |r| has no value at r = 0; the law gives 0 there (and no division by zero),
    whatever beta^ is. The reference stands still (F_s = 20 N, x2s = 0) and the arm is at
    rest on it with the measured force equal to F_s, so r = 0 exactly."""
    s = _paper(x2_final=0.0, force_amp=0.0)
    assert s.boundary_layer == 0.0
    c = Controller(s, PAPER_ARM)
    c.blob["S"][S_PHI:S_PHI + 4] = (1.0, 2.0, 3.0, 4.0)
    row = c.command(1.0, np.array([-0.3, 0.6]), np.zeros(2), 20.0)  # q1 = -q2 / 2: x2 = 0
    assert (*row["r"], row["beta_hat"]) == (0.0, 0.0, 8.0)
    assert tuple(row["robust"]) == (0.0, 0.0) and np.isfinite(row["tau"]).all()


def test_activations_that_all_underflow_are_reported_as_none() -> None:
    """y inside the centres' ball (so the law must compute every zeta_i) but farther than
    sqrt(underflow_gap_sq) from each centre: every zeta_i is exactly 0, and the command says
    so as the documented None, with zeta_max = 0 and no network torque."""
    s = _paper(centre_range=20.0)
    law = make_law(s, PAPER_ARM)
    c = Controller(s, PAPER_ARM)
    c.blob["W"][:] = 1.0
    c.blob["S"][S_WSQ] = float(np.vdot(c.blob["W"], c.blob["W"]))
    x1s, x2s, *_ = law.reference.values(0.5)
    q1, q2 = PAPER_ARM.inverse_kinematics(x1s + 0.002, x2s)
    row = c.command(0.5, np.array([q1, q2]), np.zeros(2), 20.0)
    y = np.array([*row["r"], 20.0, q1, q2, 0.0, 0.0])
    reach = np.sqrt(law.rbf.underflow_gap_sq)
    assert np.linalg.norm(y) - law.rbf.c_max < 0.0  # no shortcut: y is not past every centre
    assert np.linalg.norm(law.rbf.centres - y, axis=1).min() > reach
    assert c.internals()["zeta"] is None and row["zeta_max"] == 0.0 and tuple(row["nn_out"]) == (0.0, 0.0)
