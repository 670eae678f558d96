"""The fast path against the general code: closed-form nominal model vs Pinocchio, and
FastPaperController vs HybridForcePositionController (the oracle) step by step."""

from __future__ import annotations

import itertools
import subprocess
import sys
import textwrap
from collections.abc import Iterator
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from hfpc.control.fast import FastPaperController, fast_nominal, make_fast
from hfpc.control.law import Command, HybridForcePositionController, Observation
from hfpc.control.params import HfpcParams
from hfpc.control.references import PaperReference
from hfpc.errors import ConfigError, ModelError
from hfpc.fastnominal import TwoLinkNominal
from hfpc.nominal import NominalParams, PinocchioArm
from hfpc.plant.model import DEFAULT_MODEL
from hfpc.scenario import Scenario
from hfpc.sim.factory import make_controller, make_sim

RTOL = 1e-9
DT = 1e-3
SRC = Path(__file__).resolve().parents[1] / "src"

Trajectory = list[tuple[float, np.ndarray, np.ndarray, float]]
"""(t [s], q [rad], dq [rad/s], measured force [N]) per physics step."""


def _close(a: object, b: object, what: str, floor: float = 1e-3) -> None:
    """|a - b| <= RTOL (|b| + floor), elementwise: relative to the value, and to ``floor``
    (in the quantity's SI unit) for values that are round-off around zero (e.g. x2 = 5e-17 m
    from Pinocchio against an exact 0.0 in the closed form)."""
    a_, b_ = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a_.shape == b_.shape, what
    bad = np.abs(a_ - b_) > RTOL * (np.abs(b_) + floor)
    assert not bad.any(), f"{what}: fast {a_[bad]} vs oracle {b_[bad]}"


# -- closed-form nominal model -------------------------------------------------------


@pytest.mark.parametrize("mass_scale", [1.0, 1.37])
def test_closed_form_nominal_equals_pinocchio(mass_scale: float) -> None:
    """M, C dq, C, G, x, H, dH on 100 random states, to 1e-9 (measured: ~1e-14)."""
    arm = PinocchioArm(NominalParams(mass_scale=mass_scale))
    fast = TwoLinkNominal.from_pinocchio(arm.model)
    assert fast.m1 == pytest.approx(15.61 * mass_scale) and fast.m2 == pytest.approx(11.36 * mass_scale)
    assert fast.a1 == pytest.approx(1e-6 * mass_scale)  # link inertia about its mass point
    rng = np.random.default_rng(42)
    for _ in range(100):
        q, dq = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-5.0, 5.0, 2)
        a, b = arm.terms(q, dq), fast.terms(q, dq)
        for name in ("M", "C", "G", "x", "H", "dH"):
            want = getattr(a, name)
            np.testing.assert_allclose(getattr(b, name), want, rtol=RTOL, atol=RTOL * np.abs(want).max(),
                                       err_msg=name)
        np.testing.assert_allclose(b.C @ dq, a.C @ dq, rtol=RTOL, atol=RTOL * np.abs(a.C @ dq).max())


def test_closed_form_reads_armature_gravity_and_offsets() -> None:
    """Parameters come from the Pinocchio model, not from constants: edit it and compare."""
    arm = PinocchioArm()
    model = arm.model.copy()
    model.armature = np.array([0.01, 0.02])
    model.gravity.linear = np.array([0.0, 0.0, -3.7])
    model.jointPlacements[1] = pin.SE3(np.eye(3), np.array([0.1, 0.0, -0.2]))
    model.inertias[2] = pin.Inertia(4.0, np.array([0.3, 0.0, 0.0]), np.diag([0.01, 0.02, 0.03]))
    fast = TwoLinkNominal.from_pinocchio(model)
    edited = PinocchioArm()
    edited.model, edited.data = model, model.createData()
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, dq = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2)
        a, b = edited.terms(q, dq), fast.terms(q, dq)
        for name in ("M", "C", "G", "x", "H", "dH"):
            np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=RTOL, atol=1e-12,
                                       err_msg=name)


def _variant(edit: str) -> pin.Model:
    model = PinocchioArm().model.copy()
    if edit == "axis":
        model.joints[2] = pin.JointModelRZ()
        model.joints[2].setIndexes(2, 1, 1)
    elif edit == "lever":
        model.inertias[1] = pin.Inertia(1.0, np.array([0.4, 0.0, 0.05]), np.eye(3) * 1e-6)
    elif edit == "joint2":
        model.jointPlacements[2] = pin.SE3(np.eye(3), np.array([0.432, 0.0, 0.01]))
    elif edit == "rotated":
        model.jointPlacements[2] = pin.SE3(pin.utils.rotate("z", 0.3), np.array([0.432, 0.0, 0.0]))
    elif edit == "gravity":
        model.gravity.linear = np.array([1.0, 0.0, -9.8])
    return model


@pytest.mark.parametrize("edit", ["axis", "lever", "joint2", "rotated", "gravity"])
def test_closed_form_refuses_other_shapes(edit: str) -> None:
    with pytest.raises(ModelError, match="not a planar two-link arm"):
        TwoLinkNominal.from_pinocchio(_variant(edit))


