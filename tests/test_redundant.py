"""The redundant three-link arm (models/arm3.xml, scene3.xml, preset ``redundant``): its model
against Pinocchio and MuJoCo, the compiled law against the oracle's general law (H+ the
pseudo-inverse, H- = I - H+ H, the redundancy references dq_s), the projections along
episodes, the scene's world, and the preset's claims as properties on the ideal plant."""

from __future__ import annotations

import difflib
import functools
import re
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from typing import Any

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import test_law
from hfpc.control import kernel
from hfpc.control.controller import Controller
from hfpc.control.gains import redundancy_of
from hfpc.model import arm_kernel
from hfpc.model.arm import PlanarArm, TwoLinkArm, matrices, planar_consts
from hfpc.model.files import ARM, ARM3, SCENE, SCENE3
from hfpc.model.nominal import load_pinocchio, nominal_arm
from hfpc.model.plant import build_plant, compiled_arm, no_control_callback
from hfpc.presets import preset
from hfpc.scenario import Scenario
from hfpc.sim import record
from hfpc.sim.episode import run_episode
from oracle import GradientReference, Observation, PinocchioArm, jacobian_projections, singular_damping
from oracle import sigma_min as oracle_sigma_min
from test_law import DT, GRAVITY, _close, pair, random_step

KINDS = ("hold", "centre", "orient")
Episodes = dict[str, dict[str, np.ndarray]]
"""Recorded series by redundancy kind."""
REDUNDANT = preset("redundant")
LATE = 2.0
"""The late window of the short episodes starts here [s] (x2s has settled to 86 % by then)."""


def ideal(kind: str = "hold", **over: Any) -> Scenario:
    """The redundant preset on the ideal plant for 4 s with redundancy ``kind``."""
    return REDUNDANT.with_overrides({"plant": "ideal", "duration": 4.0, "redundancy": kind, **over})


@pytest.fixture(scope="module", autouse=True)
def _one_law_per_scenario() -> Iterator[None]:
    """make_law memoised for this module: it is a pure function of (scenario, arm), and for a
    three-link arm it integrates the reference path (~3 s each). The same law then serves the
    episode, the product controller and the oracle's gains."""
    import hfpc.control.law as law_module

    cached = functools.cache(law_module.make_law)
    mp = pytest.MonkeyPatch()
    mp.setattr(law_module, "make_law", cached)
    mp.setattr(test_law, "make_law", cached)
    yield
    mp.undo()


# -- 1. the three-link model against Pinocchio and MuJoCo ---------------------------


def _random_states(n: int, count: int, seed: int) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-np.pi, np.pi, n), rng.uniform(-5.0, 5.0, n)


def _same(got: np.ndarray, want: np.ndarray, what: str, rtol: float = 1e-9) -> None:
    """|got - want| <= rtol max(1, max |want|) elementwise (a matrix's entries against its scale)."""
    np.testing.assert_allclose(got, want, rtol=rtol, atol=rtol * max(1.0, float(np.abs(want).max())),
                               err_msg=what)  # fmt: skip


@pytest.mark.parametrize("mass_scale", [1.0, 1.37])
def test_three_link_terms_equal_pinocchio(mass_scale: float) -> None:
    """M (crba), C (computeCoriolisMatrix), C dq + G (rnea at zero acceleration and
    nonLinearEffects), G, the tip x, H and dH (frame Jacobian of "tip" and its time variation,
    LOCAL_WORLD_ALIGNED, rows x and z) on 100 random states, to 1e-9 (measured: ~1e-15)."""
    arm = nominal_arm(ARM3, mass_scale, GRAVITY)
    assert isinstance(arm, PlanarArm) and arm.n == 3
    assert arm.masses == pytest.approx((15.61 * mass_scale, 11.36 * mass_scale, 4.0 * mass_scale), rel=1e-15)
    assert arm.lengths == pytest.approx((0.432, 0.432, 0.25), rel=1e-15)
    assert arm.com == pytest.approx((0.432, 0.432, 0.25), rel=1e-15)
    model = load_pinocchio(ARM3, mass_scale, GRAVITY)
    data = model.createData()
    tip = model.getFrameId("tip")
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for q, dq in _random_states(3, 100, 7):
        M, C, G, x, H, dH = matrices(arm, q, dq)
        Mp = pin.crba(model, data, q).copy()
        Mp = np.triu(Mp) + np.triu(Mp, 1).T
        _same(M, Mp, "M")
        _same(C, pin.computeCoriolisMatrix(model, data, q, dq).copy(), "C")
        _same(C @ dq + G, pin.rnea(model, data, q, dq, np.zeros(3)).copy(), "C dq + G (rnea)")
        _same(C @ dq + G, pin.nonLinearEffects(model, data, q, dq).copy(), "C dq + G (nonLinearEffects)")
        _same(G, pin.computeGeneralizedGravity(model, data, q).copy(), "G")
        pin.computeJointJacobiansTimeVariation(model, data, q, dq)
        pin.updateFramePlacements(model, data)
        _same(x, data.oMf[tip].translation[[0, 2]], "x")
        _same(H, pin.getFrameJacobian(model, data, tip, world)[[0, 2]], "H")
        _same(dH, pin.getFrameJacobianTimeVariation(model, data, tip, world)[[0, 2]], "dH")


