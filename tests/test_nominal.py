"""Pinocchio's nominal model against MuJoCo and the analytic point-mass arm."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from hfpc.dynamics import PointMassArm, two_link_ik
from hfpc.errors import ConfigError, ModelError
from hfpc.nominal import NominalParams, PinocchioArm
from hfpc.plant import Plant

ROT_INERTIA = 1e-6  # kg m^2, each link's (negligible) inertia about its mass point in the MJCF


def _random_states(n: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [(rng.uniform(-np.pi, np.pi, 2), rng.uniform(-4.0, 4.0, 2)) for _ in range(n)]


def test_gravity_copied_from_mujoco(nominal: PinocchioArm) -> None:
    assert np.allclose(nominal.model.gravity.linear, [0.0, 0.0, -9.8])  # not Pinocchio's 9.81


def test_given_gravity_is_used_and_checked() -> None:
    """make_sim hands the compiled plant's gravity over (no second compile): the same vector
    as reading the file; a given one is used as is; a malformed one is refused."""
    from hfpc.scenario import Scenario
    from hfpc.sim.factory import make_sim

    sim = make_sim(Scenario(duration=0.01), fast=False)
    ctrl = sim.controller
    assert isinstance(ctrl.dynamics, PinocchioArm)
    assert np.array_equal(ctrl.dynamics.model.gravity.linear, PinocchioArm().model.gravity.linear)
    moon = PinocchioArm(NominalParams(gravity=(0.0, 0.0, -1.62)))
    assert np.array_equal(moon.model.gravity.linear, [0.0, 0.0, -1.62])
    for bad in ((0.0, -9.8), (0.0, 0.0, float("nan"))):
        with pytest.raises(ConfigError, match="gravity must be 3 finite numbers"):
            NominalParams(gravity=bad)  # type: ignore[arg-type]


def test_pinocchio_equals_mujoco(plant: Plant, nominal: PinocchioArm) -> None:
    m = plant.model
    d = mujoco.MjData(m)
    full_m = np.zeros((2, 2))
    jac = np.zeros((3, 2))
    jac_dot = np.zeros((3, 2))
    for q, dq in _random_states(100):
        t = nominal.terms(q, dq)
        d.qpos[:], d.qvel[:] = q, dq
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, full_m)
        mujoco.mj_jacSite(m, d, jac, None, plant.tip_site)
        mujoco.mj_jacDot(m, d, jac_dot, None, d.site_xpos[plant.tip_site], plant.tip_body)
        np.testing.assert_allclose(t.M, full_m, rtol=0, atol=1e-9)
        np.testing.assert_allclose(t.C @ dq + t.G, d.qfrc_bias, rtol=0, atol=1e-9)
        np.testing.assert_allclose(t.H, jac[[0, 2]], rtol=0, atol=1e-9)
        np.testing.assert_allclose(t.dH, jac_dot[[0, 2]], rtol=0, atol=1e-9)
        np.testing.assert_allclose(t.x, d.site_xpos[plant.tip_site][[0, 2]], rtol=0, atol=1e-12)


def test_pinocchio_equals_point_mass_formulas(nominal: PinocchioArm) -> None:
    """NOTES.md's closed forms (plus the MJCF's 1e-6 kg m^2 link inertias)."""
    m1, m2, l1, l2, g = 15.61, 11.36, 0.432, 0.432, 9.8
    arm = PointMassArm()
    for q, dq in _random_states(100, seed=1):
        c2 = np.cos(q[1])
        m11 = (m1 + m2) * l1**2 + m2 * l2**2 + 2 * m2 * l1 * l2 * c2
        m12 = m2 * l2**2 + m2 * l1 * l2 * c2
        closed = np.array([[m11, m12], [m12, m2 * l2**2]])
        rot = ROT_INERTIA * np.array([[2.0, 1.0], [1.0, 1.0]])
        gq = np.array(
            [
                (m1 + m2) * g * l1 * np.cos(q[0]) + m2 * g * l2 * np.cos(q[0] + q[1]),
                m2 * g * l2 * np.cos(q[0] + q[1]),
            ]
        )
        t = nominal.terms(q, dq)
        a = arm.terms(q, dq)
        np.testing.assert_allclose(t.M, closed + rot, atol=1e-9)
        np.testing.assert_allclose(a.M, closed, atol=1e-9)
        np.testing.assert_allclose(t.G, gq, atol=1e-9)
        np.testing.assert_allclose(a.G, gq, atol=1e-9)
        np.testing.assert_allclose(t.C @ dq, a.C @ dq, atol=1e-9)  # rotational inertia adds none
        np.testing.assert_allclose(t.H, a.H, atol=1e-9)
        np.testing.assert_allclose(t.dH, a.dH, atol=1e-9)


@pytest.mark.parametrize("scale", [0.5, 0.8, 1.3])
def test_mass_scale_scales_belief(nominal: PinocchioArm, scale: float) -> None:
    scaled = PinocchioArm(NominalParams(mass_scale=scale))
    for q, dq in _random_states(10, seed=2):
        a, b = nominal.terms(q, dq), scaled.terms(q, dq)
        np.testing.assert_allclose(b.M, scale * a.M, rtol=1e-12)
        np.testing.assert_allclose(b.G, scale * a.G, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(b.C, scale * a.C, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(b.H, a.H)  # kinematics unchanged


def test_property_1_mass_matrix_spd(nominal: PinocchioArm) -> None:
    for q, dq in _random_states(200, seed=3):
        m = nominal.terms(q, dq).M
        np.testing.assert_allclose(m, m.T, atol=1e-14)
        assert np.linalg.eigvalsh(m).min() > 0.0


def test_property_2_dm_minus_2c_skew(nominal: PinocchioArm) -> None:
    eps = 1e-6
    for q, dq in _random_states(100, seed=4):
        dm = (nominal.terms(q + eps * dq, dq).M - nominal.terms(q - eps * dq, dq).M) / (2 * eps)
        s = dm - 2.0 * nominal.terms(q, dq).C
        scale = max(1.0, float(np.abs(dm).max()))
        np.testing.assert_allclose(s + s.T, 0.0, atol=1e-7 * scale)


def test_ik_reaches_wall_and_rejects_unreachable() -> None:
    arm = PointMassArm()
    for h in (-0.3, 0.0, 0.5):
        q = two_link_ik((0.61, h))
        np.testing.assert_allclose(arm.terms(q, np.zeros(2)).x, [0.61, h], atol=1e-12)
    with pytest.raises(ConfigError, match="reachable workspace"):
        two_link_ik((0.61, 0.9))


def test_bad_nominal_inputs(tmp_path) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ConfigError, match="mass_scale"):
        NominalParams(mass_scale=0.0)
    with pytest.raises(ModelError, match="not found"):
        PinocchioArm(NominalParams(model_path=tmp_path / "missing.xml"))
