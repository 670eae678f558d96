"""The nominal model against MuJoCo and the analytic point-mass arm: Pinocchio's terms (through
the oracle) and the closed form the controller evaluates (TwoLinkArm, read from Pinocchio)."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from helpers import PAPER_ARM, closed_form_terms, new_data
from hfpc.errors import ConfigError, ModelError
from hfpc.model.arm import TwoLinkArm
from hfpc.model.files import ARM
from hfpc.model.nominal import load_pinocchio, nominal_arm
from hfpc.model.plant import Plant
from hfpc.scenario import Scenario
from hfpc.sim.build import make_sim
from oracle import PinocchioArm, PlanarArm, PointMassArm

ROT_INERTIA = 1e-6  # kg m^2, each link's (negligible) inertia about its mass point in the MJCF


def _random_states(n: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, 2), rng.uniform(-4.0, 4.0, 2)) for _ in range(n)]


@pytest.fixture(scope="module")
def pinocchio_arm(plant: Plant) -> PinocchioArm:
    """Pinocchio's terms of the arm file, mass scale 1, with the plant's gravity."""
    return PinocchioArm(load_pinocchio(ARM, 1.0, plant.gravity))


def test_gravity_copied_from_mujoco(plant: Plant, nominal: TwoLinkArm, pinocchio_arm: PinocchioArm) -> None:
    assert plant.gravity == (0.0, 0.0, -9.8)
    assert np.allclose(pinocchio_arm.model.gravity.linear, [0.0, 0.0, -9.8])  # not Pinocchio's 9.81
    assert nominal.g == 9.8


def test_given_gravity_is_used() -> None:
    """make_sim hands the compiled plant's gravity over: the controller's arm (the constants
    its compiled law reads) is the one read with it; a given gravity is used as is."""
    sim = make_sim(Scenario(duration=0.01))
    np.testing.assert_array_equal(sim.blob["arm"], nominal_arm(ARM, 1.0, (0.0, 0.0, -9.8)).consts)
    moon_arm = nominal_arm(ARM, 1.0, (0.0, 0.0, -1.62))
    assert not np.array_equal(sim.blob["arm"], moon_arm.consts)  # gravity is in the constants
    moon = load_pinocchio(ARM, 1.0, (0.0, 0.0, -1.62))
    assert np.array_equal(moon.gravity.linear, [0.0, 0.0, -1.62])
    assert moon_arm.g == 1.62


def test_pinocchio_equals_mujoco(plant: Plant, nominal: TwoLinkArm, pinocchio_arm: PinocchioArm) -> None:
    m = plant.model
    d = new_data(plant)
    full_m = np.zeros((2, 2))
    jac = np.zeros((3, 2))
    jac_dot = np.zeros((3, 2))
    for q, dq in _random_states(100):
        d.qpos[:], d.qvel[:] = q, dq
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, full_m)
        mujoco.mj_jacSite(m, d, jac, None, plant.tip_site)
        mujoco.mj_jacDot(m, d, jac_dot, None, d.site_xpos[plant.tip_site], plant.tip_body)
        for t in (pinocchio_arm.terms(q, dq), closed_form_terms(nominal, q, dq)):
            np.testing.assert_allclose(t.M, full_m, rtol=0, atol=1e-9)
            np.testing.assert_allclose(t.C @ dq + t.G, d.qfrc_bias, rtol=0, atol=1e-9)
            np.testing.assert_allclose(t.H, jac[[0, 2]], rtol=0, atol=1e-9)
            np.testing.assert_allclose(t.dH, jac_dot[[0, 2]], rtol=0, atol=1e-9)
            np.testing.assert_allclose(t.x, d.site_xpos[plant.tip_site][[0, 2]], rtol=0, atol=1e-12)


def test_pinocchio_equals_point_mass_formulas(nominal: TwoLinkArm, pinocchio_arm: PinocchioArm) -> None:
    """The paper arm's closed forms (point masses at the link ends, ref. [15]):
    M11 = (m1 + m2) l1^2 + m2 l2^2 + 2 m2 l1 l2 c2, M12 = m2 l2^2 + m2 l1 l2 c2, M22 = m2 l2^2,
    G1 = (m1 + m2) g l1 c1 + m2 g l2 c12, G2 = m2 g l2 c12; the MJCF adds 1e-6 kg m^2 per link
    about its mass point, which shows in M only."""
    m1, m2, l1, l2, g = 15.61, 11.36, 0.432, 0.432, 9.8
    arm = PointMassArm()
    for q, dq in _random_states(100, seed=1):
        c2 = np.cos(q[1])
        m11 = (m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2
        m12 = m2 * l2**2 + m2 * l1 * l2 * c2
        formula = np.array([[m11, m12], [m12, m2 * l2**2]])
        rot = ROT_INERTIA * np.array([[2.0, 1.0], [1.0, 1.0]])
        gq = np.array(
            [
                (m1 + m2) * g * l1 * np.cos(q[0]) + m2 * g * l2 * np.cos(q[0] + q[1]),
                m2 * g * l2 * np.cos(q[0] + q[1]),
            ]
        )
        a = arm.terms(q, dq)
        for t in (pinocchio_arm.terms(q, dq), closed_form_terms(nominal, q, dq)):
            np.testing.assert_allclose(t.M, formula + rot, atol=1e-9)
            np.testing.assert_allclose(t.G, gq, atol=1e-9)
            np.testing.assert_allclose(t.C @ dq, a.C @ dq, atol=1e-9)  # rotational inertia adds none
            np.testing.assert_allclose(t.H, a.H, atol=1e-9)
            np.testing.assert_allclose(t.dH, a.dH, atol=1e-9)
        for t in (a, closed_form_terms(PAPER_ARM, q, dq)):  # the point-mass arm itself
            np.testing.assert_allclose(t.M, formula, atol=1e-9)
            np.testing.assert_allclose(t.G, gq, atol=1e-9)


@pytest.mark.parametrize("scale", [0.5, 0.8, 1.3])
def test_mass_scale_scales_belief(plant: Plant, nominal: TwoLinkArm, pinocchio_arm: PinocchioArm,
                                  scale: float) -> None:  # fmt: skip
    scaled = PinocchioArm(load_pinocchio(ARM, scale, plant.gravity))
    scaled_arm = nominal_arm(ARM, scale, plant.gravity)
    for q, dq in _random_states(10, seed=2):
        pairs = ((pinocchio_arm.terms(q, dq), scaled.terms(q, dq)),
                 (closed_form_terms(nominal, q, dq), closed_form_terms(scaled_arm, q, dq)))  # fmt: skip
        for a, b in pairs:
            np.testing.assert_allclose(b.M, scale * a.M, rtol=1e-12)
            np.testing.assert_allclose(b.G, scale * a.G, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(b.C, scale * a.C, rtol=1e-12, atol=1e-12)
            np.testing.assert_allclose(b.H, a.H)  # kinematics unchanged


def test_property_1_mass_matrix_spd(nominal: TwoLinkArm, pinocchio_arm: PinocchioArm) -> None:
    for q, dq in _random_states(200, seed=3):
        for m in (pinocchio_arm.terms(q, dq).M, closed_form_terms(nominal, q, dq).M):
            np.testing.assert_allclose(m, m.T, atol=1e-14)
            assert np.linalg.eigvalsh(m).min() > 0.0


def test_property_2_dm_minus_2c_skew(nominal: TwoLinkArm, pinocchio_arm: PinocchioArm) -> None:
    eps = 1e-6
    for terms in (pinocchio_arm.terms, lambda q, dq: closed_form_terms(nominal, q, dq)):
        for q, dq in _random_states(100, seed=4):
            dm = (terms(q + eps * dq, dq).M - terms(q - eps * dq, dq).M) / (2 * eps)
            s = dm - 2.0 * terms(q, dq).C
            scale = max(1.0, float(np.abs(dm).max()))
            np.testing.assert_allclose(s + s.T, 0.0, atol=1e-7 * scale)


def test_ik_reaches_wall_and_rejects_unreachable() -> None:
    arm = PointMassArm()
    for h in (-0.3, 0.0, 0.5):
        q = np.array(PAPER_ARM.inverse_kinematics(0.61, h))
        np.testing.assert_allclose(arm.terms(q, np.zeros(2)).x, [0.61, h], atol=1e-12)
        np.testing.assert_allclose(PAPER_ARM.tip(*q), [0.61, h], atol=1e-12)
        assert q[1] > 0.0  # elbow down
    with pytest.raises(ConfigError, match="reachable workspace"):
        PAPER_ARM.inverse_kinematics(0.61, 0.9)


def test_bad_nominal_inputs(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="mass_scale"):
        Scenario(mass_scale=0.0)
    with pytest.raises(ModelError, match="not found"):
        load_pinocchio(tmp_path / "missing.xml", 1.0, (0.0, 0.0, -9.8))
    with pytest.raises(ModelError, match="not found"):
        nominal_arm(tmp_path / "missing.xml", 1.0, (0.0, 0.0, -9.8))


def test_oracle_planar_arm_is_a_consistent_rigid_body_model() -> None:
    """The oracle's general planar arm (three links, offset mass points, inertias, armature):
    its analytic dM/dq equals central differences of M, dM/dt - 2 C is skew (C from the
    Christoffel symbols), G = dV/dq of V = sum m_k g x2_k, and H, dH are dx/dq and dH/dt."""
    arm = PlanarArm(masses=(4.0, 3.0, 2.0), lengths=(0.4, 0.35, 0.3), com=(0.2, 0.15, 0.3),
                    inertias=(0.01, 0.02, 0.005), armature=(0.1, 0.05, 0.0), gravity=9.8,
                    base=(0.1, -0.2))  # fmt: skip
    rng = np.random.default_rng(6)
    eps = 1e-6
    for _ in range(20):
        q, dq = rng.uniform(-np.pi, np.pi, 3), rng.uniform(-3.0, 3.0, 3)
        T = arm.terms(q, dq)
        M, dM = arm.inertia_and_derivative(q)
        np.testing.assert_allclose(M, T.M)
        assert np.linalg.eigvalsh(M).min() > 0.0
        for k in range(3):
            e = eps * np.eye(3)[k]
            fd = (arm.inertia_and_derivative(q + e)[0] - arm.inertia_and_derivative(q - e)[0]) / (2 * eps)
            np.testing.assert_allclose(dM[k], fd, atol=1e-8)

            def potential(qq: np.ndarray) -> float:
                return sum(9.8 * m * arm.point(qq, i)[0][1] for i, m in enumerate(arm.masses))

            assert T.G[k] == pytest.approx((potential(q + e) - potential(q - e)) / (2 * eps), abs=1e-7)
            x_fd = (arm.terms(q + e, dq).x - arm.terms(q - e, dq).x) / (2 * eps)
            np.testing.assert_allclose(T.H[:, k], x_fd, atol=1e-8)
        s = np.einsum("kij,k->ij", dM, dq) - 2.0 * T.C
        np.testing.assert_allclose(s + s.T, 0.0, atol=1e-12)
        dH_fd = (arm.terms(q + eps * dq, dq).H - arm.terms(q - eps * dq, dq).H) / (2 * eps)
        np.testing.assert_allclose(T.dH, dH_fd, atol=1e-7)
        np.testing.assert_allclose(T.x, arm.positions(q)[-1], atol=1e-15)
