"""Scenario overrides reach the plant and the controller (and only the one they belong to),
and every scenario parameter is bounded."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from helpers import X1E, press
from hfpc.cli import build_parser
from hfpc.cli.common import scenario_from_args
from hfpc.control.kernel import G_EPS, G_GPHI, G_KAPPA, G_KD, G_LAM, G_LEAK
from hfpc.control.kernel import reference as compiled_reference
from hfpc.control.raibert_craig import RcGains
from hfpc.control.table import CONTROLLERS, LAW, RAIBERT_CRAIG
from hfpc.errors import ConfigError
from hfpc.model.arm_kernel import terms_arrays, two_link_terms
from hfpc.model.contact import solref_solimp
from hfpc.model.files import SCENE3
from hfpc.model.plant import build_plant
from hfpc.presets import LEARNING, PRESETS, REDUNDANT, REDUNDANT_REASONS, load_toml, preset
from hfpc.scenario import FIELDS, PARAMS, Scenario
from hfpc.sim.blob import Blob
from hfpc.sim.build import initial_q, make_sim
from hfpc.sim.mujoco_plant import MujocoSim
from hfpc.sim.stepper import P_KIND, disturbance


def _paper_controller(s: Scenario) -> Blob:
    """The blocks of the episode's controller (the paper law's gains, RBF layer, reference,
    nominal arm), as make_sim builds them."""
    assert CONTROLLERS[s.controller].kind == LAW
    return make_sim(s).blob


def _mass_matrix(c: Blob, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """M^ of the controller's nominal arm (the constants its compiled law reads)."""
    M, C, G, x, H, dH = terms_arrays()
    two_link_terms(c["arm"], q, dq, M, C, G, x, H, dH)
    return M


@pytest.mark.parametrize("kappa", [5e3, 2e4])
def test_wall_stiffness_override_changes_the_plant_slope(kappa: float) -> None:
    s = Scenario().with_overrides({"wall_stiffness": kappa})
    plant = build_plant(s)
    pen, sensed = np.array([press(plant, f, 0.0, 1.5) for f in (10.0, 30.0)]).T
    slope = (sensed[1] - sensed[0]) / (pen[1] - pen[0])
    assert slope == pytest.approx(kappa, rel=0.02)
    # the controller's belief is a separate field and is untouched
    assert _paper_controller(s)["g"][G_KAPPA] == pytest.approx(1e4)


def test_mass_scale_changes_the_nominal_model_not_the_plant() -> None:
    base, light = Scenario(), Scenario().with_overrides({"mass_scale": "0.8"})
    q, dq = np.array([0.3, -1.1]), np.array([0.2, -0.4])
    M0 = _mass_matrix(_paper_controller(base), q, dq)
    M1 = _mass_matrix(_paper_controller(light), q, dq)
    assert M1 == pytest.approx(0.8 * M0, rel=1e-12)
    full = []
    for s in (base, light):
        plant = build_plant(s)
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
    assert isinstance(sim, MujocoSim)
    m = sim.plant.model
    assert m.body_mass.sum() == pytest.approx(15.61 + 11.36 + 1.5)
    assert list(m.dof_damping) == pytest.approx([1.0, 0.5])
    assert m.opt.timestep == pytest.approx(0.0005)
    # the wall damping is in the contact pair's solref (direct format: -stiffness, -damping)
    solref = solref_solimp(1e4, 30.0, sim.plant.inv_weight)[0]
    assert list(m.pair_solref[sim.plant.pair]) == pytest.approx(solref, rel=1e-12)
    assert -m.pair_solref[sim.plant.pair][1] / ((1 - 1e-4) * sim.plant.inv_weight) == pytest.approx(30.0)
    t = Scenario().with_overrides({"disturbance": 10.0, "disturbance_freq": 3.0, "sensor_bias": 0.5})
    sim = make_sim(t)
    assert isinstance(sim, MujocoSim)
    at = [[disturbance(sim.blob["P"], t, j) for j in range(3)] for t in (0.0, np.pi / 6)]
    assert at[0] == pytest.approx([10.0, 0.0, 10.0])  # a third joint gets the first's cos
    assert at[1] == pytest.approx([0.0, 10.0, 0.0], abs=1e-12)  # 3 rad/s
    assert sim.errors(1).tolist() == pytest.approx([0.5])


