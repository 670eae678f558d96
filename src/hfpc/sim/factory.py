"""From a :class:`~hfpc.scenario.Scenario` to a plant simulation with its controller."""

from __future__ import annotations

from pathlib import Path
from typing import cast

import mujoco
import numpy as np

from hfpc.control.fast import make_fast
from hfpc.control.law import HybridForcePositionController
from hfpc.control.params import HfpcParams
from hfpc.control.raibert_craig import RaibertCraigController, RaibertCraigParams
from hfpc.control.references import PaperReference
from hfpc.dynamics import TwoLinkTerms, two_link_ik
from hfpc.nominal import NominalParams, PinocchioArm
from hfpc.plant.contact import ContactParams
from hfpc.plant.model import Plant, PlantParams, build_plant
from hfpc.scenario import Scenario
from hfpc.sim.faults import FAULT_FIELDS, FaultParams, Faults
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
"""Ablations: (use_model, use_network, use_bound). tau_e = H^T [F, 0] stays in all.
``raibert-craig`` is not an ablation: it is the classical baseline (make_controller)."""

Controller = HybridForcePositionController | RaibertCraigController
"""Anything make_controller builds: both have command / advance / reset / reference."""


def rbf_input_scale(s: Scenario) -> np.ndarray | None:
    """Divisors of y = [r, F, q, dq] when ``input_norm``: 1 rad/s, |F_mean| N, 1 rad, 1 rad/s."""
    if not s.input_norm:
        return None
    return np.array([1.0, 1.0, max(abs(s.force_mean), 1.0), 1.0, 1.0, 1.0, 1.0])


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
        boundary_layer=s.boundary_layer,
        phi_leakage=s.phi_leakage,
        input_scale=rbf_input_scale(s),
        singular_sigma=s.singular_sigma,
    )


def raibert_craig_params(s: Scenario) -> RaibertCraigParams:
    return RaibertCraigParams(
        kp_force=s.rc_kp_force,
        ki_force=s.rc_ki_force,
        kv_force=s.rc_kv_force,
        integral_limit=s.rc_integral_limit,
        kp_pos=s.rc_kp_pos,
        kd_pos=s.rc_kd_pos,
        stiffness=s.nominal_stiffness,
    )


def fault_params(s: Scenario) -> FaultParams:
    """The scenario's injected faults (all off by default), see :mod:`hfpc.sim.faults`."""
    return FaultParams(**{k: getattr(s, k) for k in FAULT_FIELDS})


def make_controller(s: Scenario, gravity: tuple[float, float, float] | None = None) -> Controller:
    """The scenario's controller with its nominal Pinocchio model (mass_scale applied).
    gravity [m/s^2]: the plant's, if compiled already (else read from the model file)."""
    nominal = PinocchioArm(NominalParams(model_path=Path(s.model), mass_scale=s.mass_scale, gravity=gravity))
    if s.controller == "raibert-craig":
        return RaibertCraigController(raibert_craig_params(s), nominal, reference(s))
    return HybridForcePositionController(controller_params(s), nominal, reference(s))


def initial_q(s: Scenario, plant: Plant) -> np.ndarray:
    """At rest with the tip point on the wall at (x1e, x2_start), elbow down."""
    return two_link_ik((s.wall_x, s.x2_start), link_lengths(plant))


def link_lengths(plant: Plant) -> tuple[float, float]:
    """(l1, l2) [m] read from the compiled model: link2's offset and the tip site's."""
    m = plant.model
    link2 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "link2")
    return float(np.linalg.norm(m.body_pos[link2])), float(np.linalg.norm(m.site_pos[plant.tip_site]))


def make_sim(s: Scenario, controller: Controller | None = None, *, fast: bool = True) -> PlantSim:
    """The plant of ``s.plant`` with the scenario's controller (or the one given) attached.

    The sims are typed for the paper's controller; the baseline has the same
    duck-typed interface they use (command, advance, reference), hence the cast.
    fast: when no controller is given, the scenario's HybridForcePositionController
    is replaced by its :class:`~hfpc.control.fast.FastPaperController` twin if the
    case is covered (closed-form two-link model, s = 1, undamped H+): the same
    results (tests/test_fast_path.py), ~40x cheaper per step. A given controller is kept.
    """
    plant = build_plant(plant_params(s))
    gx, gy, gz = plant.model.opt.gravity.tolist()  # build_plant does not change gravity
    ctrl = cast(HybridForcePositionController, controller or make_controller(s, (gx, gy, gz)))
    if fast and controller is None and isinstance(ctrl, HybridForcePositionController):
        ctrl = cast(HybridForcePositionController, make_fast(ctrl) or ctrl)
    q0 = initial_q(s, plant)
    dist = Disturbance(s.disturbance, s.disturbance_freq)
    sensor = ForceSensor(s.sensor_noise, s.sensor_bias, s.seed)
    faults = Faults(fault_params(s))
    if s.plant == "mujoco":
        return MujocoSim(plant, ctrl, q0, dist, sensor, faults)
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
        faults=faults,
    )
