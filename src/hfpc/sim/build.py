"""From a :class:`~hfpc.scenario.Scenario` to a plant simulation with its controller attached."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hfpc.control.command import Array
from hfpc.control.controller import controller_blocks, work_blocks
from hfpc.control.law import Law, make_law
from hfpc.control.table import CONTROLLERS
from hfpc.errors import ModelError
from hfpc.model.arm import Arm, TwoLinkArm, planar_arm
from hfpc.model.contact import solref_solimp
from hfpc.model.files import arm_file
from hfpc.model.nominal import nominal_arm
from hfpc.model.plant import Plant, build_plant, compiled_arm, joint_damping
from hfpc.scenario import Scenario
from hfpc.sim.blob import Blob
from hfpc.sim.ideal_plant import IdealSim
from hfpc.sim.mujoco_plant import MujocoSim
from hfpc.sim.step import SensorErrors, Sim
from hfpc.sim.stepper import PS_NEXT_SPIKE, PS_Q, PS_T_LAST, plant_size, plant_state_size


def nominal(s: Scenario, plant: Plant) -> Arm:
    """The controller's arm: Pinocchio reads the scene's arm file, mass_scale applied,
    with the plant's gravity."""
    return nominal_arm(arm_file(Path(s.model)), s.mass_scale, plant.gravity)


def paper_law(s: Scenario) -> Law:
    """The paper law of ``s`` with its nominal arm (no simulation built)."""
    return make_law(s, nominal(s, build_plant(s)))


def true_arm(plant: Plant) -> Arm:
    """The plant's arm as the paper models it: each body's mass a point at its link's end
    (a tip payload lies on the last link's end), read from the compiled model."""
    m = plant.model
    masses = m.body_mass[1:].tolist()
    n, g = plant.n, float(-m.opt.gravity[2])
    if n == 2:
        l1, l2 = plant.lengths
        return TwoLinkArm.point_masses(masses[0], float(sum(masses[1:])), l1, l2, g)
    lumped = (*masses[:n - 1], float(sum(masses[n - 1:])))
    return planar_arm(lumped, plant.lengths, plant.lengths, (0.0,) * n, (0.0,) * n, g, (0.0, 0.0))


def initial_q(s: Scenario, plant: Plant) -> np.ndarray:
    """At rest with the tip point on the wall at (x1e, x2_start): the arm's starting posture
    (elbow down; links 3.. level)."""
    return true_arm(plant).posture(s.wall_x, s.x2_start)


def plant_blocks(s: Scenario, plant: Plant, q0: Array) -> dict[str, Array]:
    """The plant's blocks (:mod:`hfpc.sim.stepper`'s P and PS slots, the true arm): T_d,
    friction, the faults' schedule, the wall; the initial state at rest at q0 [rad]."""
    mujoco_plant = s.plant == "mujoco"
    m = plant.model
    solref = solref_solimp(s.stiffness_step, s.wall_damping, plant.inv_weight)[0]
    n = plant.n
    fr = joint_damping(plant) if mujoco_plant else (s.friction1, s.friction2, s.friction3)[:n]
    P = np.array((
        CONTROLLERS[s.controller].kind, s.dt if not mujoco_plant else float(m.opt.timestep),
        s.disturbance, s.disturbance_freq, float(s.faults_on), s.dropout_start, s.dropout_end,
        s.spike_amplitude, s.spike_period, s.tau_limit, s.retract_distance, s.retract_start, s.retract_end,
        s.stiffness_step, s.stiffness_step_time, float(m.geom_pos[plant.wall_geom, 0]) if mujoco_plant
        else s.wall_x, s.wall_stiffness, s.wall_damping, solref[0], solref[1],
        float(mujoco_plant and s.integrator == "RK4"), *fr,
    ), dtype=float)  # fmt: skip
    assert P.size == plant_size(n)  # noqa: S101 - the slots of hfpc.sim.stepper
    PS = np.zeros(plant_state_size(n))
    PS[PS_NEXT_SPIKE], PS[PS_T_LAST] = s.spike_period, np.nan
    PS[PS_Q:PS_Q + n] = q0
    arm = compiled_arm(plant) if mujoco_plant else true_arm(plant)
    return {"P": P, "PS": PS, "true_arm": arm.consts}


def make_sim(s: Scenario) -> Sim:
    """The plant of ``s.plant`` with the scenario's controller attached."""
    plant = build_plant(s)
    q0 = initial_q(s, plant)
    arm = nominal(s, plant)
    if arm.n != plant.n:
        raise ModelError(f"the arm file Pinocchio reads has {arm.n} joints, the scene {plant.n}")
    blob = Blob({**controller_blocks(s, arm), **work_blocks(plant.n), **plant_blocks(s, plant, q0)})
    errors = SensorErrors(s).draw
    if s.plant == "mujoco":
        return MujocoSim(plant, blob, q0, errors)
    return IdealSim(blob, errors, plant)