def test_three_link_terms_equal_mujoco() -> None:
    """On the compiled scene3 plant of the redundant preset: mj_fullM (the dense M), qfrc_bias (C dq + G;
    the joint damping, the plant's friction, is in qfrc_passive, not here), mj_jacSite and
    mj_jacDot of the tip site (rows x and z) and its position, against the nominal arm's compiled
    terms, to 1e-9 on 100 random states (measured: ~1e-15)."""
    plant = build_plant(REDUNDANT)
    m = plant.model
    assert m.nv == 3 and np.all(m.dof_armature == 0.0)
    arm = nominal_arm(ARM3, 1.0, plant.gravity)
    d = mujoco.MjData(m)
    jacp, jacr = np.zeros((3, 3)), np.zeros((3, 3))
    djacp, djacr = np.zeros((3, 3)), np.zeros((3, 3))
    full = np.zeros((3, 3))
    for q, dq in _random_states(3, 100, 8):
        d.qpos[:], d.qvel[:] = q, dq
        with no_control_callback():
            mujoco.mj_forward(m, d)
        M, C, G, x, H, dH = matrices(arm, q, dq)
        mujoco.mj_fullM(m, d, full)  # MuJoCo 4: from d's sparse M (qM before)
        _same(M, full, "M")
        _same(C @ dq + G, d.qfrc_bias, "C dq + G")
        mujoco.mj_jacSite(m, d, jacp, jacr, plant.tip_site)
        _same(H, jacp[[0, 2]], "H")
        mujoco.mj_jacDot(m, d, djacp, djacr, d.site_xpos[plant.tip_site], plant.tip_body)
        _same(dH, djacp[[0, 2]], "dH")
        _same(x, d.site_xpos[plant.tip_site][[0, 2]], "x")


def test_compiled_plant_arm_equals_the_nominal_arm() -> None:
    """The plant's truth lumped from the compiled MuJoCo model is the nominal arm Pinocchio reads
    (no payload, no armature): every constant to 1e-9."""
    plant = build_plant(REDUNDANT)
    truth, nominal = compiled_arm(plant), nominal_arm(ARM3, 1.0, plant.gravity)
    assert isinstance(truth, PlanarArm) and isinstance(nominal, PlanarArm)
    np.testing.assert_allclose(truth.consts, nominal.consts, rtol=1e-9, atol=1e-12)
    assert plant.lengths == pytest.approx((0.432, 0.432, 0.25), rel=1e-12)


ARMS2 = {
    "paper": lambda: nominal_arm(ARM, 1.0, GRAVITY),
    "scaled": lambda: nominal_arm(ARM, 1.37, GRAVITY),
    # every constant of the closed form non-trivial: inertias, armature, lever != length, a base offset
    "general": lambda: TwoLinkArm(m1=3.1, m2=1.7, lc1=0.21, lc2=0.37, l1=0.45, lt=0.52, a1=0.011, a2=0.023,
                                  r1=0.05, r2=0.07, g=9.81, x0=(0.13, -0.27)),
}  # fmt: skip


@pytest.mark.parametrize("name", list(ARMS2))
def test_n_link_recursion_with_two_links_is_the_closed_form(name: str) -> None:
    """planar_terms on planar_consts of a two-link arm's parameters equals two_link_terms on its
    closed-form constants, every term, to 1e-12 (measured: 3e-15)."""
    arm: TwoLinkArm = ARMS2[name]()
    k = planar_consts((arm.m1, arm.m2), (arm.lc1, arm.lc2), (arm.l1, arm.lt), (arm.a1, arm.a2),
                      (arm.r1, arm.r2), arm.g, arm.x0)  # fmt: skip
    for q, dq in _random_states(2, 200, 9):
        a, b = arm_kernel.terms_arrays(2), arm_kernel.terms_arrays(2)
        arm_kernel.two_link_terms(arm.consts, q, dq, *a)
        arm_kernel.planar_terms(k, q, dq, *b)
        for what, want, got in zip(("M", "C", "G", "x", "H", "dH"), a, b, strict=True):
            _same(got, want, what, rtol=1e-12)


