"""The product law against the oracle: the closed-form nominal arm against Pinocchio, and
the compiled law (hfpc.control.kernel, through hfpc.control.controller) against the
general matrix law step by step."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from helpers import closed_form_terms
from hfpc.control.controller import Controller
from hfpc.control.gains import redundancy_of
from hfpc.control.law import Law, make_law, rbf_input_scale
from hfpc.control.rbf import random_centres
from hfpc.control.table import CONTROLLERS, LAW
from hfpc.errors import ModelError
from hfpc.model.files import ARM, arm_file
from hfpc.model.nominal import arm_from_pinocchio, load_pinocchio, nominal_arm
from hfpc.model.plant import build_plant
from hfpc.presets import IMPROVED
from hfpc.presets import preset as hfpc_preset
from hfpc.scenario import FIELDS, Scenario
from hfpc.sim.episode import run_episode
from hfpc.sim.record import FIELDS as RECORD_FIELDS
from oracle import Command as OracleCommand
from oracle import (
    HfpcParams,
    HybridForcePositionController,
    Observation,
    PaperReference,
    PinocchioArm,
    Terms,
    planar_chain,
    planar_two_link,
)
from oracle.rbf import RbfNetwork
from oracle.redundancy import GradientReference

RTOL = 1e-9
DT = 1e-3
GRAVITY = (0.0, 0.0, -9.8)
ROOT = Path(__file__).resolve().parents[1]

Inputs = tuple[float, float, float, float, float, float]
"""(t [s], q1, q2 [rad], dq1, dq2 [rad/s], measured force [N]) of one physics step."""


def _close(a: object, b: object, what: str, floor: float = 1e-3) -> None:
    """|a - b| <= RTOL (|b| + floor), elementwise: relative to the value, and to ``floor``
    (in the quantity's SI unit) for values that are round-off around zero (e.g. x2 = 5e-17 m
    from Pinocchio against an exact 0.0 in the closed form)."""
    a_, b_ = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a_.shape == b_.shape, what
    bad = np.abs(a_ - b_) > RTOL * (np.abs(b_) + floor)
    assert not bad.any(), f"{what}: product {a_[bad]!r} vs oracle {b_[bad]!r}"


# -- the closed-form nominal arm -----------------------------------------------------


def _same_terms(b: Terms, a: Terms, tol: float, what: str) -> None:
    for name in ("M", "C", "G", "x", "H", "dH"):
        want = getattr(a, name)
        np.testing.assert_allclose(getattr(b, name), want, rtol=tol, atol=tol * max(1.0, np.abs(want).max()),
                                   err_msg=f"{what}: {name}")  # fmt: skip


@pytest.mark.parametrize("mass_scale", [1.0, 1.37])
def test_closed_form_nominal_equals_pinocchio(mass_scale: float) -> None:
    """M, C dq, C, G, x, H, dH on 100 random states: the product's closed form and the oracle's
    planar arm of the same parameters against Pinocchio's crba, Coriolis matrix, gravity, frame
    Jacobian and its time variation, to 1e-12 (measured: ~1e-14)."""
    model = load_pinocchio(ARM, mass_scale, GRAVITY)
    pinocchio_arm = PinocchioArm(model)
    arm = nominal_arm(ARM, mass_scale, GRAVITY)
    planar = planar_two_link(arm)
    assert arm.m1 == pytest.approx(15.61 * mass_scale) and arm.m2 == pytest.approx(11.36 * mass_scale)
    assert arm.a1 == pytest.approx(1e-6 * mass_scale)  # link inertia about its mass point
    rng = np.random.default_rng(42)
    for _ in range(100):
        q, dq = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-5.0, 5.0, 2)
        a, b = pinocchio_arm.terms(q, dq), closed_form_terms(arm, q, dq)
        _same_terms(b, a, 1e-12, "closed form")
        _same_terms(planar.terms(q, dq), a, 1e-12, "oracle planar arm")
        np.testing.assert_allclose(b.C @ dq, a.C @ dq, rtol=1e-12, atol=1e-12 * np.abs(a.C @ dq).max())


def test_closed_form_reads_armature_gravity_and_offsets() -> None:
    """Parameters come from the Pinocchio model, not from constants: edit it and compare."""
    model = load_pinocchio(ARM, 1.0, GRAVITY).copy()
    model.armature = np.array([0.01, 0.02])
    model.gravity.linear = np.array([0.0, 0.0, -3.7])
    model.jointPlacements[1] = pin.SE3(np.eye(3), np.array([0.1, 0.0, -0.2]))
    model.inertias[2] = pin.Inertia(4.0, np.array([0.3, 0.0, 0.0]), np.diag([0.01, 0.02, 0.03]))
    arm = arm_from_pinocchio(model)
    edited = PinocchioArm(model)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q, dq = rng.uniform(-3, 3, 2), rng.uniform(-3, 3, 2)
        a = edited.terms(q, dq)
        for name in ("M", "C", "G", "x", "H", "dH"):
            np.testing.assert_allclose(getattr(closed_form_terms(arm, q, dq), name), getattr(a, name),
                                       rtol=RTOL, atol=1e-12, err_msg=name)  # fmt: skip
            np.testing.assert_allclose(getattr(planar_two_link(arm).terms(q, dq), name), getattr(a, name),
                                       rtol=RTOL, atol=1e-12, err_msg=name)  # fmt: skip


def _variant(edit: str) -> pin.Model:
    model = load_pinocchio(ARM, 1.0, GRAVITY).copy()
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
    with pytest.raises(ModelError, match="not a planar serial arm"):
        arm_from_pinocchio(_variant(edit))


def test_a_third_link_beside_the_tip_is_refused(tmp_path: Path) -> None:
    """A third link that does not carry the tip (the tip site left on link 2) is no planar
    serial arm of the model (its tip must be on joint n's x axis); the oracle's general
    Pinocchio arm still evaluates it (n = 3). The three-link arm proper is tests/test_redundant.py's."""
    xml = ARM.read_text().replace(
        '<site name="tip" pos="0.432 0 0" size="0.005"/>',
        '<body name="link3" pos="0.432 0 0"><inertial pos="0.2 0 0" mass="1" diaginertia="1e-6 1e-6 1e-6"/>'
        '<joint name="joint3" type="hinge" axis="0 -1 0"/></body>'
        '<site name="tip" pos="0.432 0 0" size="0.005"/>',
    ).replace('qpos="-0.786936 1.573872"', 'qpos="-0.786936 1.573872 0"')
    path = tmp_path / "three.xml"
    path.write_text(xml)
    model = load_pinocchio(path, 1.0, GRAVITY)
    general = PinocchioArm(model)
    assert general.n == 3 and general.terms(np.zeros(3), np.zeros(3)).H.shape == (2, 3)
    with pytest.raises(ModelError, match="tip frame on joint 2"):
        arm_from_pinocchio(model)
    with pytest.raises(ModelError, match="tip frame on joint 2"):
        nominal_arm(path, 1.0, GRAVITY)


# -- the law ---------------------------------------------------------------------


def oracle_params(s: Scenario, kd: float, gamma_w: float, n: int = 2) -> HfpcParams:
    """The oracle's parameters of scenario ``s`` (a controller of kind LAW) for n joints, with
    the K_d and Gamma_W the product derived (their derivation is tested on its own)."""
    use_network, use_bound = CONTROLLERS[s.controller].network, CONTROLLERS[s.controller].bound
    use_model = True  # the product's h^ is in every ablation
    scale = rbf_input_scale(s, n)
    return HfpcParams(
        lam=s.lam, kd=kd, gamma_w=gamma_w, gamma_phi=s.gamma_phi, n_centres=s.n_centres,
        centre_range=s.centre_range, sigma=s.sigma, seed=s.seed, stiffness=s.nominal_stiffness,
        use_model=use_model, use_network=use_network, use_bound=use_bound, use_force_feedforward=True,
        boundary_layer=s.boundary_layer, phi_leakage=s.phi_leakage,
        input_scale=None if scale is None else np.array(scale), singular_sigma=s.singular_sigma,
        force_damping=s.force_damping, lam_force_dt=s.lam_force_dt, robust_gain=s.robust_gain,
        w_leakage=s.w_leakage, force_filter=s.force_filter, stiffness_estimate=s.stiffness_estimate,
        wall_x=s.wall_x, dt=s.dt,
    )  # fmt: skip


def oracle_reference(s: Scenario, n: int = 2) -> PaperReference:
    return PaperReference(f0=s.force_mean, a=s.force_amp, w=s.force_freq, x2_final=s.x2_final, tau=s.x2_tau,
                          x1e=s.wall_x, n_joints=n)  # fmt: skip


def oracle_joint_reference(s: Scenario, q_c: np.ndarray) -> GradientReference:
    """The oracle's redundancy reference of ``s`` (:mod:`oracle.redundancy`): hold, centre or
    orient about the starting posture q_c [rad] with the gain centring_gain."""
    return GradientReference.of(s.redundancy, s.centring_gain, q_c)


PER_JOINT = frozenset(f.name for f in RECORD_FIELDS if f.per_joint)
"""The row's joint fields (JOINTS values each)."""

SWITCHES = tuple(name for name, spec in CONTROLLERS.items() if spec.kind == LAW)


class Product:
    """The compiled law of a scenario, stepped from Python, and the Law it was built from."""

    def __init__(self, s: Scenario, arm: Any) -> None:
        self.law: Law = make_law(s, arm)
        self.ctrl = Controller(s, arm)

    def command(self, t: float, q: Any, dq: Any, f: float) -> dict[str, Any]:
        """The row's fields and the internals of one command, by name."""
        row = self.ctrl.command(t, np.asarray(q, float), np.asarray(dq, float), f)
        n = self.ctrl.n  # a joint field holds JOINTS values, the arm's n first
        fields = {name: row[name][:n] if name in PER_JOINT else row[name] for name in row.dtype.names}
        return {**fields, **self.ctrl.internals(), "row": row}

    def advance(self, b: dict[str, Any], dt: float) -> None:
        self.ctrl.advance(b["row"], dt)

    @property
    def W(self) -> np.ndarray:
        return self.ctrl.W

    @property
    def phi(self) -> np.ndarray:
        return self.ctrl.state[:4]

    def load(self, W: np.ndarray, phi: np.ndarray) -> None:
        self.ctrl.blob["W"][:] = W
        S = self.ctrl.blob["S"]
        S[4] = float(np.vdot(W, W))
        S[:4] = phi


def pair(s: Scenario, dynamics: str = "closed") -> tuple[HybridForcePositionController, Product]:
    """(oracle, product) of scenario ``s`` on the same nominal arm (the arm file of s.model,
    mass_scale applied): the oracle's dynamics are the planar arm of the same parameters or
    Pinocchio's terms; its joint reference s.redundancy's about the product's starting posture
    (which tests/test_redundant.py checks on its own)."""
    path = arm_file(Path(s.model))
    arm = nominal_arm(path, s.mass_scale, GRAVITY)
    if dynamics == "closed":
        dyn: Any = planar_two_link(arm) if arm.n == 2 else planar_chain(arm)
    else:
        dyn = PinocchioArm(load_pinocchio(path, s.mass_scale, GRAVITY))
    product = Product(s, arm)
    g = product.law.gains
    q_c = redundancy_of(s, arm)[1]
    oracle = HybridForcePositionController(oracle_params(s, g.kd, g.gamma_w, arm.n), dyn,
                                           oracle_reference(s, arm.n),
                                           joint_reference=oracle_joint_reference(s, q_c))
    if s.rbf_centres == "random":
        np.testing.assert_array_equal(product.law.rbf.centres, oracle.network.centres)
        drawn = random_centres(s.n_centres, s.centre_range, s.seed, arm.n)
        np.testing.assert_array_equal(drawn, oracle.network.centres)
    else:  # centres placed along the reference: the oracle takes the product's, and its width
        rbf = product.law.rbf
        sigma = float(-1.0 / rbf.exponent_rows[0, -1])  # the rows' last column is -1 / sigma
        oracle.network = RbfNetwork(centres=rbf.centres, sigma=sigma, input_scale=np.array(rbf.scale))
    return oracle, product


VECTORS = ("tau", "r", "dq_r", "ddq_r", "h_hat", "nn_out", "robust", "tau_e", "x_error", "x")
SCALARS = ("beta_hat", "w_norm", "lyapunov", "sigma_min", "damping")


def compare(b: dict[str, Any], a: OracleCommand, oracle: HybridForcePositionController,
            obs: Observation) -> None:
    """Every number of the product's command ``b`` against the oracle's ``a`` at ``obs``."""
    d, t = a.diagnostics, obs.t
    # h^ and tau are sums whose summands can be 400 times larger than the sum near a
    # singularity (M ddq_r against G): measured against the summands, not the sum
    T = oracle.dynamics.terms(obs.q, obs.dq)
    summands = float(np.max(np.abs(T.M) @ np.abs(d.ddq_r) + np.abs(T.C) @ np.abs(d.dq_r) + np.abs(T.G)))
    for name in VECTORS:
        want = a.tau if name == "tau" else getattr(d, name)
        floor = max(1e-3, summands) if name in ("tau", "h_hat") else 1e-3
        _close(b[name], want, f"{name} at t = {t}", floor=floor)
    for name in SCALARS:
        _close(b[name], getattr(d, name), f"{name} at t = {t}")
    _close([b["force_error"]], d.force_error, f"force_error at t = {t}")
    _close([b["dforce"]], d.dforce, f"dforce at t = {t}")
    _close([obs.force[0], b["force_used"]], [*d.force_measured, *d.force_used],
           f"force read, used at t = {t}")
    _close([b["kappa"], b["lam_force"]], [d.kappa, d.lam_force], f"kappa, lambda_F at t = {t}")
    # activations: relative only (they are ~1e-130 in the literal paper, and exactly 0 often)
    _close(b["zeta_max"], d.zeta_max, f"zeta_max at t = {t}", floor=1e-300)
    zeta = oracle.network.activations(np.concatenate((d.r, d.force_used, obs.q, obs.dq)))
    if b["zeta"] is None:  # all activations exactly 0: so are the oracle's, and its weight rate
        assert not zeta.any() and not a.dW.any(), t
    else:
        _close(b["zeta"], zeta, f"zeta at t = {t}", floor=1e-300)
    assert bool(b["singular"]) == d.singular, t
    _close(b["dq_s"], d.dq_s, f"dq_s at t = {t}")
    # H- (dq - dq_s): a difference of dq's size where H- is 0 (round-off of I - H+ H on the square arm)
    floor = max(1e-3, float(np.abs(obs.dq).max()))
    _close(b["null_error"], d.null_error, f"null_error at t = {t}", floor=floor)
    # dphi_2 = gamma (|dq| |r| - sigma_phi phi_2) can be a small difference: norm-relative
    if oracle.params.use_bound:
        _close(b["dphi"], a.dphi, f"dphi at t = {t}", floor=float(np.abs(a.dphi).max()))
    ref = oracle.reference(t)
    _close((*b["x_des"], b["force_des"]), (*ref.x_s, *ref.F_s), f"reference at t = {t}")


def compare_state(product: Product, oracle: HybridForcePositionController, t: float) -> None:
    _close(product.W, oracle.W, f"W after t = {t}", floor=1e-300)
    _close(product.phi, oracle.phi, f"phi after t = {t}")
    assert product.ctrl.state[4] == pytest.approx(float(np.sum(oracle.W**2)), rel=1e-12, abs=1e-300)


def replay(s: Scenario, inputs: list[Inputs], dynamics: str = "closed") -> Iterator[Product]:
    """Feed the same inputs to both; compare each command, and the state after each
    advance / adapt. Yields the product controller after each step."""
    oracle, product = pair(s, dynamics)
    for t, q1, q2, dq1, dq2, f in inputs:
        obs = Observation(t, np.array([q1, q2]), np.array([dq1, dq2]), np.array([f]))
        a = oracle.command(obs)
        b = product.command(t, (q1, q2), (dq1, dq2), f)
        compare(b, a, oracle, obs)
        product.advance(b, DT)
        oracle.advance(a, DT)
        compare_state(product, oracle, t)
        yield product


@pytest.fixture(scope="module")
def episode() -> np.ndarray:
    """0.5 s of the MuJoCo paper episode driven by the product law, every row kept."""
    res = run_episode(Scenario(duration=0.5), record=True)
    assert res.metrics.status == "completed" and len(res.series["t"]) == 500
    return res.series


@pytest.fixture(scope="module")
def inputs(episode: dict[str, np.ndarray]) -> list[Inputs]:
    e = episode
    return [(float(t), float(q[0]), float(q[1]), float(v[0]), float(v[1]), float(f))
            for t, q, v, f in zip(e["t"], e["q"], e["qd"], e["measured"], strict=True)]


def test_episode_commands_equal_the_oracle(episode: dict[str, np.ndarray], inputs: list[Inputs]) -> None:
    """Each step of the product-driven MuJoCo episode, re-evaluated by the oracle at the same
    inputs (its adaptive state advanced by its own commands), to 1e-9: the torque applied, r,
    the model term, the network, the bound, tau_e, beta^, |W^|, the Lyapunov value."""
    s = Scenario(duration=0.5)
    oracle, _ = pair(s, "pinocchio")
    for k, (t, q1, q2, dq1, dq2, f) in enumerate(inputs):
        obs = Observation(t=t, q=np.array([q1, q2]), dq=np.array([dq1, dq2]), force=np.array([f]))
        a = oracle.command(obs)
        d = a.diagnostics
        _close(episode["tau"][k], a.tau, f"applied tau at t = {t}", floor=1.0)  # no torque limit
        for name in ("r", "h_hat", "nn_out", "robust", "tau_e"):
            _close(episode[name][k], getattr(d, name), f"{name} at t = {t}", floor=1.0)
        for name in ("beta_hat", "w_norm", "lyapunov", "sigma_min"):
            _close(episode[name][k], getattr(d, name), f"{name} at t = {t}")
        oracle.advance(a, DT)
    assert oracle.phi.any()  # the bound did adapt


PRESETS = ("paper", "improved", "learning")


def preset(name: str) -> Scenario:
    """A preset, or ``improved``: the paper with the former improved preset's deviations."""
    if name == "improved":
        return hfpc_preset("paper").with_overrides({**IMPROVED, "name": "improved"})
    return hfpc_preset(name)


@pytest.mark.parametrize("controller", list(SWITCHES))
@pytest.mark.parametrize("name", PRESETS)
def test_product_equals_oracle_every_switch(inputs: list[Inputs], name: str, controller: str) -> None:
    s = preset(name).with_overrides({"controller": controller})
    assert len(list(replay(s, inputs))) == 500


def test_product_equals_oracle_on_pinocchio_terms(inputs: list[Inputs]) -> None:
    """The same comparison with the oracle on Pinocchio's terms instead of the planar arm."""
    assert len(list(replay(Scenario(), inputs, "pinocchio"))) == 500


DEVIATIONS: dict[str, Any] = dict(
    input_norm=True, sigma=20.0, boundary_layer=0.05, phi_leakage=0.3, kd=900.0, seed=7,
    nominal_stiffness=2e4, gamma_phi=200.0, n_centres=12, lam=150.0, mass_scale=1.37,
)  # fmt: skip


def test_product_equals_oracle_with_deviations(inputs: list[Inputs]) -> None:
    """input_norm (the RBF is active, W moves), boundary layer, leakage, another K_d, seed,
    nominal stiffness, N and mass scale."""
    s = Scenario(**DEVIATIONS)
    active = 0
    for product in replay(s, inputs):
        active += product.ctrl.state[4] > 0.0
    assert active > 400
    assert np.abs(product.W).max() > 1e-6  # the deviations did something: the network learnt
    t, q1, q2, dq1, dq2, f = inputs[0]
    cmd = Product(s, nominal_arm(ARM, 1.37, GRAVITY)).command(t, (q1, q2), (dq1, dq2), f)
    assert cmd["zeta"] is not None and cmd["zeta_max"] > 1e-3


CONFIGS = {
    **{f"{p}-{c}": preset(p).with_overrides({"controller": c}) for p in PRESETS for c in SWITCHES},
    "input-norm": Scenario(input_norm=True),
    # every input scaled by its own divisor (a mix-up of r, q or dq shows)
    "scales": Scenario(rbf_scale_r=2.0, rbf_scale_force=5.0, rbf_scale_q=3.0, rbf_scale_dq=4.0, sigma=20.0),
    "deviations": Scenario(**DEVIATIONS),
    # the force row's lambda at its cap, the stiffness estimate moving from 2e5 towards the wall
    "learning-stiff": preset("learning").with_overrides({"nominal_stiffness": 2e5}),
}


def test_product_equals_oracle_along_an_episode_with_the_estimate_moving(inputs: list[Inputs]) -> None:
    """The learning law told a 2e5 N/m wall on the 1e4 N/m one: its stiffness estimate, force
    observer and the force row's capped lambda, step by step against the oracle's batch forms."""
    kappas = [float(p.ctrl.state[6]) for p in replay(CONFIGS["learning-stiff"], inputs)]
    assert kappas[0] == 2e5 and kappas[-1] == pytest.approx(1e4, rel=0.05)


@pytest.mark.parametrize("config", list(CONFIGS))
def test_product_equals_oracle_on_random_states(config: str) -> None:
    """Random q, dq, F, t and random W^, phi^ set into both (so every term is active), then
    one command and one adapt each, 200 times."""
    s = CONFIGS[config]
    oracle, product = pair(s)
    rng = np.random.default_rng(sum(map(ord, config)))
    singular = 0
    for _ in range(200):
        b = random_step(rng, oracle, product)
        singular += bool(b["singular"])
    assert singular < 50


def random_step(rng: np.random.Generator, oracle: Any, product: Any) -> dict[str, Any]:
    """One random case on both: W^, phi^, t, q, dq and F drawn from ``rng`` and set into both,
    one command compared and one adapt each, the states compared; returns the product's
    command."""
    n = product.ctrl.n
    W = rng.normal(0.0, 1.0, product.W.shape)
    phi = rng.uniform(0.0, 5.0, 4)
    oracle.load_state({"W": W, "phi": phi})
    product.load(W, phi)
    t = float(rng.uniform(0.0, 15.0))
    q = rng.uniform(-np.pi, np.pi, n)
    dq = rng.normal(0.0, 2.0, n)
    f = float(rng.uniform(-5.0, 40.0))
    obs = Observation(t=t, q=q, dq=dq, force=np.array([f]))
    a = oracle.command(obs)
    b = product.command(t, q, dq, f)
    compare(b, a, oracle, obs)
    product.advance(b, DT)
    oracle.advance(a, DT)
    compare_state(product, oracle, t)
    return b


@pytest.mark.parametrize("config", ["paper", "improved", "input-norm"])
def test_near_singular_states_match_the_damped_oracle(config: str) -> None:
    """Below singular_sigma both damp H+ (sigma_min(H) < singular_sigma); above, both invert."""
    s = {"paper": Scenario(boundary_layer=0.01), "improved": preset("improved"),
         "input-norm": Scenario(input_norm=True, sigma=20.0)}[config]  # fmt: skip
    oracle, product = pair(s)
    rng = np.random.default_rng(5)
    singular = 0
    for k in range(200):
        q = np.array([rng.uniform(-1, 1), rng.choice([0.0, np.pi]) + rng.normal(0, 0.05)])
        dq, f = rng.normal(0, 0.5, 2), float(rng.uniform(0, 30))
        obs = Observation(t=k * DT, q=q, dq=dq, force=np.array([f]))
        a = oracle.command(obs)
        b = product.command(k * DT, q, dq, f)
        compare(b, a, oracle, obs)
        assert bool(b["singular"]) == (a.diagnostics.sigma_min < s.singular_sigma)
        if b["singular"]:
            assert b["damping"] > 0.0
        singular += bool(b["singular"])
        oracle.advance(a, DT)
        product.advance(b, DT)
        compare_state(product, oracle, k * DT)
    assert 50 < singular < 200  # both regimes visited


def test_paper_controller_state_and_reset(inputs: list[Inputs]) -> None:
    """The table's factory gives the paper law; its W^, phi^ after 20 steps, loaded into the
    oracle, give the same next command; reset goes back to W^ = 0, phi^ = 0."""
    s = Scenario()
    oracle, product = pair(s, "pinocchio")
    for t, q1, q2, dq1, dq2, f in inputs[:20]:
        product.advance(product.command(t, (q1, q2), (dq1, dq2), f), DT)
    assert product.phi.any()
    oracle.load_state({"W": product.W, "phi": product.phi.copy()})
    t, q1, q2, dq1, dq2, f = inputs[20]
    obs = Observation(t=t, q=np.array([q1, q2]), dq=np.array([dq1, dq2]), force=np.array([f]))
    compare(product.command(t, (q1, q2), (dq1, dq2), f), oracle.command(obs), oracle, obs)
    product.ctrl.reset()
    assert not product.phi.any() and product.ctrl.state[4] == 0.0
    np.testing.assert_array_equal(product.W, 0.0)


def test_options_of_the_general_law_only_are_not_parameters() -> None:
    """dforce, damping_mu, use_force_feedforward, phi0, a matrix K_d and a user-given P exist
    in the oracle only: a scenario cannot set them, and the product's gains are scalars."""
    for name in ("dforce", "damping_mu", "use_force_feedforward", "phi0", "P", "input_scale"):
        assert name not in FIELDS, name
    with pytest.raises(TypeError):
        Scenario(damping_mu=0.01)  # type: ignore[call-arg]
    law = make_law(Scenario(), nominal_arm(ARM, 1.0, build_plant(Scenario()).gravity))
    assert isinstance(law.gains.kd, float) and law.gains.pp == pytest.approx(1e-4, rel=1e-15)


def test_control_package_does_not_import_mujoco() -> None:
    code = textwrap.dedent(
        """
        import sys
        import hfpc.control.law, hfpc.control.kernel, hfpc.control.controller, hfpc.control.raibert_craig
        import hfpc.model.arm, oracle
        assert "mujoco" not in sys.modules, "the control law imported mujoco"
        """
    )
    env = {"PYTHONPATH": f"{ROOT / 'src'}:{ROOT / 'tests'}"}
    subprocess.run([sys.executable, "-c", code], check=True, env=env)
