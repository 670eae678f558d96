"""The MJCF and the wall: compiles cleanly, and the wall is the paper's spring in N/m."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from helpers import X1E, new_data, press
from hfpc.model.contact import IMPEDANCE, virtual_mass
from hfpc.model.files import ARM, SCENE
from hfpc.model.plant import Plant, build_plant, no_control_callback
from hfpc.presets import preset
from hfpc.scenario import Scenario
from hfpc.sim.build import nominal

MODELS = [SCENE, ARM]


@pytest.mark.parametrize("path", MODELS, ids=[p.name for p in MODELS])
def test_every_model_compiles_and_steps_without_warning(path: Path) -> None:
    with no_control_callback():
        model = mujoco.MjModel.from_xml_path(str(path))
        data = mujoco.MjData(model)
        mujoco.mj_step(model, data, int(round(1.0 / model.opt.timestep)))
    counts = {mujoco.mjtWarning(i).name: int(data.warning[i].number) for i in range(len(data.warning))}
    assert not any(counts.values()), counts
    assert np.all(np.isfinite(data.qpos))


def test_model_matches_section_5(plant: Plant) -> None:
    m = plant.model
    assert m.nu == 2 and m.nv == 2
    assert np.allclose(m.opt.gravity, [0, 0, -9.8])
    assert np.allclose(m.body_mass[1:], [15.61, 11.36])
    assert np.allclose(m.dof_damping, [5.3, 2.4])
    data = new_data(plant)  # home keyframe: at rest, tip on the wall at x2 = 0
    assert np.allclose(data.site_xpos[plant.tip_site][[0, 2]], [X1E, 0.0], atol=1e-5)
    assert np.allclose(data.qvel, 0)
    # visual geoms never collide; the only contact is the explicit pair
    assert not np.any(m.geom_contype) and not np.any(m.geom_conaffinity)
    assert m.npair == 1 and m.pair_dim[0] == 1  # frictionless


def test_solref_set_from_newton_per_metre() -> None:
    plant = build_plant(Scenario(wall_stiffness=2.5e4, wall_damping=40.0))
    a = plant.inv_weight
    d = IMPEDANCE
    assert plant.model.pair_solref[0] == pytest.approx([-2.5e4 * (1 - d) * a, -40.0 * (1 - d) * a])
    assert plant.model.pair_solimp[0][:2] == pytest.approx([d, d])
    assert 'solref="' in plant.xml  # the exported MJCF carries the edit


@pytest.mark.parametrize("kappa", [2e3, 1e4, 5e4])
def test_static_press_slope_is_kappa(kappa: float) -> None:
    plant = build_plant(Scenario(wall_stiffness=kappa))
    for height in (-0.1, 0.0, 0.3):
        forces = np.array([5.0, 20.0, 40.0])
        pen, sensed = np.array([press(plant, f, height) for f in forces]).T
        slope = np.polyfit(pen, sensed, 1)[0]
        assert slope == pytest.approx(kappa, rel=0.02), (height, slope)
        assert sensed == pytest.approx(forces, rel=0.01), (height, sensed)


def test_wall_is_a_spring_in_motion() -> None:
    """Time-varying push while sliding: sensed force = kappa pen + c pen_rate within 2 % RMS."""
    kappa, c = 1e4, 50.0
    plant = build_plant(Scenario(wall_stiffness=kappa, wall_damping=c))
    m = plant.model
    data = new_data(plant)
    jac = np.zeros((3, m.nv))
    resid, forces = [], []
    for k in range(4000):
        t = k * m.opt.timestep
        mujoco.mj_forward(m, data)  # kinematics and velocities of the state mj_step will use
        mujoco.mj_jacSite(m, data, jac, None, plant.tip_site)
        tip = data.site_xpos[plant.tip_site].copy()
        vel = jac @ data.qvel
        z_ref = 0.25 * np.sin(1.5 * t)
        fz = 3000.0 * (z_ref - tip[2]) + 150.0 * (0.375 * np.cos(1.5 * t) - vel[2])
        fx = 20.0 + 12.0 * np.sin(7.0 * t)
        data.qfrc_applied[:] = jac.T @ np.array([fx, 0.0, fz]) + data.qfrc_bias
        mujoco.mj_step(m, data)
        pen = tip[0] - X1E
        if t > 0.5 and pen > 0:
            sensed = data.sensordata[plant.touch_adr]  # computed at the pre-step state
            resid.append(sensed - kappa * pen - c * vel[0])
            forces.append(sensed)
    assert len(forces) > 3000  # stayed in contact while sliding
    rms_f = np.sqrt(np.mean(np.square(forces)))
    ratio = np.sqrt(np.mean(np.square(resid))) / rms_f
    assert ratio <= 0.02, ratio


def test_default_impedance_would_not_be_a_spring(plant: Plant) -> None:
    """The reason for the small impedance: MuJoCo's usual d = 0.9 adds kilograms of virtual mass."""
    assert virtual_mass(plant.inv_weight) < 0.01  # kg
    assert virtual_mass(plant.inv_weight, 0.9) > 100.0


def test_payload_changes_plant_only(plant: Plant) -> None:
    s = preset("paper").with_overrides({"payload": 2.0})
    heavy = build_plant(s)
    assert heavy.model.body_mass.sum() == pytest.approx(15.61 + 11.36 + 2.0)
    assert "payload" in heavy.xml
    assert nominal(s, heavy) == nominal(preset("paper"), plant)  # the controller does not know it


def test_the_models_are_the_repositorys_top_level_files_kept_once() -> None:
    """In a checkout (an editable install) the package reads models/ itself, and git holds
    one copy of each MJCF file; the wheel's copy is proven by .ci/run's wheel check."""
    import subprocess

    root = Path(__file__).resolve().parents[1]
    assert SCENE == root / "models" / "scene.xml" and ARM == root / "models" / "arm.xml"
    if not (root / ".git").exists():
        pytest.skip("not a git checkout")
    tracked = subprocess.run(["git", "-C", str(root), "ls-files", "*.xml"], capture_output=True, text=True,
                             check=True).stdout.split()
    assert sorted(Path(p).name for p in tracked if Path(p).name in ("arm.xml", "scene.xml")) == [
        "arm.xml", "scene.xml"], tracked
