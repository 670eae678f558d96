"""A controller evaluated from Python: its compiled command and adaptation on one state.

The episode runs the controller inside the compiled step; this is the same compiled
code called one step at a time, for tests, setup and inspection. Nothing here knows a
simulator.
"""

from __future__ import annotations

import importlib

import numpy as np

from hfpc.control.command import Array
from hfpc.control.table import CONTROLLERS, ControllerSpec
from hfpc.model.arm import Arm
from hfpc.scenario import Scenario
from hfpc.sim.record import WIDTH, empty, pad, trim


def controller_blocks(s: Scenario, arm: Arm) -> dict[str, Array]:
    """The blocks of scenario ``s``'s controller (its table row's factory) on the nominal ``arm``."""
    module, name = CONTROLLERS[s.controller].factory.split(":")
    blocks: dict[str, Array] = getattr(importlib.import_module(module), name)(s, arm)
    return blocks


def work_blocks(n: int = 2) -> dict[str, Array]:
    """The work arrays of the compiled step for n joints (contents do not matter)."""
    return {"wk": np.zeros((4, n)), "M": np.zeros((n, n)), "C": np.zeros((n, n)), "G": np.zeros(n),
            "x": np.zeros(2), "H": np.zeros((2, n)), "dH": np.zeros((2, n)), "Hp": np.zeros((n, 2)),
            "dHp": np.zeros((n, 2)), "Hm": np.zeros((n, n)), "T": np.zeros(16), "y": np.zeros(3 * n + 1),
            "scratch": np.zeros(WIDTH), "q": np.zeros(n), "dq": np.zeros(n)}  # fmt: skip


class Controller:
    """Scenario ``s``'s controller on the nominal ``arm``, stepped from Python."""

    def __init__(self, s: Scenario, arm: Arm) -> None:
        from hfpc.sim.blob import Blob
        from hfpc.sim.stepper import plant_size, plant_state_size

        self.spec: ControllerSpec = CONTROLLERS[s.controller]
        self.n = arm.n
        self.blob = Blob({**controller_blocks(s, arm), **work_blocks(arm.n), "true_arm": arm.consts,
                          "P": np.zeros(plant_size(arm.n)), "PS": np.zeros(plant_state_size(arm.n))})
        self._initial = self.blob.data.copy()

    def command(self, t: float, q: Array, dq: Array, force: float) -> np.void:
        """The command at t [s], joint angles q [rad], rates dq [rad/s] and the measured force
        [N]: one record of :func:`hfpc.sim.record.row_dtype` (n) (tau and the law's diagnostics,
        a joint field's n values; the plant's fields NaN). Pure:
        the adaptive state does not change. ValueError if H is exactly singular, or q, dq are not
        one value per joint."""
        from hfpc.sim.stepper import py_command

        q, dq = np.asarray(q, float), np.asarray(dq, float)
        if q.shape != (self.n,) or dq.shape != (self.n,):
            raise ValueError(f"q and dq must have shape ({self.n},) for this {self.n}-joint arm, got "
                             f"{q.shape} and {dq.shape}")
        row = empty(1, self.n)[0]
        if not py_command(self.blob.data, self.blob.layout, self.spec.kind, t, q, dq, force, row):
            raise ValueError(f"H is singular at q = {tuple(float(v) for v in q)}")
        return trim(row, self.n)

    def advance(self, row: np.void, dt: float) -> None:
        """Integrate the adaptive state over one physics step of dt [s] with the rates of the
        last :meth:`command` (whose record is ``row``)."""
        from hfpc.sim.stepper import py_adapt

        py_adapt(self.blob.data, self.blob.layout, self.spec.kind, pad(row, self.n), dt)

    def internals(self) -> dict[str, Array | float | None]:
        """What the last :meth:`command` computed beyond its row: dq_r [rad/s], ddq_r [rad/s^2],
        zeta (None when every activation was exactly 0 or skipped), dphi [N m/s], the nominal
        tip x [m], x - x_s [m], F~ [N] of the force the law used, dF [N/s], lambda_F [1/s]."""
        wk, Z, T = self.blob["wk"], self.blob["Z"], self.blob["T"]
        N = self.blob["W"].shape[0]
        return {"dq_r": wk[0].copy(), "ddq_r": wk[2].copy(), "zeta": Z[:N].copy() if Z[N + 4] else None,
                "dphi": Z[N:N + 4].copy(), "x": self.blob["x"].copy(), "x_error": T[7:9].copy(),
                "force_error": float(T[6]), "dforce": float(T[9]), "lam_force": float(T[14])}

    @property
    def W(self) -> Array:
        """Copy of the RBF weights W^ (N, n)."""
        return self.blob["W"].copy()

    @property
    def state(self) -> Array:
        """Copy of the adaptive state S (:data:`hfpc.control.kernel.STATE_SIZE`)."""
        return self.blob["S"].copy()

    def reset(self) -> None:
        """Back to the initial adaptive state."""
        self.blob.data[:] = self._initial
