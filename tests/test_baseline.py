"""Every controller runs the paper scenario; the Raibert-Craig baseline keeps contact and tracks."""

from __future__ import annotations

import inspect
import math
from typing import Any

import numpy as np
import pytest

import hfpc.control.kernel as kernel_module
import hfpc.control.raibert_craig as rc_module
from hfpc.control.controller import Controller
from hfpc.control.kernel import S_INTEGRAL
from hfpc.control.raibert_craig import RcGains
from hfpc.control.reference import PaperReference
from hfpc.control.table import CONTROLLERS as TABLE
from hfpc.control.table import RAIBERT_CRAIG
from hfpc.errors import ConfigError
from hfpc.model.arm import TwoLinkArm
from hfpc.presets import PRESETS
from hfpc.scenario import CONTROLLERS, Scenario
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


RC = Scenario(controller="raibert-craig")


@pytest.fixture
def rc(nominal: TwoLinkArm) -> Controller:
    """The baseline as the episode builds it (its table row's factory) on the nominal arm."""
    c = Controller(RC, nominal)
    assert c.spec.kind == RAIBERT_CRAIG and TABLE[RC.controller].kind == RAIBERT_CRAIG
    return c


Q1, Q2, DQ1, DQ2 = 0.4, -1.2, 0.3, -0.2
Q, DQ = np.array([Q1, Q2]), np.array([DQ1, DQ2])


def _cmd(rc: Controller, t: float = 0.5, force: float = 12.0) -> np.void:
    return rc.command(t, Q, DQ, force)


def _flat(row: np.void) -> np.ndarray:
    """A row's values as one float64 array (NaN where the command wrote nothing)."""
    return np.frombuffer(row.tobytes(), dtype=np.float64)


def _integral(rc: Controller) -> float:
    """I = int (F_s - F) dt [N s], the baseline's one float of state."""
    return float(rc.state[S_INTEGRAL])


PLANT_FIELDS = ("t", "q", "qd", "x", "force", "force_error", "contact", "unknown_torque")
"""The row's fields a plant writes: a command leaves them NaN."""


def test_torque_is_the_documented_law(rc: Controller, nominal: TwoLinkArm) -> None:
    g = RcGains.of(RC)
    cmd = _cmd(rc)
    e = nominal.terms(Q1, Q2, DQ1, DQ2)
    ref = PaperReference.of(RC)(0.5)
    dx1 = e.h11 * DQ1 + e.h12 * DQ2
    dx2 = e.h21 * DQ1 + e.h22 * DQ2
    f1 = ref.F_s + g.kp_force * (ref.F_s - 12.0) - g.kv_force * dx1
    f2 = g.kp_pos * (ref.x2s - e.x2) + g.kd_pos * (ref.dx2s - dx2)
    tau = (e.h11 * f1 + e.h21 * f2 + e.g1, e.h12 * f1 + e.h22 * f2 + e.g2)  # H^T [f1, f2] + G
    assert tuple(cmd["tau"]) == pytest.approx(tau, rel=1e-12)
    np.testing.assert_allclose(cmd["tau_e"] + cmd["robust"] + cmd["h_hat"], cmd["tau"], rtol=1e-12)
    # the terms: tau_e = H^T S f_F, robust = H^T (I - S) f_x, h_hat = G^
    assert tuple(cmd["tau_e"]) == pytest.approx((e.h11 * f1, e.h12 * f1), rel=1e-12)
    assert tuple(cmd["robust"]) == pytest.approx((e.h21 * f2, e.h22 * f2), rel=1e-12)
    assert tuple(cmd["h_hat"]) == pytest.approx((e.g1, e.g2), rel=1e-12)
    # r = H^-1 (dx - dx_d), dx_d = [dF_s / kappa_nom, dx2s]
    H = np.array([[e.h11, e.h12], [e.h21, e.h22]])
    r = np.linalg.solve(H, [dx1 - ref.dF_s / g.stiffness, dx2 - ref.dx2s])
    np.testing.assert_allclose(cmd["r"], r, rtol=1e-12)
    assert cmd["beta_hat"] == cmd["w_norm"] == cmd["zeta_max"] == cmd["lyapunov"] == 0.0
    assert tuple(cmd["nn_out"]) == (0.0, 0.0)
    assert cmd["measured"] == cmd["force_used"] == 12.0 and cmd["kappa"] == g.stiffness
    assert cmd["force_des"] == ref.F_s and tuple(cmd["x_des"]) == (ref.x1s, ref.x2s)
    assert cmd["sigma_min"] == pytest.approx(np.linalg.svd(H, compute_uv=False)[-1], rel=1e-12)
    assert cmd["damping"] == 0.0 and cmd["singular"] == 0.0
    for name in PLANT_FIELDS:
        assert np.isnan(cmd[name]).all(), name
    # a fresh baseline of the same scenario gives the same command, bit for bit
    np.testing.assert_array_equal(_flat(Controller(RC, nominal).command(0.5, Q, DQ, 12.0)), _flat(cmd))