# -- 2. the law against the oracle on the three-link arm ------------------------------


def law_scenario(gains: str, kind: str) -> Scenario:
    """The paper's gains on the three-link scene, or the redundant preset (on the ideal plant,
    4 s: the episodes' scenario, so one law serves both), with redundancy ``kind``."""
    if gains == "paper":
        return Scenario(model=str(SCENE3), redundancy=kind)
    return ideal(kind)


def test_the_starting_posture_is_the_tip_on_the_wall_link_3_level() -> None:
    """q_c of the redundancy references (the product's, which the oracle is given): Pinocchio puts
    the tip at (x1e, x2_start) there, link 3 level (1^T q_c = 0), elbow down."""
    model = load_pinocchio(ARM3, 1.0, GRAVITY)
    arm = PinocchioArm(model)
    for x2 in (0.0, 0.2, -0.3):
        s = REDUNDANT.with_overrides({"x2_start": x2})
        q_c = redundancy_of(s, nominal_arm(ARM3, 1.0, GRAVITY))[1]
        np.testing.assert_allclose(arm.terms(q_c, np.zeros(3)).x, [s.wall_x, x2], atol=1e-12)
        assert abs(float(np.sum(q_c))) < 1e-12 and q_c[1] > 0.0


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("gains", ["paper", "redundant"])
def test_law_equals_the_oracle_on_random_states(gains: str, kind: str) -> None:
    """Random q, dq, F, t and random W^, phi^ set into both, then one command and one adapt each,
    100 times: tau, r, h^, W^T zeta, the robust term, dq_r, ddq_r, dq_s, H- (dq - dq_s) and every
    other number of test_law's compare, to 1e-9 (measured: at most 3e-13, null_error); the
    redundancy reference does move r."""
    s = law_scenario(gains, kind)
    oracle, product = pair(s)
    assert product.ctrl.n == 3 and oracle.n == 3
    rng = np.random.default_rng(sum(map(ord, gains + kind)))
    singular = moved = 0
    for _ in range(100):
        b = random_step(rng, oracle, product)
        singular += bool(b["singular"])
        moved += bool(np.abs(b["dq_s"]).max() > 1e-3)
    assert singular < 25
    assert moved == (0 if kind == "hold" else 100)


@pytest.fixture(scope="module")
def episodes() -> Episodes:
    """The recorded 4 s episodes of the redundant preset on the ideal plant, by redundancy kind."""
    out = {}
    for kind in KINDS:
        res = run_episode(ideal(kind), record=True)
        assert res.metrics.status == "completed" and res.series["q"].shape == (4000, 3)
        out[kind] = res.series
    return out


@pytest.mark.parametrize("kind", KINDS)
def test_episode_commands_equal_the_oracle(episodes: Episodes, kind: str) -> None:
    """The first 0.5 s of each ideal-plant episode, re-evaluated by the oracle (on Pinocchio's
    terms) at the logged states, its own adaptive state, observer and stiffness estimate advanced
    by its own commands: the torque applied, r, h^, W^T zeta, the robust term, tau_e, dq_s, H- (dq -
    dq_s) and the scalars, to 1e-9."""
    e = episodes[kind]
    oracle, _ = pair(ideal(kind), "pinocchio")
    for k in range(500):
        t = float(e["t"][k])
        obs = Observation(t=t, q=e["q"][k], dq=e["qd"][k], force=np.array([e["measured"][k]]))
        a = oracle.command(obs)
        d = a.diagnostics
        _close(e["tau"][k], a.tau, f"applied tau at t = {t}", floor=1.0)
        for name in ("r", "h_hat", "nn_out", "robust", "tau_e", "dq_s", "null_error"):
            _close(e[name][k], getattr(d, name), f"{name} at t = {t}", floor=1.0)
        for name in ("beta_hat", "w_norm", "lyapunov", "sigma_min", "kappa"):
            _close(e[name][k], getattr(d, name), f"{name} at t = {t}")
        _close(e["force_used"][k], d.force_used[0], f"force_used at t = {t}")
        oracle.advance(a, DT)
    assert oracle.phi.any() and np.abs(oracle.W).max() > 0.0  # the bound and the network did adapt


# -- 3. the projections along episodes ------------------------------------------------


