"""From a :class:`~hfpc.scenario.Scenario` to a plant simulation with its controller attached."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hfpc.control.command import Array
from hfpc.control.controller import controller_blocks, work_blocks
from hfpc.control.law import Law, make_law
from hfpc.control.table import CONTROLLERS
from hfpc.model.arm import TwoLinkArm
from hfpc.model.contact import solref_solimp
from hfpc.model.files import arm_file
from hfpc.model.nominal import nominal_arm
from hfpc.model.plant import Plant, build_plant, compiled_arm, joint_damping
from hfpc.scenario import Scenario
from hfpc.sim.blob import Blob
from hfpc.sim.ideal_plant import IdealSim
from hfpc.sim.mujoco_plant import MujocoSim
from hfpc.sim.step import SensorErrors, Sim
from hfpc.sim.stepper import PLANT_SIZE, PLANT_STATE_SIZE, PS_NEXT_SPIKE, PS_Q1, PS_T_LAST


def nominal(s: Scenario, plant: Plant) -> TwoLinkArm:
    """The controller's arm: Pinocchio reads the scene's arm file, mass_scale applied,
    with the plant's gravity."""
    return nominal_arm(arm_file(Path(s.model)), s.mass_scale, plant.gravity)


def paper_law(s: Scenario) -> Law:
    """The paper law of ``s`` with its nominal arm (no simulation built)."""
    return make_law(s, nominal(s, build_plant(s)))


def true_arm(plant: Plant) -> TwoLinkArm:
    """The plant's arm as the paper models it: each body's mass a point at its link's end
    (a tip payload lies on link 2's end), read from the compiled model."""
    m = plant.model
    masses = m.body_mass[1:].tolist()
    l1, l2 = plant.lengths
    return TwoLinkArm.point_masses(masses[0], float(sum(masses[1:])), l1, l2, float(-m.opt.gravity[2]))


def initial_q(s: Scenario, plant: Plant) -> tuple[float, float]:
    """At rest with the tip point on the wall at (x1e, x2_start), elbow down."""
    return true_arm(plant).inverse_kinematics(s.wall_x, s.x2_start)


def plant_blocks(s: Scenario, plant: Plant, q0: tuple[float, float]) -> dict[str, Array]:
    """The plant's blocks (:mod:`hfpc.sim.stepper`'s P and PS slots, the true arm): T_d,
    friction, the faults' schedule, the wall; the initial state at rest at q0 [rad]."""
    mujoco_plant = s.plant == "mujoco"
    m = plant.model
    solref = solref_solimp(s.stiffness_step, s.wall_damping, plant.inv_weight)[0]
    fr = joint_damping(plant) if mujoco_plant else (s.friction1, s.friction2)
    P = np.array((
        CONTROLLERS[s.controller].kind, s.dt if not mujoco_plant else float(m.opt.timestep),
        s.disturbance, s.disturbance_freq, fr[0], fr[1], float(s.faults_on), s.dropout_start, s.dropout_end,
        s.spike_amplitude, s.spike_period, s.tau_limit, s.retract_distance, s.retract_start, s.retract_end,
        s.stiffness_step, s.stiffness_step_time, float(m.geom_pos[plant.wall_geom, 0]) if mujoco_plant
        else s.wall_x, s.wall_stiffness, s.wall_damping, solref[0], solref[1],
        float(mujoco_plant and s.integrator == "RK4"),
    ), dtype=float)  # fmt: skip
    assert P.size == PLANT_SIZE  # noqa: S101 - the slots of hfpc.sim.stepper
    PS = np.zeros(PLANT_STATE_SIZE)
    PS[PS_NEXT_SPIKE], PS[PS_T_LAST] = s.spike_period, np.nan
    PS[PS_Q1:PS_Q1 + 2] = q0
    arm = compiled_arm(plant) if mujoco_plant else true_arm(plant)
    return {"P": P, "PS": PS, "true_arm": arm.consts}


def make_sim(s: Scenario) -> Sim:
    """The plant of ``s.plant`` with the scenario's controller attached."""
    plant = build_plant(s)
    q0 = initial_q(s, plant)
    blob = Blob({**controller_blocks(s, nominal(s, plant)), **work_blocks(), **plant_blocks(s, plant, q0)})
    errors = SensorErrors(s).draw
    if s.plant == "mujoco":
        return MujocoSim(plant, blob, q0, errors)
    return IdealSim(blob, errors, plant.xml)
