"""Per-episode metrics, accumulated from batches of step rows (memory flat in episode length)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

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
    the first step of t >= 2 s. null_rms_late: RMS of |H- (dq - dq_s)|, the redundant
    velocity error of the theorem's third claim, over t >= 2 s [rad/s] (0 on a square arm);
    tool_angle_rms_late: RMS of the last link's angle from its start there [rad];
    centring_late: the mean of the joint-centring measure |q - q_c|^2 / 2 there [rad^2].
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
    null_rms_late: float = math.nan
    tool_angle_rms_late: float = math.nan
    centring_late: float = math.nan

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
        if self.null_rms_late > 0.0:  # an arm with more joints than the task has coordinates
            rows.append(("|H- (dq - dq_s)| RMS, tool angle RMS, t>=2 s",
                         late(f"{self.null_rms_late:.3g} rad/s, {self.tool_angle_rms_late:.3g} rad")))
        rows.extend(extra)
        width = max(len(k) for k, _ in rows)
        return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)


def _sum(total: float, values: np.ndarray) -> float:
    """total + values[0] + values[1] + ..., added in that order: the same float however the
    rows were split into batches (numpy's own sum is pairwise, so it depends on the split)."""
    if not len(values):
        return total
    return float(np.cumsum(np.concatenate([[total], values]))[-1])


def _squares(total: float, a: np.ndarray) -> float:
    """total plus the squares of a's rows (a pair's two squares summed first), in row order
    (NaN if one is NaN) [a's unit squared]."""
    sq = a * a
    return _sum(total, sq.sum(axis=1) if sq.ndim == 2 else sq)


def _peak(values: np.ndarray, peak: float) -> float:
    """The largest of peak and the values, a NaN value never the largest [their unit]."""
    return float(np.fmax.reduce(values, axis=None, initial=peak))


def _block_end(t: np.ndarray, i: int, w0: float) -> int:
    """The first row from i on with t - w0 >= CHATTER_BLOCK, len(t) if none (t [s] in time order)."""
    j = i + int(np.searchsorted(t[i:], w0 + CHATTER_BLOCK))
    # w0 + CHATTER_BLOCK is rounded: the block ends where t - w0 itself reaches it
    while j > i and t[j - 1] - w0 >= CHATTER_BLOCK:
        j -= 1
    while j < len(t) and not t[j] - w0 >= CHATTER_BLOCK:
        j += 1
    return j


class MetricsAccumulator:
    """Running sums for :class:`Metrics` (memory flat in episode length); add rows in batches."""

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
        self.snull_late = self.stool_late = self.scentring_late = 0.0
        self.w_late0 = math.nan
        self.last: np.ndarray | None = None
        """A copy of the last row added, (1,) ROW (the caller may reuse its buffer): the next
        batch's first row changes from it."""
        self.window: tuple[float, float, float, int] = (math.nan, 0.0, 0.0, 0)
        """(start time [s], sum of |d tau|^2, sum of |tau|^2, steps) of the chatter block."""
        self.chattering_since = math.nan
        """Start [s] of the run of chattering blocks that ends at the last block, or NaN."""
        self.chatter_notes: list[tuple[float, str]] = []
        """(t [s], warning) of the first run of chattering blocks that lasted CHATTER_WINDOW,
        when it had (later runs are not noted again: the verdict judges the whole late
        window); the episode loop takes it (:meth:`pop_chatter_notes`) for /events."""
        self._noted = False

    @np.errstate(invalid="ignore", over="ignore")  # inf - inf and overflow give NaN and inf, as floats do
    def add(self, rows: np.ndarray) -> None:
        """Rows (k,) of :data:`hfpc.sim.record.ROW` in time order, following the last batch:
        force error F - F_s [N], x2 error [m], contact, |tau_i| and its change from the row
        before [N m], the unknown torque u and the network's share of it over t >= 10 s
        [N m], RBF coverage, and the last row's adaptive state (beta_hat [N m], |W^|, max zeta)."""
        if not len(rows):
            return
        t = np.ascontiguousarray(rows["t"])
        late = t >= self.late_start - 1e-12
        # each row after the one before it: the last row added (the episode's first row: itself)
        before = rows[:1] if self.last is None else self.last
        tau, contact = (np.concatenate([before[name], rows[name]]) for name in ("tau", "contact"))
        d_tau, tau = np.diff(tau, axis=0), tau[1:]
        dsq, tsq = (d_tau * d_tau).sum(axis=1), (tau * tau).sum(axis=1)
        self._add_errors(rows["force"] - rows["force_des"], rows["x"][:, 1] - rows["x_des"][:, 1], late)
        if not self.n_late and late.any():
            self.w_late0 = float(rows["w_norm"][np.argmax(late)])
        self.n_late += int(np.count_nonzero(late))
        self.sfs_late = _sum(self.sfs_late, np.abs(rows["force_des"][late]))
        self.snull_late = _squares(self.snull_late, rows["null_error"][late])
        self.stool_late = _squares(self.stool_late, rows["tool_angle"][late])
        self.scentring_late = _sum(self.scentring_late, rows["centring"][late])
        self.losses_late += int(np.count_nonzero(((contact[:-1] != 0.0) & (contact[1:] == 0.0))[late]))
        self.sdtau_late = _sum(self.sdtau_late, dsq[late])
        self.stau_late = _sum(self.stau_late, tsq[late])
        self._watch_chatter(t, dsq, tsq)
        self.n += len(rows)
        self.n_contact += int(np.count_nonzero(contact[1:]))
        self.tau_peak = _peak(np.abs(tau), self.tau_peak)
        self._add_network(rows, t >= LEARNED_START - 1e-12)
        self.last, last = rows[-1:].copy(), rows[-1]
        self.t_end = float(last["t"])
        self.final = (float(last["beta_hat"]), float(last["w_norm"]), float(last["zeta_max"]))

    def _add_errors(self, f_err: np.ndarray, x_err: np.ndarray, late: np.ndarray) -> None:
        """Sums of squares and maxima of |F - F_s| [N] and |x2 - x2s| [m], all rows and late ones."""
        af, ax = np.abs(f_err), np.abs(x_err)
        self.sf = _squares(self.sf, f_err)
        self.sx = _squares(self.sx, x_err)
        self.mf, self.mx = _peak(af, self.mf), _peak(ax, self.mx)
        self.sf_late = _squares(self.sf_late, f_err[late])
        self.sx_late = _squares(self.sx_late, x_err[late])
        self.mf_late, self.mx_late = _peak(af[late], self.mf_late), _peak(ax[late], self.mx_late)

    def _add_network(self, rows: np.ndarray, learned: np.ndarray) -> None:
        """RBF coverage and largest activation (all rows); |u|^2 and |nn_out - u|^2 [N^2 m^2]
        over the ``learned`` rows."""
        z = rows["zeta_max"]
        self.n_covered += int(np.count_nonzero(z > ACTIVE_ZETA))
        self.zeta_peak = _peak(z, self.zeta_peak)
        u = rows["unknown_torque"][learned]
        self.n_learned += len(u)
        self.su = _squares(self.su, u)
        self.sdu = _squares(self.sdu, rows["nn_out"][learned] - u)

    def _watch_chatter(self, t: np.ndarray, dsq: np.ndarray, tsq: np.ndarray) -> None:
        """The rows' |d tau|^2 and |tau|^2 [N^2 m^2] into the chatter blocks: a block closes at
        its first row with t - (its start) >= CHATTER_BLOCK, that row included, and the next
        opens at that row's t; the first row of the episode opens the first."""
        w0, wd, wt, n_block = self.window
        if math.isnan(w0):
            w0 = float(t[0])
        i = 0
        while (j := _block_end(t, i, w0)) < len(t):
            wd, wt = _sum(wd, dsq[i:j + 1]), _sum(wt, tsq[i:j + 1])
            self._close_block(float(t[j]), w0, wd, wt, n_block + j + 1 - i)
            w0, wd, wt, n_block, i = float(t[j]), 0.0, 0.0, 0, j + 1
        self.window = (w0, _sum(wd, dsq[i:]), _sum(wt, tsq[i:]), n_block + len(t) - i)

    def _close_block(self, t: float, w0: float, wd: float, wt: float, n_block: int) -> None:
        """The block from w0 to t [s] (sums wd, wt [N^2 m^2] over n_block rows) chatters or
        ends the run; the first run lasting CHATTER_WINDOW is noted."""
        if wd >= CHATTER_SHARE * CHATTER_SHARE * wt and wt > 0.0:
            since = self.chattering_since
            if math.isnan(since):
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
            null_rms_late=rms(self.snull_late, self.n_late),
            tool_angle_rms_late=rms(self.stool_late, self.n_late),
            centring_late=self.scentring_late / self.n_late if late else math.nan,
        )
