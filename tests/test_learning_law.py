"""The learning law's modifications: the derived gains against their definitions, the
sampled-loop limit they keep a margin to, the stiffness estimate, the force observer under
noise, and the learning preset's targets as properties (MuJoCo, T_d and friction on)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from hfpc.control.controller import Controller
from hfpc.control.gains import reference_path
from hfpc.control.law import make_law
from hfpc.errors import ConfigError
from hfpc.model.arm import TwoLinkArm
from hfpc.model.plant import build_plant
from hfpc.presets import LEARNING, preset
from hfpc.scenario import Scenario
from hfpc.sim import record
from hfpc.sim.build import make_sim, nominal
from hfpc.sim.episode import run_episode
from oracle.rbf import RbfNetwork

LEARN = preset("learning")


def _law(**over: object):  # type: ignore[no-untyped-def]
    s = LEARN.with_overrides(dict(over))
    return s, make_law(s, nominal(s, build_plant(s)))


@pytest.mark.parametrize("dt", [0.0005, 0.001, 0.002])
def test_kd_is_kd_dt_of_the_sampled_limit_along_the_path(dt: float) -> None:
    s, law = _law(dt=dt)
    _t, y = reference_path(s, law.arm)
    lightest = min(
        float(np.linalg.eigvalsh(np.array([[e.m11, e.m12], [e.m12, e.m22]]))[0])
        for e in (law.arm.terms(q1, q2, 0.0, 0.0) for q1, q2 in y[:, 3:5].tolist())
    )
    assert law.gains.kd * dt / (2.0 * lightest) == pytest.approx(s.kd_dt, rel=1e-12)
    assert 0.5 < lightest < 1.0  # the arm's light direction, ~0.76 kg m^2 here


@pytest.mark.parametrize("over", [{}, {"n_centres": 20}, {"sigma": 0.2}, {"dt": 0.002}])
def test_gamma_w_is_gamma_w_dt_of_the_adaptation_limit(over: dict[str, float]) -> None:
    """g dt / K_d = gamma_w_dt with g = Gamma_W S, S the mean sum of zeta^2 along the path
    (the oracle's activations)."""
    s, law = _law(**over)
    _t, y = reference_path(s, law.arm)
    net = RbfNetwork(centres=law.rbf.centres, sigma=float(-1.0 / law.rbf.exponent_rows[0, -1]),
                     input_scale=np.array(law.rbf.scale))
    act = float(np.mean([np.sum(net.activations(row) ** 2) for row in y]))
    g = law.gains
    assert g.gamma_w * act * s.dt / g.kd == pytest.approx(s.gamma_w_dt, rel=1e-9)


def test_the_force_rows_lambda_follows_the_stiffness_and_is_capped() -> None:
    for kappa, want in ((1e3, 10.0), (1e4, 100.0), (7e4, 700.0), (2e5, 700.0)):
        s, law = _law(nominal_stiffness=kappa)
        assert law_command(s, law.arm)["lam_force"] == pytest.approx(want, rel=1e-12), kappa
        assert law.gains.lam == 100.0  # the position row keeps the paper's lambda


def law_command(s: Scenario, arm: TwoLinkArm) -> dict[str, Any]:
    """The internals of the compiled law's first command at t = 1 s, q = (0.3, 0.8), at rest,
    20 N read."""
    c = Controller(s, arm)
    c.command(1.0, np.array([0.3, 0.8]), np.zeros(2), 20.0)
    return c.internals()


def test_a_derived_gain_and_its_value_exclude_each_other() -> None:
    with pytest.raises(ConfigError, match=r"kd must be left at 200 when kd_dt > 0 derives it \(set kd_dt"):
        LEARN.with_overrides({"kd": 300})
    with pytest.raises(ConfigError, match="gamma_w must be left at 10 when gamma_w_dt > 0 derives it"):
        LEARN.with_overrides({"gamma_w": 1e4})
    assert LEARN.with_overrides({"kd_dt": 0, "kd": 300}).kd == 300.0
    with pytest.raises(ConfigError, match="gamma_w_dt derives Gamma_W from the activations along the "
                                          "reference path, .* it needs rbf_centres = reference or "
                                          "reference-random, got gamma_w_dt = 0.7 with rbf_centres = random"):
        _law(rbf_centres="random")
    # centres on the path whose activations underflow there: refused as the law is built
    with pytest.raises(ConfigError, match="gamma_w_dt needs RBF activations along the reference path, got "
                                          r"a mean sum of zeta\^2 of 0 \(rbf_centres = reference\)"):
        _law(sigma=1e-6, rbf_scale_force=1e-6)


def test_the_adaptation_loop_goes_unstable_past_its_sampled_limit() -> None:
    """Without the bound (model+nn), the loop of r and W^T zeta is stable for g dt < K_d:
    at 0.8 of that limit the force tracks, at 1.3 it does not (ideal plant, 3 s)."""
    base = LEARN.with_overrides({"plant": "ideal", "duration": 3.0, "controller": "model+nn"})
    inside = run_episode(base.with_overrides({"gamma_w_dt": 0.8}), record=False).metrics
    past = run_episode(base.with_overrides({"gamma_w_dt": 1.3}), record=False).metrics
    assert inside.force_rms_late < 0.05
    assert past.force_rms_late > 20 * inside.force_rms_late


@pytest.mark.parametrize("plant", ["ideal", "mujoco"])
def test_the_stiffness_estimate_finds_the_wall(plant: str) -> None:
    s = LEARN.with_overrides({"plant": plant, "wall_stiffness": 5e4, "duration": 1.0})
    sim = make_sim(s)
    buf, flags = record.empty(1000), np.zeros(1000)
    with sim.running():
        assert sim.steps(buf, flags, 1000) == 1000
    kappa = record.rows(buf)["kappa"]
    assert kappa[0] == 1e4  # the nominal stiffness until the first sample
    assert kappa[-1] == pytest.approx(5e4, rel=0.002 if plant == "ideal" else 0.01)


def test_with_noise_the_observer_keeps_the_weights_small() -> None:
    """1 N of sensor noise for 5 s (ideal plant): W^ integrates the noise in r unless the
    force observer filters it."""
    base = LEARN.with_overrides({"plant": "ideal", "duration": 5.0, "sensor_noise": 1.0})
    kept = run_episode(base, record=False).metrics
    bare = run_episode(base.with_overrides({"force_filter": 0.0, "w_leakage": 0.0}), record=False).metrics
    assert kept.w_norm < 150.0 and bare.w_norm > 8 * kept.w_norm
    assert kept.force_rms_late < 0.7 * bare.force_rms_late


def test_the_observer_adds_no_lag_where_the_wall_model_holds() -> None:
    """Noise-free, the observer's force follows the wall model: the late error is the same
    as with the raw reading, where a plain 10 ms low-pass would lag dF_s by 10 ms (0.1 N)."""
    base = LEARN.with_overrides({"plant": "ideal", "duration": 4.0})
    with_obs = run_episode(base, record=False).metrics.force_rms_late
    raw = run_episode(base.with_overrides({"force_filter": 0.0}), record=False).metrics.force_rms_late
    assert with_obs == pytest.approx(raw, rel=0.1)


# --- the learning preset's targets, as properties (MuJoCo, T_d = 80 N m at 2 rad/s, friction) --

@pytest.fixture(scope="module")
def learning_run() -> tuple[dict[str, np.ndarray], float]:
    s = LEARN.with_overrides({"duration": 5.0})
    r = run_episode(s, record=True)
    assert r.metrics.status == "completed"
    return r.series, r.metrics.force_rms_late


def test_learning_reaches_its_target_and_the_network_does_it(learning_run) -> None:  # type: ignore[no-untyped-def]
    series, late = learning_run
    assert late <= 0.05  # the paper point's target, over t = 2-5 s
    off = run_episode(LEARN.with_overrides({"duration": 5.0, "controller": "model+bound"}), record=False)
    assert off.metrics.force_rms_late >= 10 * late
    t, u, nn = series["t"], series["unknown_torque"], series["nn_out"]
    w = t >= 2.0
    share = 1.0 - math.sqrt(np.sum((nn[w] - u[w]) ** 2) / np.sum(u[w] ** 2))
    assert share > 0.8


def test_u_on_mujoco_is_the_friction_and_the_disturbance(learning_run) -> None:  # type: ignore[no-untyped-def]
    """With an exact nominal arm, u = F_e dq + T_d: 5.3 dq1 + 80 cos 2t, 2.4 dq2 + 80 sin 2t
    (the paper's signs: T_d on the left of (1), so the law must add it)."""
    series, _late = learning_run
    t, dq, u = series["t"], series["qd"], series["unknown_torque"]
    want = np.stack([5.3 * dq[:, 0] + 80.0 * np.cos(2.0 * t), 2.4 * dq[:, 1] + 80.0 * np.sin(2.0 * t)],
                    axis=1)
    np.testing.assert_allclose(u, want, rtol=0, atol=1e-9)


def test_the_learning_preset_is_the_documented_deviations() -> None:
    assert {k: getattr(LEARN, k) for k in LEARNING} == LEARNING
    assert LEARN.gamma_w == 10.0 and LEARN.kd == 200.0  # derived from gamma_w_dt and kd_dt instead



def test_every_deviation_has_its_reason() -> None:
    from hfpc.presets import REASONS

    assert list(REASONS) == list(LEARNING) and all(len(v) > 30 for v in REASONS.values())
