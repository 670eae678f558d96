"""From a :class:`~hfpc.scenario.Scenario` to a plant simulation with its controller."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from hfpc.control.law import HybridForcePositionController
from hfpc.control.params import HfpcParams
from hfpc.control.references import PaperReference
from hfpc.dynamics import TwoLinkTerms, two_link_ik
from hfpc.nominal import NominalParams, PinocchioArm
from hfpc.plant.contact import ContactParams
from hfpc.plant.model import Plant, PlantParams, build_plant
from hfpc.scenario import Scenario
from hfpc.sim.ideal_sim import IdealSim
from hfpc.sim.mujoco_sim import MujocoSim
from hfpc.sim.step import PlantSim
from hfpc.sim.unknowns import Disturbance, ForceSensor

SWITCHES = {
    "paper": (True, True, True),
    "model": (True, False, False),
    "model+nn": (True, True, False),
    "model+bound": (True, False, True),
}
"""Ablations: (use_model, use_network, use_bound). tau_e = H^T [F, 0] stays in all."""


def plant_params(s: Scenario) -> PlantParams:
    return PlantParams(
        model_path=Path(s.model),
        contact=ContactParams(stiffness=s.wall_stiffness, damping=s.wall_damping),
        payload=s.payload,
        dt=s.dt,
        integrator=s.integrator,
        friction=(s.friction1, s.friction2),
        wall_x=s.wall_x,
    )


def reference(s: Scenario) -> PaperReference:
    return PaperReference(
        f0=s.force_mean, a=s.force_amp, w=s.force_freq, x2_final=s.x2_final, tau=s.x2_tau, x1e=s.wall_x
    )


def controller_params(s: Scenario) -> HfpcParams:
    use_model, use_network, use_bound = SWITCHES[s.controller]
    return HfpcParams(
        lam=s.lam,
        kd=s.kd,
        gamma_w=s.gamma_w,
        gamma_phi=s.gamma_phi,
        n_centres=s.n_centres,
        centre_range=s.centre_range,
        sigma=s.sigma,
        seed=s.seed,
        stiffness=s.nominal_stiffness,
        use_model=use_model,
        use_network=use_network,
        use_bound=use_bound,
    )


def make_controller(s: Scenario) -> HybridForcePositionController:
    """The scenario's controller with its nominal Pinocchio model (mass_scale applied)."""
    nominal = PinocchioArm(NominalParams(model_path=Path(s.model), mass_scale=s.mass_scale))
    return HybridForcePositionController(controller_params(s), nominal, reference(s))


def initial_q(s: Scenario, plant: Plant) -> np.ndarray:
    """At rest with the tip point on the wall at (x1e, x2_start), elbow down."""
    return two_link_ik((s.wall_x, s.x2_start), link_lengths(plant))


def link_lengths(plant: Plant) -> tuple[float, float]:
    """(l1, l2) [m] read from the compiled model: link2's offset and the tip site's."""
    m = plant.model
    link2 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "link2")
    return float(np.linalg.norm(m.body_pos[link2])), float(np.linalg.norm(m.site_pos[plant.tip_site]))


def make_sim(s: Scenario, controller: HybridForcePositionController | None = None) -> PlantSim:
    """The plant of ``s.plant`` with the scenario's controller (or the one given) attached."""
    plant = build_plant(plant_params(s))
    ctrl = controller or make_controller(s)
    q0 = initial_q(s, plant)
    dist = Disturbance(s.disturbance, s.disturbance_freq)
    sensor = ForceSensor(s.sensor_noise, s.sensor_bias, s.seed)
    if s.plant == "mujoco":
        return MujocoSim(plant, ctrl, q0, dist, sensor)
    m = plant.model
    l1, l2 = link_lengths(plant)
    masses = m.body_mass[1:].tolist()
    arm = TwoLinkTerms(
        m1=masses[0], m2=float(sum(masses[1:])), l1=l1, l2=l2, gravity=float(-m.opt.gravity[2])
    )
    return IdealSim(
        arm,
        ctrl,
        q0,
        dt=s.dt,
        stiffness=s.wall_stiffness,
        damping=s.wall_damping,
        wall_x=s.wall_x,
        friction=(s.friction1, s.friction2),
        disturbance=dist,
        sensor=sensor,
        model_xml=plant.xml,
    )