def test_internals_are_the_documented_diagnostics(rc: Controller, nominal: TwoLinkArm) -> None:
    """Beyond the row: dq_r = dq - r, no acceleration, no network or bound; the force error
    F - F_s the integral moves by, x - x_s, and the model dF = kappa_nom dx1
    (:mod:`hfpc.control.raibert_craig`)."""
    cmd = _cmd(rc)
    d: dict[str, Any] = rc.internals()
    e = nominal.terms(Q1, Q2, DQ1, DQ2)
    ref = PaperReference.of(RC)(0.5)
    np.testing.assert_allclose(d["dq_r"], DQ - cmd["r"], rtol=1e-12)
    np.testing.assert_array_equal(d["ddq_r"], 0.0)
    assert d["zeta"] is None
    np.testing.assert_array_equal(d["dphi"], 0.0)
    assert tuple(d["x"]) == pytest.approx((e.x1, e.x2), rel=1e-12)
    assert d["force_error"] == pytest.approx(12.0 - ref.F_s)
    assert tuple(d["x_error"]) == pytest.approx((e.x1 - ref.x1s, e.x2 - ref.x2s), rel=1e-12)
    assert d["dforce"] == pytest.approx(RC.nominal_stiffness * (e.h11 * DQ1 + e.h12 * DQ2), rel=1e-12)


def test_command_is_pure_and_advance_integrates_once(rc: Controller, nominal: TwoLinkArm) -> None:
    a, b = _cmd(rc), _cmd(rc)
    np.testing.assert_array_equal(_flat(a), _flat(b))
    assert _integral(rc) == 0.0
    rc.advance(a, 0.001)
    assert _integral(rc) == pytest.approx(-0.001 * (a["measured"] - a["force_des"]))  # -dt F~
    c = _cmd(rc)
    e = nominal.terms(Q1, Q2, DQ1, DQ2)
    g = RcGains.of(RC)
    extra = g.ki_force * _integral(rc)  # H^T [ki I, 0]
    assert tuple(c["tau"] - a["tau"]) == pytest.approx((e.h11 * extra, e.h12 * extra), rel=1e-9)
    for _ in range(3):  # anti-windup: |ki I| <= integral_limit (each step adds F_s * 1 s >> limit)
        rc.advance(_cmd(rc, force=0.0), 1.0)
    assert g.ki_force * _integral(rc) == pytest.approx(g.integral_limit)
    saved, wound = _integral(rc), _cmd(rc)
    rc.reset()
    assert _integral(rc) == 0.0
    assert not np.array_equal(_cmd(rc)["tau"], wound["tau"])
    rc.blob["S"][S_INTEGRAL] = saved  # the state is the one float: the same command again
    np.testing.assert_array_equal(_flat(_cmd(rc)), _flat(wound))


def test_bad_rc_params_and_setup(nominal: TwoLinkArm) -> None:
    with pytest.raises(ConfigError, match=r"^rc_kv_force must be a finite number >= 0 .*\[N s/m\]"):
        Scenario(rc_kv_force=-1.0)
    with pytest.raises(ConfigError, match=r"^rc_kp_pos must be a finite number > 0 .*\[N/m\]"):
        Scenario(rc_kp_pos=0.0)
    # ki_force = 0: no integral action, the clamp keeps the integral at 0
    s = Scenario(controller="raibert-craig", rc_ki_force=0.0)
    c = Controller(s, nominal)
    c.advance(c.command(0.0, Q, DQ, 0.0), 0.001)
    assert _integral(c) == 0.0


def test_no_simulator_import_in_the_baseline() -> None:
    """Neither the baseline's setup nor the compiled law it runs imports a simulator."""
    for module in (rc_module, kernel_module):
        src = inspect.getsource(module)
        assert "import mujoco" not in src and "from mujoco" not in src, module.__name__
