"""The law's constants, from a scenario: the paper's fixed gains, or gains derived from the
sample time dt and the nominal model.

The law runs in a sampled loop (one command per physics step, held over it; the
adaptive state moves once per step). Each of its loops has a stability limit set
by dt, so a gain fixed in physical units that is safe at one dt, one wall or one
network is not at another. The derived gains are fractions of those limits,
measured along the reference path the episode follows:

- K_d: on its own the loop of r is ``M r' = -K_d r`` sampled at dt; explicit steps
  are stable for ``K_d dt / lambda_min(M) < 2``, so ``K_d = kd_dt 2 lambda_min(M^) / dt``.
- Gamma_W: W^T zeta moves by ``-Gamma_W |zeta|^2 r dt`` a step, an integral action
  ``g = Gamma_W S`` on r (S the mean of sum zeta_i^2 along the path); with
  ``M r' = -K_d r + W^T zeta - u`` sampled at dt, the pair (r, W^T zeta) is stable
  for ``g dt < K_d`` (Jury's test on its characteristic polynomial, whatever M), so
  ``Gamma_W = gamma_w_dt K_d / (dt S)``.
- lambda of the force row: a force error F~ asks the tip for F~ / force_damping
  [m/s] (``lambda_F = kappa / force_damping``, the same on a soft and on a stiff
  wall), and the force row's loop ``F~' = -lambda_F F~`` sampled at dt is kept at
  ``lambda_F dt <= lam_force_dt``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hfpc.control.command import Array
from hfpc.control.rbf import RbfLayer, activations, reference_inputs
from hfpc.control.reference import PaperReference
from hfpc.control.table import CONTROLLERS
from hfpc.errors import ConfigError
from hfpc.model.arm import Arm
from hfpc.scenario import REDUNDANCY, Scenario

ACTIVE_PATH = 1e-12
"""Gamma_W cannot be derived from a network whose activations along the reference path are
below this (sum zeta_i^2): the literal paper's, for one."""


class Gains(NamedTuple):
    """The law's constants, by the scenario's names where they are its fields.

    lam: lambda of the position row [1/s]; use_network, use_bound: the controller's
    switches (:mod:`hfpc.control.table`); boundary_layer [rad/s]; gamma_phi; phi_leakage
    [1/s]; gamma_w: Gamma_W (given or derived); nominal_stiffness [N/m] and pp its P+ =
    1/kappa [m/N]; singular_sigma [m/rad]; kd: K_d [N m s/rad] (given or derived);
    force_damping [N s/m] (0: the force row's lambda is lam); lam_force_cap: the force
    row's largest lambda [1/s] (lam_force_dt / dt); w_leakage [1/s]; force_filter_share:
    the force observer's correction per step, 1 - exp(-dt / force_filter) (0: the law
    uses the reading); stiffness_estimate_share: the estimate's forgetting per step, 1 -
    exp(-dt / stiffness_estimate) (0: kappa fixed); wall_x: where the law believes the
    wall is [m]; robust_gain: the robust term's largest slope [N m s/rad] (0: no limit);
    redundancy: the redundancy reference (its index in :data:`hfpc.scenario.REDUNDANCY`: 0 hold,
    1 centre, 2 orient, the compiled law's HOLD, CENTRE, ORIENT);
    centring_gain: its gain k_c [1/s].
    """

    lam: float
    use_network: bool
    use_bound: bool
    boundary_layer: float
    gamma_phi: float
    phi_leakage: float
    gamma_w: float
    nominal_stiffness: float
    pp: float
    singular_sigma: float
    kd: float
    force_damping: float = 0.0
    lam_force_cap: float = math.inf
    w_leakage: float = 0.0
    force_filter_share: float = 0.0
    stiffness_estimate_share: float = 0.0
    wall_x: float = 0.61
    robust_gain: float = 0.0
    redundancy: float = 0.0
    centring_gain: float = 0.0


def reference_path(s: Scenario, arm: Arm) -> tuple[Array, Array]:
    """(times [s], y (len, 3n + 1) unscaled): the RBF input of the nominal arm tracking the
    reference exactly (r = 0) on a 10 ms grid over [0, rbf_span] (0: the duration)."""
    span = s.rbf_span if s.rbf_span > 0.0 else s.duration
    fine = np.linspace(0.0, span, max(2, int(round(span / 0.01)) + 1))
    return fine, reference_inputs(fine, PaperReference.of(s), arm, s.nominal_stiffness, redundancy_of(s, arm))


