"""Helpers shared by tests (not fixtures): the static press on the wall."""

from __future__ import annotations

import mujoco
import numpy as np

from hfpc.dynamics import two_link_ik
from hfpc.plant.model import Plant

X1E = 0.61
"""Where the tip point touches the wall [m]."""


def press(plant: Plant, force: float, height: float, seconds: float = 2.0) -> tuple[float, float]:
    """Hold the tip at x2 = height and push with ``force`` [N] along +x1 until at rest.

    Returns (penetration [m], sensed force [N]) at the end. The push is a pure
    task-space force through qfrc_applied; gravity is compensated exactly.
    """
    m = plant.model
    data = plant.new_data()
    data.qpos[:] = two_link_ik((X1E, height))
    mujoco.mj_forward(m, data)
    jac = np.zeros((3, m.nv))
    for _ in range(int(seconds / m.opt.timestep)):
        mujoco.mj_jacSite(m, data, jac, None, plant.tip_site)
        tip = data.site_xpos[plant.tip_site]
        vel = jac @ data.qvel
        fz = 3000.0 * (height - tip[2]) - 150.0 * vel[2]
        fx = force - 150.0 * vel[0]  # damping only: no force at rest
        data.qfrc_applied[:] = jac.T @ np.array([fx, 0.0, fz]) + data.qfrc_bias
        mujoco.mj_step(m, data)
    mujoco.mj_forward(m, data)
    return float(data.site_xpos[plant.tip_site][0] - X1E), float(data.sensordata[plant.touch_adr])
