"""Shared fixtures: compiled plants and nominal models are cached per session; with CI=true
a test that skips fails instead (:func:`pytest_runtest_makereport`)."""

from __future__ import annotations

from collections.abc import Generator
from typing import Any

import mujoco
import pytest

from helpers import on_ci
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


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Generator[None, Any, None]:
    """With CI=true no test skips silently: CI provides everything the suite needs (.ci/run),
    so a skip there, from whatever test, fixture or library call, is reported as a failure."""
    outcome = yield
    report = outcome.get_result()
    if on_ci() and report.skipped and not hasattr(report, "wasxfail"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else str(report.longrepr)
        report.outcome = "failed"
        report.longrepr = f"CI=true but {item.nodeid} skipped: {reason}"
