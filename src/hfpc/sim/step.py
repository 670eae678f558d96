"""What a plant simulation reports after each physics step."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from hfpc.control.fast import FastPaperController
from hfpc.control.law import Command, HybridForcePositionController
from hfpc.dynamics import Array


class StepRecord:
    """State at the start of step k and what happened during it, in plain floats.

    t [s]; q1, q2 [rad]; dq1, dq2 [rad/s]; x1, x2: tip [m]; force: contact
    normal force at that state [N] (the truth, not the controller's delayed or
    noisy reading); measured: what the controller was given [N]; contact: tip
    on the wall; tau1, tau2: torque applied [N m] (after any saturation); r1,
    r2 [rad/s], beta_hat [N m], w_norm, zeta_max: the command's diagnostics the
    episode loop needs every step; x_des1, x_des2 [m], force_des [N]: the
    reference at t; singular: the command used the damped H+ (near a
    singularity, see Diagnostics.singular). The arrays q, dq, x, x_des, tau and the full ``cmd``
    (torque, diagnostics, rates) are built on access only (``cmd`` once, as
    ``lazy[0](lazy[1])``): the fast path pays for them only when a caller
    (time series, on_step) asks.
    """

    __slots__ = (
        "t", "q1", "q2", "dq1", "dq2", "x1", "x2", "force", "measured", "contact",
        "tau1", "tau2", "r1", "r2", "beta_hat", "w_norm", "zeta_max",
        "x_des1", "x_des2", "force_des", "singular", "_cmd", "_lazy",
    )

    def __init__(
        self, t: float, q1: float, q2: float, dq1: float, dq2: float, x1: float, x2: float,
        force: float, measured: float, contact: bool, tau1: float, tau2: float,
        r1: float, r2: float, beta_hat: float, w_norm: float, zeta_max: float,
        x_des1: float, x_des2: float, force_des: float, singular: bool = False,
        cmd: Command | None = None,
        lazy: tuple[Callable[[Any], Command], Any] | None = None,
    ) -> None:
        self.t, self.q1, self.q2, self.dq1, self.dq2 = t, q1, q2, dq1, dq2
        self.x1, self.x2, self.force, self.measured, self.contact = x1, x2, force, measured, contact
        self.tau1, self.tau2, self.r1, self.r2 = tau1, tau2, r1, r2
        self.beta_hat, self.w_norm, self.zeta_max = beta_hat, w_norm, zeta_max
        self.x_des1, self.x_des2, self.force_des = x_des1, x_des2, force_des
        self.singular = singular
        if cmd is None and lazy is None:
            raise ValueError("StepRecord needs cmd or lazy = (function, argument)")
        self._cmd, self._lazy = cmd, lazy

    @classmethod
    def from_command(
        cls, t: float, q: Array, dq: Array, x: Array, force: float, measured: float,
        contact: bool, cmd: Command, tau: Array, x_des: Array, force_des: float,
    ) -> StepRecord:
        """The record of a general controller's Command (arrays of shape (2,))."""
        d = cmd.diagnostics
        return cls(
            t, float(q[0]), float(q[1]), float(dq[0]), float(dq[1]), float(x[0]), float(x[1]),
            force, measured, contact, float(tau[0]), float(tau[1]), float(d.r[0]), float(d.r[1]),
            d.beta_hat, d.w_norm, d.zeta_max, float(x_des[0]), float(x_des[1]), force_des,
            bool(getattr(d, "singular", False)), cmd=cmd,
        )

    @property
    def q(self) -> Array:
        """Joint angles (2,) [rad] (a new array)."""
        return np.array([self.q1, self.q2])

    @property
    def dq(self) -> Array:
        """Joint rates (2,) [rad/s]."""
        return np.array([self.dq1, self.dq2])

    @property
    def x(self) -> Array:
        """Tip (x1, x2) [m]."""
        return np.array([self.x1, self.x2])

    @property
    def x_des(self) -> Array:
        """Reference tip position (x1s, x2s) [m]."""
        return np.array([self.x_des1, self.x_des2])

    @property
    def tau(self) -> Array:
        """Torque applied (2,) [N m]."""
        return np.array([self.tau1, self.tau2])

    @property
    def cmd(self) -> Command:
        """The controller's command (torque, diagnostics, rates), built once on demand."""
        if self._cmd is None:
            assert self._lazy is not None  # noqa: S101 - __init__ guarantees it
            make, arg = self._lazy
            self._cmd = make(arg)
        return self._cmd


class PlantSim(Protocol):
    """A plant that steps itself with a controller attached."""

    model_xml: str
    controller: HybridForcePositionController | FastPaperController

    def step(self) -> StepRecord:
        """Advance one physics step; the controller's adaptive state once."""
        ...

    def warnings(self) -> list[str]:
        """Simulator warnings raised so far (empty if none)."""
        ...
