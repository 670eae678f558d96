"""The oracle of :meth:`hfpc.sim.metrics.MetricsAccumulator.add`: the same metrics one row at
a time in plain floats, as the step loop computed them. The state it fills and
``result()`` are the product's; only the accumulation is written again."""

from __future__ import annotations

import math

import numpy as np

from hfpc.sim.metrics import (
    ACTIVE_ZETA,
    CHATTER_BLOCK,
    CHATTER_SHARE,
    CHATTER_WINDOW,
    LATE_START,
    LEARNED_START,
    MetricsAccumulator,
)

COLUMNS = ("t", "x", "force", "force_des", "x_des", "contact", "tau", "w_norm", "beta_hat", "zeta_max",
           "nn_out", "unknown_torque", "null_error", "tool_angle", "centring")
"""The row fields the metrics read, in the order :meth:`MetricsOracle.add` unpacks them."""


class MetricsOracle(MetricsAccumulator):
    """:class:`MetricsAccumulator` whose ``add`` walks the rows one by one."""

    def __init__(self, late_start: float = LATE_START) -> None:
        super().__init__(late_start)
        self.prev: tuple[bool, list[float]] | None = None
        """(contact, tau) of the last row added."""

    def add(self, rows: np.ndarray) -> None:
        for (t, (_x1, x2), force, F_s, (_xs1, x_s2), contact, tau, w_norm, beta_hat, z, nn, u, null, tool,
             centring) in zip(*(rows[name].tolist() for name in COLUMNS), strict=True):
            self.add_row(t, x2 - x_s2, force, F_s, bool(contact), tau, w_norm, z, nn, u, null, tool, centring)
            self.final = (beta_hat, w_norm, z)

    def add_row(self, t: float, x2_err: float, force: float, F_s: float, contact: bool,
                tau: list[float], w_norm: float, z: float, nn: list[float], u: list[float],
                null: list[float], tool: float, centring: float) -> None:
        """One row: x2 - x2s [m], F, F_s [N], tau, nn_out, u [N m] (one value per joint, the
        row's padding 0.0 included), H- (dq - dq_s) [rad/s], the tool angle [rad], the
        centring measure [rad^2]."""
        was_contact, before = self.prev if self.prev is not None else (contact, tau)
        f_err = force - F_s
        af, ax = abs(f_err), abs(x2_err)
        self.sf += f_err * f_err
        self.sx += x2_err * x2_err
        self.mf = af if af > self.mf else self.mf
        self.mx = ax if ax > self.mx else self.mx
        dsq = tsq = 0.0
        for a, b in zip(tau, before, strict=True):
            dsq += (a - b) * (a - b)
            tsq += a * a
        if t >= self.late_start - 1e-12:
            if not self.n_late:
                self.w_late0 = w_norm
            self.n_late += 1
            self.sf_late += f_err * f_err
            self.sx_late += x2_err * x2_err
            self.mf_late = af if af > self.mf_late else self.mf_late
            self.mx_late = ax if ax > self.mx_late else self.mx_late
            self.sfs_late += abs(F_s)
            self.losses_late += was_contact and not contact
            self.sdtau_late += dsq
            self.stau_late += tsq
            self.snull_late += sum(v * v for v in null)
            self.stool_late += tool * tool
            self.scentring_late += centring
        self.chatter_row(t, dsq, tsq)
        self.prev = (contact, tau)
        self.n += 1
        self.n_contact += contact
        for a in map(abs, tau):
            self.tau_peak = a if a > self.tau_peak else self.tau_peak
        self.n_covered += z > ACTIVE_ZETA
        self.zeta_peak = z if z > self.zeta_peak else self.zeta_peak
        if t >= LEARNED_START - 1e-12:
            self.n_learned += 1
            su = sdu = 0.0
            for a, b in zip(nn, u, strict=True):
                su += b * b
                sdu += (a - b) * (a - b)
            self.su += su
            self.sdu += sdu
        self.t_end = t

    def chatter_row(self, t: float, dsq: float, tsq: float) -> None:
        """The row's |d tau|^2 and |tau|^2 [N^2 m^2] into the open block, which it closes when
        t - (the block's start) >= CHATTER_BLOCK."""
        w0, wd, wt, n_block = self.window
        if w0 != w0:  # NaN: the first row opens the first block
            w0 = t
        wd += dsq
        wt += tsq
        n_block += 1
        if t - w0 >= CHATTER_BLOCK:
            if wd >= CHATTER_SHARE * CHATTER_SHARE * wt and wt > 0.0:
                since = self.chattering_since
                if since != since:
                    self.chattering_since = since = w0
                if t - since >= CHATTER_WINDOW - 1e-9 and not self._noted:
                    self._noted = True
                    self.chatter_notes.append((t, (
                        f"torque chatter: from t = {since:.3f} to {t:.3f} s the torque's step-to-step "
                        f"change was at least {100 * CHATTER_SHARE:g} % of its RMS in every "
                        f"{CHATTER_BLOCK:g} s ({100 * math.sqrt(wd / wt):.3g} % in the last, "
                        f"RMS |tau| {math.sqrt(wt / n_block):.4g} N m); the sampled loop oscillates "
                        f"(noted once; the tracking verdict judges the rest)")))
            else:
                self.chattering_since = math.nan
            w0, wd, wt, n_block = t, 0.0, 0.0, 0
        self.window = (w0, wd, wt, n_block)
