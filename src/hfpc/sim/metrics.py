"""Per-episode metrics, accumulated step by step (memory flat in episode length)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

from hfpc.sim.step import Step

LATE_START = 2.0
"""Start of the 'late' window [s]: metrics after the initial transient."""
LEARNED_START = 10.0
"""Start of the window [s] of the share of the unknown torque the network cancels."""
ACTIVE_ZETA = 0.01
"""A step counts as covered by the RBF network when its largest activation exceeds this."""

STATUSES = ("completed", "diverged", "error", "interrupted")

CHATTER_BLOCK = 0.2
"""Torque chatter is watched in blocks of this length [s] while the episode runs."""
CHATTER_WINDOW = 1.0
"""The episode warns, at the time, when every block for this long [s] has its torque change
from one step to the next by CHATTER_SHARE of its own RMS, or more."""
CHATTER_SHARE = 1.0
"""The share that makes a block chatter: the torque is then dominated by a sampled-loop
oscillation (stable runs measure 0.001 to 0.25 here, runs that lost control 1.1 to 1.8, the
literal law's sliding-mode chatter after 40 s up to 1.7; a torque flipping sign every step
gives 2). Blocks, not one window: a single jump (a force spike, the first step's transient)
makes one block chatter, not a second of them."""


@dataclass(frozen=True)
class Metrics:
    """What one episode achieved.

    force_*: F - F_s [N]; x2_*: x2 - x2s [m]; *_late: over t >= 2 s.
    contact_fraction: share of steps with the tip on the wall. tau_peak: max
    |tau_i| [N m]. beta_hat [N m], w_norm, zeta_max: final adaptive state.
    u_rms: RMS of |u| [N m], the unknown torque (both joints), over t >= 10 s;
    nn_share: share of u the network cancels there, 1 - RMS(nn_out - u) / RMS(u)
    (NaN without steps there or with u = 0); coverage: share of steps whose largest
    RBF activation exceeds 0.01; zeta_peak: the largest activation of the episode.
    force_ref_late: mean |F_s| over t >= 2 s [N], the scale of the force error;
    contact_losses_late: times the tip left the wall after t = 2 s; chatter_late: RMS of
    the step-to-step change of tau against RMS tau over t >= 2 s (both joints; 1 or more:
    the torque is dominated by a sampled-loop oscillation); w_norm_late_start: |W^| at
    the first step of t >= 2 s.
    status: completed | diverged | error | interrupted; reason: why it ended.
    """

    status: str
    reason: str
    steps: int
    t_end: float
    force_rms: float
    force_max: float
    force_rms_late: float
    force_max_late: float
    x2_rms: float
    x2_max: float
    x2_rms_late: float
    x2_max_late: float
    contact_fraction: float
    tau_peak: float
    beta_hat: float
    w_norm: float
    zeta_max: float
    u_rms: float = math.nan
    nn_share: float = math.nan
    coverage: float = 0.0
    zeta_peak: float = 0.0
    force_ref_late: float = math.nan
    contact_losses_late: int = 0
    chatter_late: float = math.nan
    w_norm_late_start: float = math.nan

    def to_dict(self) -> dict[str, float | int | str]:
        return asdict(self)

    def table(self, extra: Sequence[tuple[str, str]] = ()) -> str:
        """Human-readable lines, one metric each, then the ``extra`` (label, text) rows; the
        late rows say when there is no late window (the episode ended before t = 2 s)
        instead of showing nan."""
        no_late = math.isnan(self.force_rms_late)

        def late(text: str) -> str:
            return f"no late window (the episode ended at t = {self.t_end:.3f} s < {LATE_START:g} s)" \
                if no_late else text

        rows = [
            ("status", f"{self.status} ({self.reason})"),
            ("steps / end time", f"{self.steps} / {self.t_end:.3f} s"),
            ("force error RMS / max", f"{self.force_rms:.4g} / {self.force_max:.4g} N"),
            ("force error RMS / max, t>=2 s",
             late(f"{self.force_rms_late:.4g} / {self.force_max_late:.4g} N")),
            ("x2 error RMS / max", f"{self.x2_rms:.4g} / {self.x2_max:.4g} m"),
            ("x2 error RMS / max, t>=2 s", late(f"{self.x2_rms_late:.4g} / {self.x2_max_late:.4g} m")),
            ("time in contact", f"{100 * self.contact_fraction:.1f} %"),
            ("peak |tau|", f"{self.tau_peak:.4g} N m"),
            (
                "final beta_hat, |W|, max zeta",
                f"{self.beta_hat:.4g} N m, {self.w_norm:.4g}, {self.zeta_max:.3g}",
            ),
            ("RBF coverage (max zeta > 0.01)",
             f"{100 * self.coverage:.1f} % of steps (largest activation {self.zeta_peak:.3g})"),
            (
                "network cancels of u, t>=10 s",
                f"{100 * self.nn_share:.1f} % (RMS |u| = {self.u_rms:.4g} N m)" if not math.isnan(self.u_rms)
                else f"no window (the episode ended at t = {self.t_end:.3f} s < {LEARNED_START:g} s)",
            ),
        ]
        rows.extend(extra)
        width = max(len(k) for k, _ in rows)
        return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


class MetricsAccumulator:
    """Running sums for :class:`Metrics` (memory flat in episode length); add steps in batches."""

    def __init__(self, late_start: float = LATE_START) -> None:
        self.late_start = late_start
        self.n = 0
        self.n_late = 0
        self.n_contact = 0
        self.sf = self.sx = self.sf_late = self.sx_late = 0.0
        self.mf = self.mx = self.mf_late = self.mx_late = 0.0
        self.tau_peak = 0.0
        self.t_end = 0.0
        self.final = (0.0, 0.0, 0.0)
        self.n_learned = 0
        self.n_covered = 0
        self.su = self.sdu = 0.0
        self.zeta_peak = 0.0
        self.sfs_late = 0.0
        self.losses_late = 0
        self.sdtau_late = self.stau_late = 0.0
        self.n_dtau = 0
        self.w_late0 = math.nan
        self.prev: tuple[bool, float, float] | None = None
        """(contact, tau1, tau2) of the last step added."""
        self.window: tuple[float, float, float, int] = (math.nan, 0.0, 0.0, 0)
        """(start time [s], sum of |d tau|^2, sum of |tau|^2, steps) of the chatter block."""
        self.chattering_since = math.nan
        """Start [s] of the run of chattering blocks that ends at the last block, or NaN."""
        self.chatter_notes: list[tuple[float, str]] = []
        """(t [s], warning) of the first run of chattering blocks that lasted CHATTER_WINDOW,
        when it had (later runs are not noted again: the verdict judges the whole late
        window); the episode loop takes it (:meth:`pop_chatter_notes`) for /events."""
        self._noted = False

    def add(self, steps: Sequence[Step]) -> None:
        """Steps in time order: force error F - F_s [N], x2 error [m], contact, max |tau_i|
        [N m], and the last one's adaptive state (beta_hat [N m], |W^|, max zeta)."""
        if not steps:
            return
        late_start = self.late_start - 1e-12
        n, n_late, n_contact = self.n, self.n_late, self.n_contact
        sf, sx, sf_late, sx_late = self.sf, self.sx, self.sf_late, self.sx_late
        mf, mx, mf_late, mx_late = self.mf, self.mx, self.mf_late, self.mx_late
        tau_peak = self.tau_peak
        n_learned, n_covered, su, sdu = self.n_learned, self.n_covered, self.su, self.sdu
        learned_start = LEARNED_START - 1e-12
        zeta_peak = self.zeta_peak
        sfs_late, losses, sdtau, stau, n_dtau = (self.sfs_late, self.losses_late, self.sdtau_late,
                                                 self.stau_late, self.n_dtau)  # fmt: skip
        prev = self.prev
        if prev is None:
            first = steps[0]
            prev = (first.contact, first.tau1, first.tau2)
        was_contact, p1, p2 = prev
        w0, wd, wt, n_block = self.window
        if w0 != w0:  # NaN: the first step opens the first block
            w0 = steps[0].t
        chatter_limit = CHATTER_SHARE * CHATTER_SHARE
        for t, _q1, _q2, _dq1, _dq2, _x1, x2, force, _measured, contact, tau1, tau2, c, u1, u2 in steps:
            f_err = force - c.F_s
            x2_err = x2 - c.x_s2
            af, ax = abs(f_err), abs(x2_err)
            sf += f_err * f_err
            sx += x2_err * x2_err
            # "if b > a: a = b" is max(a, b), NaN included, without a call
            if af > mf:
                mf = af
            if ax > mx:
                mx = ax
            d1, d2 = tau1 - p1, tau2 - p2
            dsq, tsq = d1 * d1 + d2 * d2, tau1 * tau1 + tau2 * tau2
            if t >= late_start:
                if not n_late:
                    self.w_late0 = c.w_norm
                n_late += 1
                sf_late += f_err * f_err
                sx_late += x2_err * x2_err
                if af > mf_late:
                    mf_late = af
                if ax > mx_late:
                    mx_late = ax
                sfs_late += abs(c.F_s)
                losses += was_contact and not contact
                sdtau += dsq
                stau += tsq
                n_dtau += 1
            wd += dsq
            wt += tsq
            n_block += 1
            if t - w0 >= CHATTER_BLOCK:
                if wd >= chatter_limit * wt and wt > 0.0:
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
            was_contact, p1, p2 = contact, tau1, tau2
            n_contact += contact
            a1, a2 = abs(tau1), abs(tau2)
            if a1 > tau_peak:
                tau_peak = a1
            if a2 > tau_peak:
                tau_peak = a2
            z = c.zeta_max
            if z > ACTIVE_ZETA:
                n_covered += 1
                if z > zeta_peak:
                    zeta_peak = z
            elif z > zeta_peak:
                zeta_peak = z
            if t >= learned_start:
                n_learned += 1
                d1, d2 = c.nn_out1 - u1, c.nn_out2 - u2
                su += u1 * u1 + u2 * u2
                sdu += d1 * d1 + d2 * d2
        n += len(steps)
        last = steps[-1]
        self.n, self.n_late, self.n_contact = n, n_late, n_contact
        self.sf, self.sx, self.sf_late, self.sx_late = sf, sx, sf_late, sx_late
        self.mf, self.mx, self.mf_late, self.mx_late = mf, mx, mf_late, mx_late
        self.tau_peak, self.t_end = tau_peak, last.t
        self.n_learned, self.n_covered, self.su, self.sdu = n_learned, n_covered, su, sdu
        self.zeta_peak = zeta_peak
        self.sfs_late, self.losses_late, self.sdtau_late, self.stau_late, self.n_dtau = (
            sfs_late, losses, sdtau, stau, n_dtau)
        self.prev = (was_contact, p1, p2)
        self.window = (w0, wd, wt, n_block)
        self.final = (last.cmd.beta_hat, last.cmd.w_norm, last.cmd.zeta_max)

    def pop_chatter_notes(self) -> list[tuple[float, str]]:
        """The chatter warnings since the last call, oldest first."""
        out, self.chatter_notes = self.chatter_notes, []
        return out

    def result(self, status: str, reason: str) -> Metrics:
        def rms(s: float, n: int) -> float:
            return math.sqrt(s / n) if n else math.nan

        late = self.n_late > 0
        return Metrics(
            status=status,
            reason=reason,
            steps=self.n,
            t_end=self.t_end,
            force_rms=rms(self.sf, self.n),
            force_max=self.mf if self.n else math.nan,
            force_rms_late=rms(self.sf_late, self.n_late),
            force_max_late=self.mf_late if late else math.nan,
            x2_rms=rms(self.sx, self.n),
            x2_max=self.mx if self.n else math.nan,
            x2_rms_late=rms(self.sx_late, self.n_late),
            x2_max_late=self.mx_late if late else math.nan,
            contact_fraction=self.n_contact / self.n if self.n else 0.0,
            tau_peak=self.tau_peak,
            beta_hat=self.final[0],
            w_norm=self.final[1],
            zeta_max=self.final[2],
            u_rms=rms(self.su, self.n_learned),
            nn_share=1.0 - math.sqrt(self.sdu / self.su) if self.su > 0.0 else math.nan,
            coverage=self.n_covered / self.n if self.n else 0.0,
            zeta_peak=self.zeta_peak,
            force_ref_late=self.sfs_late / self.n_late if late else math.nan,
            contact_losses_late=self.losses_late,
            chatter_late=math.sqrt(self.sdtau_late / self.stau_late) if self.stau_late > 0.0 else math.nan,
            w_norm_late_start=self.w_late0,
        )