def test_three_link_mjcf_falls_back_to_the_general_path(tmp_path: Path) -> None:
    """A different MJCF (a third link) is refused by the closed form; make_fast says None."""
    xml = DEFAULT_MODEL.read_text().replace(
        '<site name="tip" pos="0.432 0 0" size="0.005"/>',
        '<body name="link3" pos="0.432 0 0"><inertial pos="0.2 0 0" mass="1" diaginertia="1e-6 1e-6 1e-6"/>'
        '<joint name="joint3" type="hinge" axis="0 -1 0"/></body>'
        '<site name="tip" pos="0.432 0 0" size="0.005"/>',
    ).replace('qpos="-0.786936 1.573872"', 'qpos="-0.786936 1.573872 0"')
    path = tmp_path / "three.xml"
    path.write_text(xml)
    arm = PinocchioArm(NominalParams(model_path=path))
    assert arm.n == 3
    with pytest.raises(ModelError, match="nq=3"):
        fast_nominal(arm)
    with pytest.raises(ModelError):
        fast_nominal(object())


# -- the controller ----------------------------------------------------------------


@pytest.fixture(scope="module")
def trajectory() -> Trajectory:
    """2 s of the real MuJoCo paper episode, run with the general controller."""
    s = Scenario(duration=2.0)
    sim = make_sim(s, controller=make_controller(s))
    out: Trajectory = []
    with sim.running():  # type: ignore[attr-defined]
        for _ in range(s.n_steps):
            rec = sim.step()
            out.append((rec.t, np.array(rec.q), np.array(rec.dq), float(rec.measured)))
    return out


def _pair(params: HfpcParams) -> tuple[HybridForcePositionController, FastPaperController]:
    nominal = PinocchioArm()
    oracle = HybridForcePositionController(params, nominal, PaperReference())
    fast = FastPaperController(params, TwoLinkNominal.from_pinocchio(nominal.model), PaperReference(),
                               singular_dynamics=nominal)
    return oracle, fast


DIAG_FLOATS = ("beta_hat", "w_norm", "lyapunov", "sigma_min", "damping")
DIAG_ARRAYS = ("r", "dq_r", "ddq_r", "h_hat", "nn_out", "robust", "tau_e", "force_error",
               "x_error", "x", "dforce")


def _compare(a: Command, b: Command, t: float) -> None:
    _close(b.tau, a.tau, f"tau at t = {t}")
    for name in DIAG_ARRAYS:
        _close(getattr(b.diagnostics, name), getattr(a.diagnostics, name), f"{name} at t = {t}")
    for name in DIAG_FLOATS:
        _close(getattr(b.diagnostics, name), getattr(a.diagnostics, name), f"{name} at t = {t}")
    # activations: relative only (they are ~1e-130 in the literal paper, and exactly 0 often)
    _close(b.diagnostics.zeta_max, a.diagnostics.zeta_max, f"zeta_max at t = {t}", floor=1e-300)
    assert b.diagnostics.singular == a.diagnostics.singular
    _close(b.dW, a.dW, f"dW at t = {t}", floor=1e-300)
    # dphi_2 = gamma (|dq| |r| - sigma_phi phi_2) can be a small difference: norm-relative
    _close(b.dphi, a.dphi, f"dphi at t = {t}", floor=float(np.abs(a.dphi).max()))


def _run_both(params: HfpcParams, traj: Trajectory, lean: bool) -> Iterator[float]:
    """Feed the same observations to both; compare after each advance. Yields t."""
    oracle, fast = _pair(params)
    np.testing.assert_array_equal(fast.network.centres, oracle.network.centres)
    for t, q, dq, f in traj:
        obs = Observation(t=t, q=q, dq=dq, force=np.array([f]))
        a = oracle.command(obs)
        if lean:
            st = fast.compute(t, float(q[0]), float(q[1]), float(dq[0]), float(dq[1]), f)
            _close((st.tau1, st.tau2), a.tau, f"compute tau at t = {t}")
            b = fast.command_from(st)
            _compare(a, b, t)
            assert fast.diagnostics().__dict__.keys() == b.diagnostics.__dict__.keys()
            fast.advance_last(DT)
        else:
            b = fast.command(obs)
            _compare(a, b, t)
            fast.advance(b, DT)
        oracle.advance(a, DT)
        _close(fast.W, oracle.W, f"W after t = {t}", floor=1e-300)
        _close(fast.phi, oracle.phi, f"phi after t = {t}")
        yield t


SWITCHES = list(itertools.product([True, False], repeat=4))


@pytest.mark.parametrize("lean", [False, True], ids=["command", "compute"])
def test_fast_equals_oracle_paper_params(trajectory: Trajectory, lean: bool) -> None:
    assert len(list(_run_both(HfpcParams(), trajectory, lean))) == 2000


def _switch_id(s: tuple[bool, ...]) -> str:
    return "".join("MNBF"[i] if v else "-" for i, v in enumerate(s))  # model, network, bound, ff