def test_sensor_noise_is_seeded() -> None:
    draws = []
    for seed in (3, 3, 4):
        sim = make_sim(Scenario(sensor_noise=2.0, seed=seed))
        assert isinstance(sim, MujocoSim)
        draws.append(sim.errors(5).tolist())
    assert draws[0] == draws[1] and draws[0] != draws[2]
    assert 0.2 < float(np.std(draws[0] + draws[2])) < 6.0


def test_controller_side_overrides_reach_the_controller() -> None:
    s = Scenario().with_overrides(
        {"input_norm": "true", "boundary_layer": 0.05, "phi_leakage": 0.1, "lam": 150, "kd": 300,
         "gamma_phi": 40, "nominal_stiffness": 2e4}
    )
    c = _paper_controller(s)
    scale = c["info"][2:]  # the RBF input's divisors: y = [r, F, q, dq]
    assert scale[2] == pytest.approx(20.0) and np.array_equal(np.delete(scale, 2), np.ones(6))
    np.testing.assert_array_equal(_paper_controller(Scenario())["info"][2:], 1.0)  # the paper: unscaled
    g = c["g"]
    assert g[G_EPS] == 0.05 and g[G_LEAK] == 0.1
    assert (g[G_LAM], g[G_KD], g[G_GPHI]) == (150.0, 300.0, 40.0)
    assert g[G_KAPPA] == 2e4
    rs = Scenario(controller="raibert-craig", rc_kp_pos=5e4, rc_ki_force=10.0)
    rc = make_sim(rs).blob
    assert rc["P"][P_KIND] == CONTROLLERS[rs.controller].kind == RAIBERT_CRAIG  # the step runs the baseline
    gains = RcGains(*rc["g"].tolist())
    assert (gains.kp_pos, gains.ki_force) == (5e4, 10.0)


def test_reference_and_initial_state_overrides() -> None:
    s = Scenario().with_overrides({"force_mean": 15, "force_amp": 0.2, "x2_final": 0.3, "x2_start": 0.1})
    c = _paper_controller(s)
    _x1s, _x2s, _dx2s, _ddx2s, F_s, _dF_s, _ddF_s = compiled_reference(c["ref"], np.pi / 2)
    assert F_s == pytest.approx(15 * (1 - 0.2))
    assert compiled_reference(c["ref"], 1e3)[1] == pytest.approx(0.3)  # x2s
    plant = build_plant(s)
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
    s = scenario_from_args(args, "paper")
    assert (s.input_norm, s.boundary_layer, s.controller, s.rc_kd_pos) == (True, 0.02, "raibert-craig", 900.0)
    f = tmp_path / "s.toml"
    f.write_text('preset = "learning"\ninput_norm = false\nphi_leakage = 0.5\n')
    t = load_toml(f, preset("paper"))
    assert t.name == "learning" and t.input_norm is False and t.phi_leakage == 0.5
    assert t.gamma_w_dt == LEARNING["gamma_w_dt"] and t.sigma == LEARNING["sigma"]
    f.write_text("input_norm = 2\n")
    with pytest.raises(ConfigError, match="input_norm must be true or false"):
        load_toml(f, preset("paper"))
    f.write_text("rc_gain = 2\n")
    with pytest.raises(ConfigError, match="unknown scenario parameter 'rc_gain'"):
        load_toml(f, preset("paper"))


def test_learning_preset_is_paper_plus_its_deviations() -> None:
    learning, paper = PRESETS["learning"], PRESETS["paper"]
    assert learning.controller == "paper" and learning.name == "learning"
    differing = {k for k, v in learning.to_dict().items() if v != paper.to_dict()[k]}
    assert differing == set(LEARNING) | {"name"}
    assert set(PRESETS) == {"paper", "learning", "redundant"}  # improved is retired


def test_redundant_preset_is_learning_plus_its_deviations_on_the_three_link_arm() -> None:
    redundant, learning = PRESETS["redundant"], PRESETS["learning"]
    differing = {k for k, v in redundant.to_dict().items() if v != learning.to_dict()[k]}
    assert differing == set(REDUNDANT) | {"name"} and set(REDUNDANT) == set(REDUNDANT_REASONS)
    assert Path(redundant.model) == SCENE3 and redundant.redundancy == "hold"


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


