"""Helpers shared by tests (not fixtures): the static press on the wall, a made-up episode."""

from __future__ import annotations

import mujoco
import numpy as np

from hfpc.dynamics import two_link_ik
from hfpc.log import ArmGeometry, StepSample
from hfpc.plant.model import Plant

X1E = 0.61
"""Where the tip point touches the wall [m]."""

GEOM = ArmGeometry()
"""The paper's arm, as the log draws it."""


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


def fk(q: np.ndarray) -> np.ndarray:
    """Tip (x1, x2) [m] of the paper's arm at joint angles q [rad]."""
    l1, l2 = GEOM.lengths
    a, b = q[0], q[0] + q[1]
    return np.array([l1 * np.cos(a) + l2 * np.cos(b), l1 * np.sin(a) + l2 * np.sin(b)])


def synthetic_samples(n: int, seed: int = 0) -> list[StepSample]:
    """n steps of a made-up episode: smooth q, tip x from q, random other fields."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        t = k * 1e-3
        q = np.array([0.3 + 0.5 * np.sin(3.0 * t), -1.2 + 0.4 * np.cos(2.0 * t)])
        contact = not (100 <= k < 150 or 300 <= k < 320)
        out.append(
            StepSample(
                t=t, q=q, qd=rng.standard_normal(2), x=fk(q), x_des=rng.standard_normal(2),
                force=float(20.0 + rng.standard_normal()) if contact else 0.0,
                force_des=20.0 * (1.0 - 0.5 * np.sin(t)), tau=rng.standard_normal(2) * 50,
                r=rng.standard_normal(2), beta_hat=float(rng.random()),
                w_norm=float(rng.random()), zeta_max=float(rng.random() * 1e-300),
                contact=contact,
            )
        )  # fmt: skip
    return out
