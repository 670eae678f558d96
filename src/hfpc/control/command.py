"""What a controller is to the simulation loop: a :class:`Controller` and its :class:`Command`.

A controller is a computation ``(t, q, dq, F) -> Command`` plus an adaptive
state that :meth:`Controller.advance` moves once per physics step with a
command's rates. Nothing here knows about a simulator, so the same controller
drives MuJoCo, the paper's ideal plant, or any other plant.
"""

from __future__ import annotations

from typing import NamedTuple, Protocol

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


class Command(NamedTuple):
    """One evaluation of a control law, in plain floats.

    tau1, tau2: joint torque [N m]; r1, r2: filtered error [rad/s]; dq_r,
    ddq_r: reference joint rate [rad/s] and its derivative [rad/s^2]; h_hat,
    nn_out, robust, tau_e: the terms of the torque [N m] (zero when switched
    off); beta_hat: adaptive bound [N m]; zeta_max: largest RBF activation;
    w_norm: |W^| (Frobenius); lyapunov: candidate (33) with W* = phi* = 0 [J];
    force_error: F - F_s [N]; x_error1, x_error2: x - x_s [m]; x1, x2: the
    nominal tip [m]; dforce: estimated dF [N/s]; sigma_min: smallest singular
    value of H [m/rad]; singular: the damped inverse of H was used, with
    damping [m/rad]; x_s1, x_s2 [m], F_s [N]: the reference at t; dphi: rates
    of the bound parameters (4,); zeta: the RBF activations (N,), None when all
    are exactly 0 or the controller has no network; force_measured: the reading the
    controller was given [N]; force_used: what the law used of it (after its filter) [N];
    kappa: the stiffness in the law's P [N/m]; lam_force: the force row's lambda [1/s].
    """

    tau1: float
    tau2: float
    r1: float
    r2: float
    dq_r1: float
    dq_r2: float
    ddq_r1: float
    ddq_r2: float
    h_hat1: float
    h_hat2: float
    nn_out1: float
    nn_out2: float
    robust1: float
    robust2: float
    tau_e1: float
    tau_e2: float
    beta_hat: float
    zeta_max: float
    w_norm: float
    lyapunov: float
    force_error: float
    x_error1: float
    x_error2: float
    x1: float
    x2: float
    dforce: float
    sigma_min: float
    singular: bool
    damping: float
    x_s1: float
    x_s2: float
    F_s: float
    dphi: tuple[float, float, float, float]
    zeta: Array | None
    force_measured: float = 0.0
    force_used: float = 0.0
    kappa: float = 0.0
    lam_force: float = 0.0


class Controller(Protocol):
    """A two-joint force/position controller, as the simulation loop sees it."""

    def command(self, t: float, q1: float, q2: float, dq1: float, dq2: float, force: float) -> Command:
        """The command at time t [s], joint angles [rad] and rates [rad/s], measured force [N].
        Pure: the adaptive state does not change."""
        ...

    def advance(self, cmd: Command, dt: float) -> None:
        """Integrate the adaptive state over one physics step of dt [s] with ``cmd``'s rates."""
        ...

    def reset(self) -> None:
        """Back to the initial adaptive state."""
        ...