# -- every float parameter is bounded ------------------------------------------------------

FLOATS = [name for name, f in FIELDS.items() if f.type == "float"]

DECOUPLE: dict[str, dict[str, float]] = {
    # omega dt <= 0.5 caps a wall stiffness at 0.25 * 11.36 kg / dt^2 = 2.84e6 N/m at dt = 1 ms,
    # below the 1e7 N/m bound: at dt = 0.1 ms that cap is 2.84e8 N/m
    "wall_stiffness": {"dt": 1e-4},
    "stiffness_step": {"dt": 1e-4},
    # a window's end must be >= its start
    "dropout_start": {"dropout_end": 1e6},
    "retract_start": {"retract_end": 1e6},
    # a spike needs spike_period >= dt
    "spike_amplitude": {"spike_period": 1.0},
    # a verdict's failed threshold must be >= its degraded one
    "verdict_force_degraded": {"verdict_force_failed": 100.0},
    "verdict_force_failed": {"verdict_force_degraded": 5e-324},
    "verdict_chatter_degraded": {"verdict_chatter_failed": 10.0},
    "verdict_chatter_failed": {"verdict_chatter_degraded": 5e-324},
    "verdict_null_degraded": {"verdict_null_failed": 1e3},
    "verdict_null_failed": {"verdict_null_degraded": 5e-324},
    # gamma_w_dt derives Gamma_W from activations on the reference path
    "gamma_w_dt": {"rbf_centres": "reference"},
}
"""Fields whose bound meets a cross-field check at the paper's values, and the other
fields' values that keep that check out of the way."""

SKIPPED: dict[tuple[str, str], str] = {
    # the value just above 0 s is shorter than the paper's dt (duration >= dt)
    ("duration", "lo"): "duration >= dt",
    # the reachable workspace |(wall_x, x2)| <= 0.864 m (checked for x2_start, x2_final and
    # x2s(0) = 0) is stricter than each field's +-1 m bound, whatever the other fields are
    ("wall_x", "lo"): "workspace", ("wall_x", "hi"): "workspace",
    ("x2_final", "lo"): "workspace", ("x2_final", "hi"): "workspace",
    ("x2_start", "lo"): "workspace", ("x2_start", "hi"): "workspace",
}
"""Bounds whose acceptance is not checked here, with the cross-field check that refuses the
bound itself. Their refusal just outside is checked: the bounds are checked first."""


def test_every_float_parameter_has_both_bounds() -> None:
    assert FLOATS and all(PARAMS[n].lo is not None and PARAMS[n].hi is not None for n in FLOATS)
    assert {n for n, _ in SKIPPED} <= set(FLOATS) and set(DECOUPLE) <= set(FLOATS)


def _refused(name: str, value: float) -> None:
    base = preset("paper").with_overrides(DECOUPLE.get(name, {}))
    for v in (value, repr(value)):  # typed (TOML, API) and text (CLI flag, --grid)
        with pytest.raises(ConfigError) as info:
            base.with_overrides({name: v})
        text = str(info.value)
        assert "\n" not in text and text.startswith(f"{name} must be a finite number"), text


def _accepted(name: str, value: float) -> None:
    base = preset("paper").with_overrides(DECOUPLE.get(name, {}))
    for v in (value, repr(value)):
        assert getattr(base.with_overrides({name: v}), name) == value


@pytest.mark.parametrize("name", FLOATS)
def test_bounds_refuse_just_outside_and_accept_the_bound(name: str) -> None:
    """lo (exclusive with gt) and hi: a value one ulp outside (the bound itself for an
    exclusive lo) is refused with one line naming the field; the bound itself (one ulp
    inside for an exclusive lo) is accepted, except where SKIPPED says why not."""
    p = PARAMS[name]
    assert p.lo is not None and p.hi is not None
    _refused(name, p.lo if p.gt else math.nextafter(p.lo, -math.inf))
    _refused(name, math.nextafter(p.hi, math.inf))
    if (name, "lo") not in SKIPPED:
        _accepted(name, math.nextafter(p.lo, math.inf) if p.gt else p.lo)
    if (name, "hi") not in SKIPPED:
        _accepted(name, p.hi)
