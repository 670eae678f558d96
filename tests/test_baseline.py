"""Every controller runs the paper scenario; the Raibert-Craig baseline keeps contact and tracks."""

from __future__ import annotations

import inspect
import math

import pytest

import hfpc.control.raibert_craig as rc_module
from hfpc.control.command import Command
from hfpc.control.raibert_craig import RaibertCraigController, RcGains, rc_command
from hfpc.control.reference import PaperReference
from hfpc.errors import ConfigError
from hfpc.model.arm import TwoLinkArm
from hfpc.model.plant import Plant
from hfpc.presets import PRESETS
from hfpc.scenario import CONTROLLERS, Scenario
from hfpc.sim.build import make_controller
from hfpc.sim.episode import run_episode

LABELS = [*(("paper", c) for c in CONTROLLERS), ("learning", "paper")]


@pytest.mark.parametrize(("name", "controller"), LABELS, ids=[f"{p}-{c}" for p, c in LABELS])
def test_each_controller_runs_the_paper_scenario(name: str, controller: str) -> None:
    s = PRESETS[name].with_overrides({"controller": controller, "duration": 1.0})
    m = run_episode(s, record=False).metrics
    assert m.status == "completed", m.reason
    assert m.steps == 1000
    for field in ("force_rms", "force_max", "x2_rms", "x2_max", "tau_peak", "beta_hat", "w_norm", "zeta_max"):
        assert math.isfinite(getattr(m, field)), field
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


@pytest.fixture
def rc(plant: Plant) -> RaibertCraigController:
    c = make_controller(Scenario(controller="raibert-craig"), plant)
    assert isinstance(c, RaibertCraigController)
    return c


Q1, Q2, DQ1, DQ2 = 0.4, -1.2, 0.3, -0.2


def _cmd(rc: RaibertCraigController, t: float = 0.5, force: float = 12.0) -> Command:
    return rc.command(t, Q1, Q2, DQ1, DQ2, force)


def test_torque_is_the_documented_law(rc: RaibertCraigController) -> None:
    g = rc.gains
    cmd = _cmd(rc)
    e = rc.arm.terms(Q1, Q2, DQ1, DQ2)
    ref = rc.reference(0.5)
    dx1 = e.h11 * DQ1 + e.h12 * DQ2
    dx2 = e.h21 * DQ1 + e.h22 * DQ2
    f1 = ref.F_s + g.kp_force * (ref.F_s - 12.0) - g.kv_force * dx1
    f2 = g.kp_pos * (ref.x2s - e.x2) + g.kd_pos * (ref.dx2s - dx2)
    tau = (e.h11 * f1 + e.h21 * f2 + e.g1, e.h12 * f1 + e.h22 * f2 + e.g2)  # H^T [f1, f2] + G
    assert (cmd.tau1, cmd.tau2) == pytest.approx(tau, rel=1e-12)
    for i in "12":
        parts = getattr(cmd, "tau_e" + i) + getattr(cmd, "robust" + i) + getattr(cmd, "h_hat" + i)
        assert parts == pytest.approx(getattr(cmd, "tau" + i), rel=1e-12)
    assert cmd.force_error == pytest.approx(12.0 - ref.F_s)
    assert cmd.beta_hat == cmd.w_norm == cmd.zeta_max == 0.0
    assert cmd.dphi == (0.0, 0.0, 0.0, 0.0) and cmd.zeta is None
    assert cmd == rc_command(g, rc.arm, rc.reference, 0.0, 0.5, Q1, Q2, DQ1, DQ2, 12.0)


def test_command_is_pure_and_advance_integrates_once(rc: RaibertCraigController) -> None:
    a, b = _cmd(rc), _cmd(rc)
    assert (a.tau1, a.tau2) == (b.tau1, b.tau2) and rc.integral == 0.0
    rc.advance(a, 0.001)
    assert rc.integral == pytest.approx(-0.001 * a.force_error)
    c = _cmd(rc)
    e = rc.arm.terms(Q1, Q2, DQ1, DQ2)
    extra = rc.gains.ki_force * rc.integral  # H^T [ki I, 0]
    assert (c.tau1 - a.tau1, c.tau2 - a.tau2) == pytest.approx((e.h11 * extra, e.h12 * extra), rel=1e-9)
    for _ in range(3):  # anti-windup: |ki I| <= integral_limit (each step adds F_s * 1 s >> limit)
        rc.advance(_cmd(rc, force=0.0), 1.0)
    assert rc.gains.ki_force * rc.integral == pytest.approx(rc.gains.integral_limit)
    saved = rc.integral
    rc.reset()
    assert rc.integral == 0.0
    rc.integral = saved  # the state is the one float
    assert rc.integral * rc.gains.ki_force == pytest.approx(rc.gains.integral_limit)


def test_bad_rc_params_and_setup(nominal: TwoLinkArm) -> None:
    with pytest.raises(ConfigError, match=r"^rc_kv_force must be a finite number >= 0 .*\[N s/m\]"):
        Scenario(rc_kv_force=-1.0)
    with pytest.raises(ConfigError, match=r"^rc_kp_pos must be a finite number > 0 .*\[N/m\]"):
        Scenario(rc_kp_pos=0.0)
    # ki_force = 0: no integral action, the clamp keeps the integral at 0
    s = Scenario(controller="raibert-craig", rc_ki_force=0.0)
    c = RaibertCraigController(RcGains.of(s), nominal, PaperReference.of(s))
    c.advance(c.command(0.0, Q1, Q2, DQ1, DQ2, 0.0), 0.001)
    assert c.integral == 0.0


def test_no_simulator_import_in_the_baseline() -> None:
    src = inspect.getsource(rc_module)
    assert "import mujoco" not in src and "from mujoco" not in src