@pytest.fixture(scope="module")
def mujoco_episode() -> dict[str, np.ndarray]:
    """1 s of the redundant preset on MuJoCo (redundancy orient, so dq_s moves)."""
    res = run_episode(REDUNDANT.with_overrides({"duration": 1.0, "redundancy": "orient"}), record=True)
    assert res.metrics.status == "completed" and res.series["q"].shape == (1000, 3)
    return res.series


def _check_projections(e: dict[str, np.ndarray], s: Scenario, steps: int) -> None:
    """At every step: the product's H+ and H- (kernel.pseudo_inverse, at H recomputed from the
    logged q) have H- H+ = 0 and H H- = 0 to 1e-12 relative and equal the oracle's; the logged
    null_error is H- (qd - dq_s) of the row, the logged dq_s the oracle's reference at q."""
    arm = nominal_arm(ARM3, 1.0, GRAVITY)
    joint_ref = GradientReference.of(s.redundancy, s.centring_gain, redundancy_of(s, arm)[1])
    Hp, dHp, Hm = np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 3))
    for k in range(steps):
        q, qd, dq_s = e["q"][k], e["qd"][k], e["dq_s"][k]
        _M, _C, _G, _x, H, dH = matrices(arm, q, qd)
        smin, big = kernel.sigma_min(H)
        assert kernel.pseudo_inverse(H, dH, smin, big, s.singular_sigma, Hp, dHp, Hm) == 0.0  # exact
        scale = float(np.abs(Hm).max() * np.abs(Hp).max())
        assert np.abs(Hm @ Hp).max() <= 1e-12 * scale, k
        assert np.abs(H @ Hm).max() <= 1e-12 * float(np.abs(H).max() * np.abs(Hm).max()), k
        assert np.abs(Hm @ Hm - Hm).max() <= 1e-12, k  # a projector
        smin_o = oracle_sigma_min(H)
        mu, dmu2 = singular_damping(H, dH, smin_o, s.singular_sigma)
        want = jacobian_projections(H, dH, mu, dmu2)
        _same(Hp, want.H_pinv, f"H+ at step {k}")
        _same(Hm, want.H_null, f"H- at step {k}")
        _same(dHp, want.dH_pinv, f"d(H+) at step {k}")
        ds, _dds = joint_ref(q, qd)
        _same(dq_s, ds, f"dq_s at step {k}")
        v = qd - dq_s
        np.testing.assert_allclose(e["null_error"][k], want.H_null @ v, rtol=0.0,
                                   atol=1e-12 * max(1e-3, float(np.abs(v).max())), err_msg=f"step {k}")
        assert e["singular"][k] == 0.0


@pytest.mark.parametrize("kind", ["hold", "orient"])
def test_projections_along_the_ideal_episode(episodes: Episodes, kind: str) -> None:
    _check_projections(episodes[kind], ideal(kind), 1000)


def test_projections_along_the_mujoco_episode(mujoco_episode: dict[str, np.ndarray]) -> None:
    _check_projections(mujoco_episode, REDUNDANT.with_overrides({"duration": 1.0, "redundancy": "orient"}),
                       1000)


# -- 4. the scene ---------------------------------------------------------------------


def _elements(root: ET.Element) -> list[str]:
    """The scene's top-level elements (comments dropped by the parser), each canonicalised."""
    return [ET.canonicalize(ET.tostring(child, encoding="unicode"), strip_text=True) for child in root]


def test_scene3_is_scene_with_the_three_link_arm() -> None:
    """scene3.xml is scene.xml but for the arm it includes, the model's name and the header
    comment: the same world elements (wall, floor, lights, camera, contact pair, assets)."""
    a, b = ET.parse(SCENE).getroot(), ET.parse(SCENE3).getroot()
    assert (a.tag, b.tag) == ("mujoco", "mujoco")
    assert (a.get("model"), b.get("model")) == ("hfpc_scene", "hfpc_scene3")
    assert {k: v for k, v in a.attrib.items() if k != "model"} == {k: v for k, v in b.attrib.items()
                                                                   if k != "model"}  # fmt: skip
    ea, eb = _elements(a), _elements(b)
    assert len(ea) == len(eb)
    diff = [(x, y) for x, y in zip(ea, eb, strict=True) if x != y]
    assert diff == [('<include file="arm.xml"></include>', '<include file="arm3.xml"></include>')]
    # as text: past the header comment, only the model's line and the include line differ
    header = re.compile(r"\A\s*<!--.*?-->\s*", re.S)
    body = [header.sub("", p.read_text()).splitlines() for p in (SCENE, SCENE3)]
    changed = [line for line in difflib.unified_diff(*body, lineterm="", n=0)
               if line[:1] in "+-" and not line.startswith(("+++", "---"))]  # fmt: skip
    assert changed == ['-<mujoco model="hfpc_scene">', '-  <include file="arm.xml"/>',
                       '+<mujoco model="hfpc_scene3">', '+  <include file="arm3.xml"/>']  # fmt: skip
    # and the compiled worlds agree: the same wall, camera and contact pair
    pa, pb = build_plant(Scenario()), build_plant(REDUNDANT)
    for attr in ("geom_pos", "geom_size"):
        np.testing.assert_array_equal(getattr(pa.model, attr)[pa.wall_geom],
                                      getattr(pb.model, attr)[pb.wall_geom])  # fmt: skip
    np.testing.assert_array_equal(pa.model.cam_pos, pb.model.cam_pos)
    assert pa.model.npair == pb.model.npair == 1


