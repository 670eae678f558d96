"""Facts about MuJoCo 4.0.1 and Pinocchio 4.1 that hfpc relies on, each checked here: the
MuJoCo 4 API changes, where the control callback runs, the touch sensor's one-step delay
and what it sees, Pinocchio's MJCF reader and gravity."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from helpers import new_data
from hfpc.model.files import ARM, SCENE
from hfpc.model.plant import Plant

SENSOR_XML = """
<mujoco>
  <option timestep="0.001"/>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <body name="ball" pos="0 0 0.1">
      <freejoint/>
      <geom name="ball" type="sphere" size="0.1" mass="1"/>
      <site name="big" type="sphere" size="0.2"/>
      <site name="small" type="sphere" pos="0 0 0.1" size="0.01"/>
    </body>
  </worldbody>
  <sensor>
    <touch name="big" site="big"/>
    <touch name="small" site="small"/>
  </sensor>
</mujoco>
"""


def test_mujoco_version_and_api_changes() -> None:
    assert mujoco.__version__ == "4.0.1"
    m = mujoco.MjModel.from_xml_path(str(SCENE))
    d = mujoco.MjData(m)
    assert not hasattr(d, "qM") and hasattr(d, "M")  # qM is gone; M is the CSR lower triangle
    mujoco.mj_forward(m, d)
    full = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, full)  # new argument order (m, d, dst)
    assert d.M.size == m.nv * (m.nv + 1) // 2  # 2x2 lower triangle: 3 entries
    assert full[1, 0] == pytest.approx(full[0, 1]) and full[0, 0] > 0


def _count_calls(plant: Plant, integrator: int) -> dict[str, int]:
    m = plant.model
    m.opt.integrator = integrator
    d = new_data(plant)
    calls = {"n": 0}

    def cb(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        calls["n"] += 1

    mujoco.set_mjcb_control(cb)
    try:
        out = {}
        mujoco.mj_forward(m, d)
        out["mj_forward"] = calls["n"]
        calls["n"] = 0
        mujoco.mj_step1(m, d)
        out["mj_step1"] = calls["n"]
        calls["n"] = 0
        mujoco.mj_step(m, d)
        out["mj_step"] = calls["n"]
    finally:
        mujoco.set_mjcb_control(None)
        m.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    return out


def test_control_callback_runs_in_forward_step1_and_four_times_with_rk4(plant: Plant) -> None:
    euler = _count_calls(plant, mujoco.mjtIntegrator.mjINT_EULER)
    assert euler == {"mj_forward": 1, "mj_step1": 1, "mj_step": 1}
    rk4 = _count_calls(plant, mujoco.mjtIntegrator.mjINT_RK4)
    assert rk4["mj_step"] == 4


def test_exception_in_callback_propagates_and_step_does_not_advance(plant: Plant) -> None:
    m = plant.model
    d = new_data(plant)

    def boom(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        raise RuntimeError("boom")

    mujoco.set_mjcb_control(boom)
    try:
        with pytest.raises(RuntimeError, match="boom"):
            mujoco.mj_step(m, d)
    finally:
        mujoco.set_mjcb_control(None)
    assert d.time == 0.0


def test_touch_sensor_in_callback_is_one_step_old() -> None:
    m = mujoco.MjModel.from_xml_string(SENSOR_XML)
    d = mujoco.MjData(m)
    seen: list[float] = []

    def cb(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        seen.append(float(data.sensordata[0]))

    after: list[float] = []
    mujoco.set_mjcb_control(cb)
    try:
        for _ in range(300):
            mujoco.mj_step(m, d)
            after.append(float(d.sensordata[0]))
    finally:
        mujoco.set_mjcb_control(None)
    assert max(after) > 5.0  # the ball rests on the floor: ~9.81 N
    np.testing.assert_array_equal(seen[1:], after[:-1])  # the callback sees the previous step's value


def test_touch_site_must_enclose_the_contact() -> None:
    m = mujoco.MjModel.from_xml_string(SENSOR_XML)
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d, 500)
    big, small = d.sensordata
    assert big == pytest.approx(9.81, rel=0.05)  # encloses the contact point at the ball's bottom
    assert small == 0.0  # a site at the top of the ball sees nothing


def test_pinocchio_reader_keeps_its_own_gravity() -> None:
    assert pin.__version__.startswith("4.1")
    raw = pin.buildModelFromMJCF(str(ARM))
    assert raw.gravity.linear[2] == pytest.approx(-9.81)  # not the MJCF's 9.8: hfpc copies it
    assert raw.nq == 2 and raw.existFrame("tip")
    np.testing.assert_allclose(raw.damping, [5.3, 2.4])  # read, but in no dynamics term
