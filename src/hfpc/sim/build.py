"""From a :class:`~hfpc.scenario.Scenario` to a plant simulation with its controller attached."""

from __future__ import annotations

from pathlib import Path

from hfpc.control.command import Controller
from hfpc.control.law import Law, PaperController, make_law
from hfpc.control.raibert_craig import RaibertCraigController, RcGains
from hfpc.control.reference import PaperReference
from hfpc.model.arm import TwoLinkArm
from hfpc.model.files import arm_file
from hfpc.model.nominal import nominal_arm
from hfpc.model.plant import Plant, build_plant
from hfpc.scenario import Scenario
from hfpc.sim.faults import Faults
from hfpc.sim.ideal_plant import IdealSim
from hfpc.sim.mujoco_plant import MujocoSim
from hfpc.sim.step import Sim
from hfpc.sim.unknowns import Disturbance, ForceSensor


def nominal(s: Scenario, plant: Plant) -> TwoLinkArm:
    """The controller's arm: Pinocchio reads the scene's arm file, mass_scale applied,
    with the plant's gravity."""
    return nominal_arm(arm_file(Path(s.model)), s.mass_scale, plant.gravity)


def make_controller(s: Scenario, plant: Plant) -> Controller:
    """The scenario's controller on its nominal arm."""
    arm = nominal(s, plant)
    if s.controller == "raibert-craig":
        return RaibertCraigController(RcGains.of(s), arm, PaperReference.of(s))
    return PaperController(make_law(s, arm))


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


def make_sim(s: Scenario, controller: Controller | None = None) -> Sim:
    """The plant of ``s.plant`` with the scenario's controller (or the one given) attached."""
    plant = build_plant(s)
    ctrl = controller if controller is not None else make_controller(s, plant)
    q0 = initial_q(s, plant)
    dist = Disturbance(s.disturbance, s.disturbance_freq)
    sensor = ForceSensor(s.sensor_noise, s.sensor_bias, s.seed)
    faults = Faults(s)
    if s.plant == "mujoco":
        return MujocoSim(plant, ctrl, q0, dist, sensor, faults)
    return IdealSim(true_arm(plant), ctrl, q0, s, dist, sensor, faults, plant.xml)
