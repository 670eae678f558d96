"""Every controller runs the paper scenario; the Raibert-Craig baseline keeps contact and tracks."""

from __future__ import annotations

import inspect
import math

import numpy as np
import pytest

import hfpc.control.raibert_craig as rc_module
from hfpc.control.law import Diagnostics, Observation
from hfpc.control.raibert_craig import RaibertCraigController, RaibertCraigParams
from hfpc.errors import ConfigError
from hfpc.nominal import PinocchioArm
from hfpc.scenario import CONTROLLERS, PRESETS, Scenario
from hfpc.sim.episode import run_episode
from hfpc.sim.factory import make_controller, reference
from hfpc.sweep import controller_overrides


@pytest.mark.parametrize("label", [*CONTROLLERS, "improved"])
def test_each_controller_runs_the_paper_scenario(label: str) -> None:
    s = PRESETS["paper"].with_overrides({**controller_overrides(label), "duration": 1.0})
    m = run_episode(s, record=False).metrics
    assert m.status == "completed", m.reason
    assert m.steps == 1000
    for name in ("force_rms", "force_max", "x2_rms", "x2_max", "tau_peak", "beta_hat", "w_norm", "zeta_max"):
        assert math.isfinite(getattr(m, name)), name
    assert m.contact_fraction > 0.2


def test_raibert_craig_keeps_contact_and_tracks_x2() -> None:
    """Measured (3 s, MuJoCo, paper disturbance and friction): late force RMS 1.15 N, late
    x2 RMS 2.5e-3 m, contact 98.3 %; with the gains halved (kp_force = ki_force = 0) the tip
    bounces off the wall. Asserted with ~2x margin."""
    m = run_episode(Scenario(controller="raibert-craig", duration=3.0), record=False).metrics
    assert m.status == "completed"
    assert m.contact_fraction > 0.95
    assert m.force_rms_late < 2.5
    assert m.x2_rms_late < 5e-3
    weak = Scenario(
        controller="raibert-craig", duration=3.0, rc_kp_force=0.0, rc_ki_force=0.0, rc_kv_force=600.0
    )
    assert run_episode(weak, record=False).metrics.contact_fraction < 0.8  # the test can fail


@pytest.fixture(scope="module")
def rc() -> RaibertCraigController:
    c = make_controller(Scenario(controller="raibert-craig"))
    assert isinstance(c, RaibertCraigController)
    return c


def _obs(t: float = 0.5, force: float = 12.0) -> Observation:
    return Observation(t=t, q=np.array([0.4, -1.2]), dq=np.array([0.3, -0.2]), force=np.array([force]))


def test_torque_is_the_documented_law(rc: RaibertCraigController) -> None:
    p = rc.params
    rc.reset()
    obs = _obs()
    cmd = rc.command(obs)
    T = rc.dynamics.terms(obs.q, obs.dq)
    ref = rc.reference(obs.t)
    dx = T.H @ obs.dq
    f1 = ref.F_s[0] + p.kp_force * (ref.F_s[0] - 12.0) - p.kv_force * dx[0]
    f2 = p.kp_pos * (ref.x_s[1] - T.x[1]) + p.kd_pos * (ref.dx_s[1] - dx[1])
    assert cmd.tau == pytest.approx(T.H.T @ np.array([f1, f2]) + T.G, rel=1e-12)
    d = cmd.diagnostics
    assert isinstance(d, Diagnostics)
    assert d.tau_e + d.robust + d.h_hat == pytest.approx(cmd.tau, rel=1e-12)
    assert d.force_error[0] == pytest.approx(12.0 - ref.F_s[0])
    assert d.beta_hat == d.w_norm == d.zeta_max == 0.0
    assert not rc.W.any() and not rc.phi.any()


def test_command_is_pure_and_advance_integrates_once(rc: RaibertCraigController) -> None:
    rc.reset()
    obs = _obs()
    a, b = rc.command(obs), rc.command(obs)
    assert np.array_equal(a.tau, b.tau) and rc.integral == 0.0
    rc.advance(a, 0.001)
    e = float(a.diagnostics.force_error[0])
    assert rc.integral == pytest.approx(-0.001 * e)
    c = rc.command(obs)
    assert c.tau - a.tau == pytest.approx(rc.dynamics.terms(obs.q, obs.dq).H.T @ np.array(
        [rc.params.ki_force * rc.integral, 0.0]), rel=1e-9)
    for _ in range(3):  # anti-windup: |ki I| <= integral_limit (each step adds F_s * 1 s >> limit)
        rc.advance(rc.command(_obs(force=0.0)), 1.0)
    assert rc.params.ki_force * rc.integral == pytest.approx(rc.params.integral_limit)
    state = rc.state_dict()
    rc.reset()
    assert rc.integral == 0.0
    rc.load_state(state)
    assert rc.integral * rc.params.ki_force == pytest.approx(rc.params.integral_limit)
    rc.reset()


def test_bad_rc_params_and_setup() -> None:
    with pytest.raises(ConfigError, match=r"kv_force must be a finite number >= 0 \[N s/m\]"):
        RaibertCraigParams(kv_force=-1.0)
    with pytest.raises(ConfigError, match=r"kp_pos must be a finite number > 0 \[N/m\]"):
        RaibertCraigParams(kp_pos=0.0)
    c = RaibertCraigController(RaibertCraigParams(), PinocchioArm(), reference(Scenario()))
    with pytest.raises(ConfigError, match="force of shape"):
        c.command(Observation(t=0.0, q=np.zeros(2), dq=np.zeros(2), force=np.zeros(2)))
    with pytest.raises(ConfigError, match="integral must be one finite number"):
        c.load_state({"integral": [np.nan]})


def test_no_simulator_import_in_the_baseline() -> None:
    src = inspect.getsource(rc_module)
    assert "import mujoco" not in src and "from mujoco" not in src