# -- 5. the preset's claims -----------------------------------------------------------


def _late_rms(e: dict[str, np.ndarray], values: np.ndarray) -> float:
    late = e["t"] >= LATE
    v = values[late]
    return float(np.sqrt(np.mean(v * v if v.ndim == 1 else np.sum(v * v, axis=1))))


def test_the_redundant_preset_tracks_and_holds_the_self_motion(episodes: Episodes) -> None:
    """Redundancy hold on the ideal plant, t >= 2 s of 4 s: force error RMS 0.031 N, x2 error RMS
    3.4e-6 m, RMS |H- (dq - dq_s)| 2.9e-4 rad/s (measured; the whole episode's is 5.6e-3, the
    self-motion excited while x2s moves fast)."""
    e = episodes["hold"]
    assert _late_rms(e, e["force_error"]) <= 0.1
    assert _late_rms(e, e["x"][:, 1] - e["x_des"][:, 1]) <= 1e-4
    assert _late_rms(e, e["null_error"]) <= 1e-3
    np.testing.assert_array_equal(e["dq_s"], 0.0)


def test_orient_holds_the_tool_angle(episodes: Episodes) -> None:
    """RMS of the last link's angle 1^T (q - q_c) over t >= 2 s: hold 0.70 rad (the self-motion
    drifts with the task), orient at the default k_c = 1 1/s 0.30 rad (a factor 2.35: the descent
    along 1 is projected by H-, 1^T H- 1 ~ 0.3-0.6 on the path), at k_c = 5 1/s 0.029 rad (a
    factor 24); the force and x2 still track (measured)."""
    hold = _late_rms(episodes["hold"], episodes["hold"]["tool_angle"])
    orient = _late_rms(episodes["orient"], episodes["orient"]["tool_angle"])
    assert hold > 0.5
    assert orient < hold / 2.0
    strong = run_episode(ideal("orient", centring_gain=5.0), record=True).series
    tilt = _late_rms(strong, strong["tool_angle"])
    assert tilt < hold / 12.0
    assert _late_rms(strong, strong["force_error"]) <= 0.1
    assert _late_rms(strong, strong["x"][:, 1] - strong["x_des"][:, 1]) <= 1e-4


def test_centre_reduces_the_centring_measure(episodes: Episodes) -> None:
    """Redundancy centre descends |q - q_c|^2 / 2: its late mean is below hold's."""
    hold, centre = episodes["hold"], episodes["centre"]
    late = hold["t"] >= LATE
    h, c = float(np.mean(hold["centring"][late])), float(np.mean(centre["centring"][late]))
    assert c < h, (c, h)


def test_the_two_link_arms_null_space_is_zero() -> None:
    """On the square arm H- = 0: null_error is exactly 0 at every step of the learning preset
    (ideal plant, 0.5 s), whatever the redundancy setting; a two-link command has two values a
    joint field, and its row for the step the unused third slot 0."""
    for kind in ("hold", "orient"):
        s = preset("learning").with_overrides({"plant": "ideal", "duration": 0.5, "redundancy": kind})
        res = run_episode(s, record=True)
        assert res.metrics.status == "completed" and res.series["null_error"].shape == (500, 2)
        np.testing.assert_array_equal(res.series["null_error"], 0.0)
    ctrl = Controller(preset("learning"), nominal_arm(ARM, 1.0, GRAVITY))
    row = ctrl.command(0.3, np.array([0.2, 1.1]), np.array([0.5, -0.4]), 15.0)
    np.testing.assert_array_equal(row["null_error"], 0.0)
    assert row["q"].shape == row["tau"].shape == (2,)
    full = record.pad(row, 2).view(record.ROW)[0]
    assert full["q"][2] == 0.0 and full["tau"][2] == 0.0 and list(full["tau"][:2]) == list(row["tau"])