@pytest.mark.parametrize("switches", SWITCHES, ids=_switch_id)
def test_fast_equals_oracle_every_switch_combination(
    trajectory: Trajectory, switches: tuple[bool, ...]
) -> None:
    m, n, b, f = switches
    params = HfpcParams(use_model=m, use_network=n, use_bound=b, use_force_feedforward=f)
    for _ in _run_both(params, trajectory, lean=True):
        pass


def test_fast_equals_oracle_with_deviations(trajectory: Trajectory) -> None:
    """input_scale (the RBF is active, W moves), boundary layer, leakage, a K_d matrix,
    another seed and nominal stiffness, phi0 != 0."""
    params = HfpcParams(
        input_scale=np.array([1.0, 1.0, 20.0, 1.0, 1.0, 1.0, 1.0]), sigma=20.0, boundary_layer=0.05,
        phi_leakage=0.3, kd=np.array([[900.0, 50.0], [50.0, 700.0]]), seed=7, stiffness=2e4,
        phi0=np.array([1.0, 0.5, 0.2, 0.1]), gamma_phi=200.0, n_centres=12,
    )
    oracle, fast = _pair(params)
    for _ in _run_both(params, trajectory, lean=True):
        pass
    for _ in _run_both(params, trajectory[:300], lean=False):
        pass
    # the deviations did something: the network learnt
    for t, q, dq, f in trajectory[:50]:
        st = fast.compute(t, float(q[0]), float(q[1]), float(dq[0]), float(dq[1]), f)
        assert st.zeta is not None and st.zeta_max > 1e-3
        fast.advance_last(DT)
    assert np.abs(fast.W).max() > 1e-6
    del oracle


def test_near_singular_states_match_the_damped_oracle() -> None:
    """Below singular_sigma the oracle damps H+; the fast path delegates those steps."""
    oracle, fast = _pair(HfpcParams(boundary_layer=0.01))
    rng = np.random.default_rng(5)
    singular = 0
    for k in range(200):
        q = np.array([rng.uniform(-1, 1), rng.choice([0.0, np.pi]) + rng.normal(0, 0.05)])
        obs = Observation(t=k * DT, q=q, dq=rng.normal(0, 0.5, 2), force=np.array([rng.uniform(0, 30)]))
        a, b = oracle.command(obs), fast.command(obs)
        _compare(a, b, obs.t)
        singular += a.diagnostics.singular
        oracle.advance(a, DT)
        fast.advance(b, DT)
        _close(fast.phi, oracle.phi, "phi")
        _close(fast.W, oracle.W, "W", floor=1e-300)
    assert 50 < singular < 200  # both regimes visited


def test_from_controller_and_state_round_trip(trajectory: Trajectory) -> None:
    s = Scenario()
    ctrl = make_controller(s)
    assert isinstance(ctrl, HybridForcePositionController)
    for t, q, dq, f in trajectory[:20]:
        ctrl.advance(ctrl.command(Observation(t=t, q=q, dq=dq, force=np.array([f]))), DT)
    fast = make_fast(ctrl)
    assert fast is not None
    np.testing.assert_array_equal(fast.phi, ctrl.phi)
    np.testing.assert_array_equal(fast.W, ctrl.W)
    t, q, dq, f = trajectory[20]
    obs = Observation(t=t, q=q, dq=dq, force=np.array([f]))
    _compare(ctrl.command(obs), fast.command(obs), t)
    fast.reset()
    np.testing.assert_array_equal(fast.phi, np.zeros(4))
    with pytest.raises(RuntimeError):
        fast.advance_last(DT)


@pytest.mark.parametrize(
    "change",
    [dict(damping_mu=0.01)],
)
def test_uncovered_params_are_refused(change: dict[str, float]) -> None:
    params = replace(HfpcParams(), **change)  # type: ignore[arg-type]
    nominal = TwoLinkNominal.from_pinocchio(PinocchioArm().model)
    with pytest.raises(ConfigError, match="fast path"):
        FastPaperController(params, nominal, PaperReference())
    assert make_fast(HybridForcePositionController(params, PinocchioArm(), PaperReference())) is None


def test_uncovered_force_selection_is_refused() -> None:
    nominal = TwoLinkNominal.from_pinocchio(PinocchioArm().model)
    with pytest.raises(ConfigError, match="P = "):
        FastPaperController(HfpcParams(), nominal, PaperReference(), P=[[1e4, 10.0]])
    oracle = HybridForcePositionController(HfpcParams(), PinocchioArm(), PaperReference(), P=[[1e4, 10.0]])
    assert make_fast(oracle) is None


def test_subclasses_and_other_controllers_are_not_replaced() -> None:
    """A subclass may change the law: only the exact oracle class gets a fast twin."""

    class Tweaked(HybridForcePositionController):
        pass

    assert make_fast(Tweaked(HfpcParams(), PinocchioArm(), PaperReference())) is None
    assert make_fast(object()) is None


def test_control_package_does_not_import_mujoco() -> None:
    code = textwrap.dedent(
        """
        import sys
        import hfpc.control.fast, hfpc.fastnominal
        assert "mujoco" not in sys.modules, "hfpc.control.fast imported mujoco"
        """
    )
    subprocess.run([sys.executable, "-c", code], check=True, env={"PYTHONPATH": str(SRC)})