def redundancy_of(s: Scenario, arm: Arm) -> tuple[int, Array, float]:
    """(the redundancy reference's kind, q_c [rad], k_c [1/s]) of the compiled law: the starting
    posture is the tip at rest on the wall at x2_start."""
    return REDUNDANCY.index(s.redundancy), arm.posture(s.wall_x, s.x2_start), s.centring_gain


def path_activation(path: Array, rbf: RbfLayer) -> float:
    """S: the mean of sum_i zeta_i^2 along ``path`` (the unscaled y of :func:`reference_path`)."""
    zeta = activations(path, rbf)
    return float(np.mean(np.einsum("ij,ij->i", zeta, zeta)))


def lightest_inertia(path: Array, arm: Arm) -> float:
    """The smallest eigenvalue of M^ [kg m^2] over the configurations of ``path``."""
    out = math.inf
    n = arm.n
    for q in path[:, n + 1:2 * n + 1]:
        M = arm.matrices(q, np.zeros(n))[0]
        if n == 2:  # the 2 x 2 eigenvalue in closed form
            out = min(out, 0.5 * (M[0, 0] + M[1, 1]) - math.hypot(0.5 * (M[0, 0] - M[1, 1]), M[0, 1]))
        else:
            out = min(out, float(np.linalg.eigvalsh(M)[0]))
    return out


def derived_kd(s: Scenario, path: Array, arm: Arm) -> float:
    """K_d [N m s/rad]: kd, or kd_dt 2 lambda_min(M^) / dt along ``path``."""
    return s.kd_dt * 2.0 * lightest_inertia(path, arm) / s.dt if s.kd_dt > 0.0 else s.kd


def derived_gamma_w(s: Scenario, path: Array, rbf: RbfLayer, kd: float) -> float:
    """Gamma_W: gamma_w, or gamma_w_dt K_d / (dt S) along ``path``; ConfigError if S is
    (numerically) 0."""
    if s.gamma_w_dt == 0.0:
        return s.gamma_w
    act = path_activation(path, rbf)
    if not act > ACTIVE_PATH:
        raise ConfigError(
            f"gamma_w_dt needs RBF activations along the reference path, got a mean sum of zeta^2 of "
            f"{act:.3g} (rbf_centres = {s.rbf_centres}); use rbf_centres = reference or set gamma_w_dt = 0")
    return s.gamma_w_dt * kd / (s.dt * act)


def needs_path(s: Scenario) -> bool:
    """Whether scenario ``s``'s law is built from its reference path (centres or gains)."""
    return s.rbf_centres != "random" or s.kd_dt > 0.0 or s.gamma_w_dt > 0.0


def gains_of(s: Scenario, arm: Arm, rbf: RbfLayer, path: Array | None) -> Gains:
    """The constants of scenario ``s``'s law (a controller of kind LAW) on the nominal
    ``arm`` with the RBF layer ``rbf``; ``path``: :func:`reference_path`'s y, needed when
    kd_dt or gamma_w_dt derive a gain."""
    if path is None and (s.kd_dt > 0.0 or s.gamma_w_dt > 0.0):
        raise ValueError("kd_dt and gamma_w_dt need the reference path")
    use_network, use_bound = CONTROLLERS[s.controller].network, CONTROLLERS[s.controller].bound
    kappa = s.nominal_stiffness
    # P+ = P^T (P P^T)^-1 evaluated as a 1 x 1 solve would: kappa / (kappa kappa)
    pp = float(np.linalg.solve(np.array([[kappa * kappa]]), np.array([[kappa]]))[0, 0])
    kd = derived_kd(s, path, arm) if path is not None else s.kd
    gamma_w = derived_gamma_w(s, path, rbf, kd) if path is not None else s.gamma_w

    def per_step(tau: float) -> float:
        """1 - exp(-dt / tau): a first-order lag's share per step (0 for tau = 0: off)."""
        return -math.expm1(-s.dt / tau) if tau > 0.0 else 0.0

    return Gains(
        s.lam, use_network, use_bound, s.boundary_layer, s.gamma_phi, s.phi_leakage,
        gamma_w, kappa, pp, s.singular_sigma, kd, s.force_damping,
        s.lam_force_dt / s.dt if s.lam_force_dt > 0.0 else math.inf, s.w_leakage,
        per_step(s.force_filter), per_step(s.stiffness_estimate), s.wall_x, s.robust_gain,
        float(REDUNDANCY.index(s.redundancy)), s.centring_gain,
    )  # fmt: skip
