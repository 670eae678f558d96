"""Scenario overrides reach the plant and the controller (and only the one they belong to)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from helpers import X1E, press
from hfpc.cli import build_parser, scenario_from_args
from hfpc.errors import ConfigError
from hfpc.plant import build_plant
from hfpc.scenario import IMPROVED, PRESETS, Scenario, load_toml
from hfpc.sim.factory import initial_q, make_controller, make_sim, plant_params


@pytest.mark.parametrize("kappa", [5e3, 2e4])
def test_wall_stiffness_override_changes_the_plant_slope(kappa: float) -> None:
    s = Scenario().with_overrides({"wall_stiffness": kappa})
    plant = build_plant(plant_params(s))
    pen, sensed = np.array([press(plant, f, 0.0, 1.5) for f in (10.0, 30.0)]).T
    slope = (sensed[1] - sensed[0]) / (pen[1] - pen[0])
    assert slope == pytest.approx(kappa, rel=0.02)
    # the controller's belief is a separate field and is untouched
    assert make_controller(s).P[0, 0] == pytest.approx(1e4)


def test_mass_scale_changes_the_nominal_model_not_the_plant() -> None:
    base, light = Scenario(), Scenario().with_overrides({"mass_scale": "0.8"})
    q, dq = np.array([0.3, -1.1]), np.array([0.2, -0.4])
    M0 = make_controller(base).dynamics.terms(q, dq).M
    M1 = make_controller(light).dynamics.terms(q, dq).M
    assert M1 == pytest.approx(0.8 * M0, rel=1e-12)
    full = []
    for s in (base, light):
        plant = build_plant(plant_params(s))
        d = mujoco.MjData(plant.model)
        d.qpos[:] = q
        mujoco.mj_forward(plant.model, d)
        M = np.zeros((2, 2))
        mujoco.mj_fullM(plant.model, d, M)
        full.append(M)
    assert full[1] == pytest.approx(full[0], rel=1e-12)
    assert full[0] == pytest.approx(M0, rel=1e-9)  # exact nominal model = plant


def test_plant_side_overrides_reach_the_plant() -> None:
    s = Scenario().with_overrides(
        {"payload": 1.5, "friction1": 1.0, "friction2": 0.5, "wall_damping": 30.0, "dt": 0.0005}
    )
    sim = make_sim(s)
    m = sim.plant.model  # type: ignore[attr-defined]
    assert m.body_mass.sum() == pytest.approx(15.61 + 11.36 + 1.5)
    assert list(m.dof_damping) == pytest.approx([1.0, 0.5])
    assert m.opt.timestep == pytest.approx(0.0005)
    assert sim.plant.params.contact.damping == pytest.approx(30.0)  # type: ignore[attr-defined]
    t = Scenario().with_overrides({"disturbance": 10.0, "disturbance_freq": 3.0, "sensor_bias": 0.5})
    sim = make_sim(t)
    assert sim.disturbance(0.0) == pytest.approx((10.0, 0.0))  # type: ignore[attr-defined]
    assert sim.sensor.error() == pytest.approx(0.5)  # type: ignore[attr-defined]


def test_sensor_noise_is_seeded() -> None:
    draws = []
    for seed in (3, 3, 4):
        sensor = make_sim(Scenario(sensor_noise=2.0, seed=seed)).sensor  # type: ignore[attr-defined]
        draws.append([sensor.error() for _ in range(5)])
    assert draws[0] == draws[1] and draws[0] != draws[2]
    assert 0.2 < float(np.std(draws[0] + draws[2])) < 6.0


def test_controller_side_overrides_reach_the_controller() -> None:
    s = Scenario().with_overrides(
        {"input_norm": "true", "boundary_layer": 0.05, "phi_leakage": 0.1, "lam": 150, "kd": 300,
         "gamma_phi": 40, "nominal_stiffness": 2e4}
    )
    c = make_controller(s)
    assert c.network.input_scale is not None  # type: ignore[union-attr]
    assert c.network.input_scale[2] == pytest.approx(20.0)  # type: ignore[union-attr]
    assert c.bound.boundary_layer == 0.05 and c.bound.leakage == 0.1  # type: ignore[union-attr]
    assert (c.params.lam, c.params.kd, c.params.gamma_phi) == (150.0, 300.0, 40.0)
    assert c.P[0, 0] == 2e4  # type: ignore[union-attr]
    rc = make_controller(Scenario(controller="raibert-craig", rc_kp_pos=5e4, rc_ki_force=10.0))
    assert (rc.params.kp_pos, rc.params.ki_force) == (5e4, 10.0)  # type: ignore[union-attr]


def test_reference_and_initial_state_overrides() -> None:
    s = Scenario().with_overrides({"force_mean": 15, "force_amp": 0.2, "x2_final": 0.3, "x2_start": 0.1})
    ref = make_controller(s).reference(np.pi / 2)
    assert ref.F_s[0] == pytest.approx(15 * (1 - 0.2))
    assert make_controller(s).reference(1e3).x_s[1] == pytest.approx(0.3)
    plant = build_plant(plant_params(s))
    q0 = initial_q(s, plant)
    d = mujoco.MjData(plant.model)
    d.qpos[:] = q0
    mujoco.mj_forward(plant.model, d)
    assert d.site_xpos[plant.tip_site][[0, 2]] == pytest.approx([X1E, 0.1], abs=1e-6)


def test_new_fields_from_cli_flags_and_toml(tmp_path: Path) -> None:
    args = build_parser().parse_args(
        ["run", "paper", "--input-norm", "yes", "--boundary-layer", "0.02", "--controller", "raibert-craig",
         "--rc-kd-pos", "900"]
    )
    s = scenario_from_args(args)
    assert (s.input_norm, s.boundary_layer, s.controller, s.rc_kd_pos) == (True, 0.02, "raibert-craig", 900.0)
    f = tmp_path / "s.toml"
    f.write_text('preset = "improved"\ninput_norm = false\nphi_leakage = 0.5\n')
    t = load_toml(f)
    assert t.name == "improved" and t.input_norm is False and t.phi_leakage == 0.5
    assert t.gamma_phi == IMPROVED["gamma_phi"]
    f.write_text("input_norm = 2\n")
    with pytest.raises(ConfigError, match="input_norm must be true or false"):
        load_toml(f)
    f.write_text("rc_gain = 2\n")
    with pytest.raises(ConfigError, match="unknown scenario parameter 'rc_gain'"):
        load_toml(f)


def test_improved_preset_is_paper_plus_its_deviations() -> None:
    imp, paper = PRESETS["improved"], PRESETS["paper"]
    assert imp.controller == "paper" and imp.name == "improved"
    differing = {k for k, v in imp.to_dict().items() if v != paper.to_dict()[k]}
    assert differing == set(IMPROVED) | {"name"}


@pytest.mark.parametrize(
    ("over", "msg"),
    [
        ({"boundary_layer": -1}, "boundary_layer must be a finite number >= 0"),
        ({"rc_kp_pos": 0}, "rc_kp_pos must be a finite number > 0"),
        ({"rc_kv_force": -3}, "rc_kv_force must be a finite number >= 0"),
        ({"input_norm": "maybe"}, "input_norm must be true or false"),
        ({"controller": "pid"}, "controller must be one of"),
    ],
)
def test_bad_new_fields(over: dict[str, object], msg: str) -> None:
    with pytest.raises(ConfigError, match=msg) as info:
        Scenario().with_overrides(over)
    assert "\n" not in str(info.value)
