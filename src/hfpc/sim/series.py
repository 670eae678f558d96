"""Time series of an episode, preallocated (one array per quantity)."""

from __future__ import annotations

import numpy as np

from hfpc.dynamics import Array
from hfpc.sim.step import StepRecord

VECTORS = ("q", "dq", "x", "x_des", "tau", "r", "h_hat", "nn_out", "robust")
SCALARS = ("t", "force", "measured", "force_des", "beta_hat", "w_norm", "zeta_max", "lyapunov", "contact")


class SeriesRecorder:
    """Fills arrays of length n_steps; :meth:`arrays` returns what was filled.

    Units: t [s], q [rad], dq [rad/s], x, x_des [m], force, measured, force_des
    [N], tau, h_hat, nn_out, robust [N m], r [rad/s], beta_hat [N m],
    lyapunov [J], contact 0/1.
    """

    def __init__(self, n_steps: int, n: int = 2) -> None:
        self.k = 0
        self.data: dict[str, Array] = {name: np.zeros(n_steps) for name in SCALARS}
        self.data.update({name: np.zeros((n_steps, n)) for name in VECTORS})
        self.data["x"] = np.zeros((n_steps, 2))
        self.data["x_des"] = np.zeros((n_steps, 2))

    def add(self, rec: StepRecord, x_des: Array, force_des: float) -> None:
        k, d, diag = self.k, self.data, rec.cmd.diagnostics
        d["t"][k] = rec.t
        d["q"][k] = rec.q
        d["dq"][k] = rec.dq
        d["x"][k] = rec.x
        d["x_des"][k] = x_des
        d["force"][k] = rec.force
        d["measured"][k] = rec.measured
        d["force_des"][k] = force_des
        d["tau"][k] = rec.tau
        d["r"][k] = diag.r
        d["h_hat"][k] = diag.h_hat
        d["nn_out"][k] = diag.nn_out
        d["robust"][k] = diag.robust
        d["beta_hat"][k] = diag.beta_hat
        d["w_norm"][k] = diag.w_norm
        d["zeta_max"][k] = diag.zeta_max
        d["lyapunov"][k] = diag.lyapunov
        d["contact"][k] = rec.contact
        self.k = k + 1

    def arrays(self) -> dict[str, Array]:
        return {name: a[: self.k].copy() for name, a in self.data.items()}
