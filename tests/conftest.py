"""Shared fixtures: compiled plants and nominal models are cached per session."""

from __future__ import annotations

import mujoco
import pytest

from hfpc.model.arm import TwoLinkArm
from hfpc.model.plant import Plant, build_plant
from hfpc.presets import preset
from hfpc.sim.build import nominal as nominal_of


@pytest.fixture(scope="session")
def plant() -> Plant:
    """The paper's plant: kappa = 1e4 N/m, no wall damping, 1 ms step."""
    return build_plant(preset("paper"))


@pytest.fixture(scope="session")
def nominal(plant: Plant) -> TwoLinkArm:
    """The controller's exact nominal arm (mass scale 1), read from Pinocchio."""
    return nominal_of(preset("paper"), plant)


@pytest.fixture(autouse=True)
def _restore_mjcb_control():  # type: ignore[no-untyped-def]
    """mujoco.set_mjcb_control is process-global: every test leaves it as it found it."""
    before = mujoco.get_mjcb_control()
    yield
    after = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(before)
    assert after is before, "a test left a MuJoCo control callback installed"
