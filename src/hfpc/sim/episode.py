"""Run one episode: plant + controller for the scenario's duration, with metrics,
optional time series and an optional MCAP log that is closed whatever happens."""

from __future__ import annotations

import math
import signal
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Final

import numpy as np

from hfpc.control.command import Array
from hfpc.control.table import NETWORK_CONTROLLERS
from hfpc.errors import ConfigError, DivergedError, HfpcError, StorageError, raise_terminated
from hfpc.scenario import Scenario
from hfpc.sim import compiled
from hfpc.sim import record as step_record
from hfpc.sim.build import make_sim
from hfpc.sim.faults import fault_events
from hfpc.sim.metrics import ACTIVE_ZETA, Metrics, MetricsAccumulator
from hfpc.sim.step import Sim, halted
from hfpc.sim.verdict import Verdict, judge

if TYPE_CHECKING:
    import foxglove

    from hfpc.log.writer import EpisodeLog

BATCH: Final = 1000
"""Physics steps the compiled step runs between two visits of Python (metrics, the log,
events, signal checks): 1 s of simulation at the paper's dt, 0.3 MB of rows."""
HOOK_BATCH: Final = 20
"""The batch with an on_batch hook (live view, video, pacing, the viewer): 20 ms of
simulation at the paper's dt, so what the hook shows trails the simulation by that much."""

INERT_COVERAGE: Final = 0.01
"""A network whose largest activation exceeds ACTIVE_ZETA on fewer than this share of the
steps is inert: W^ (moved by zeta r^T) cannot learn; the episode warns."""

DIVERGED_FORCE: Final = 1.0e4
"""|F| beyond this [N] ends the episode as diverged (500 x the paper's reference)."""
DIVERGED_POSITION: Final = 2.0
"""|x2 - x2s| beyond this [m] ends the episode as diverged (longer than the arm)."""
DIVERGED_TORQUE: Final = 1.0e5
"""|tau_i| beyond this [N m] ends the episode as diverged (about 100 x the paper run's peak,
922 N m; MuJoCo itself zeroes a control beyond 1e10 with mjWARN_BADCTRL)."""

MAX_RECORD_BYTES: Final = 2 * 1024**3
"""record=True is refused for an episode whose rows would take more than this [bytes]
(:data:`hfpc.sim.step_record.BYTES_PER_STEP` per step)."""

OnBatch = Callable[[np.ndarray], None]
"""A hook called with each batch of step rows (:data:`hfpc.sim.record.ROW`), in time order."""


def check_record_memory(scenario: Scenario) -> None:
    """ConfigError if record=True would keep more than MAX_RECORD_BYTES in memory."""
    need = scenario.n_steps * step_record.BYTES_PER_STEP
    if need > MAX_RECORD_BYTES:
        raise ConfigError(
            f"record=True would keep about {need / 1e9:.3g} GB of series for {scenario.n_steps} steps "
            f"(limit {MAX_RECORD_BYTES / 1e9:.3g} GB); pass record=False (the log keeps them) "
            f"or a shorter duration / larger dt"
        )


@dataclass
class EpisodeResult:
    """What an episode produced: metrics, time series (if recorded), the log path."""

    scenario: Scenario
    metrics: Metrics
    series: dict[str, Array] = field(default_factory=dict)
    log_path: Path | None = None
    model_xml: str = ""
    stop_signal: int | None = None
    """The signal (SIGINT or SIGTERM) received during the episode, else None. The episode
    ends at the next step ("interrupted"); one that arrives in its last step or while the
    log closes leaves it "completed", with the signal still reported here."""
    warnings: list[str] = field(default_factory=list)
    """Warnings about the episode (also on the log's /events), e.g. an inert network."""
    verdict: Verdict = field(default_factory=lambda: Verdict("unjudged", ("not judged",)))
    """How well the episode tracked (:mod:`hfpc.sim.verdict`); also on /events (unless ok) and
    in the log's "result" record."""

    @property
    def ok(self) -> bool:
        return self.metrics.status == "completed"


def divergence(rows: np.ndarray) -> tuple[int, str] | None:
    """(index, why) of the first row that counts as diverged, or None: |tau_i| beyond
    DIVERGED_TORQUE or not finite, |F| beyond DIVERGED_FORCE or not finite, |x2 - x2s| beyond
    DIVERGED_POSITION."""
    tau_abs = np.abs(rows["tau"]).max(axis=1) if len(rows) else np.zeros(0)
    force, x_err = rows["force"], rows["x"][:, 1] - rows["x_des"][:, 1]
    with np.errstate(invalid="ignore"):
        fine = ((tau_abs <= DIVERGED_TORQUE) & (np.abs(force) <= DIVERGED_FORCE)
                & ~(np.abs(x_err) > DIVERGED_POSITION))
    if fine.all():
        return None
    k = int(np.argmin(fine))
    t, tau, f, xe = float(rows["t"][k]), float(tau_abs[k]), float(force[k]), float(x_err[k])
    if not np.isfinite(rows["tau"][k]).all():
        return k, f"non-finite tau at t = {t:.4f} s"
    if tau > DIVERGED_TORQUE:
        return k, f"torque {tau:.4g} N m beyond {DIVERGED_TORQUE:g} N m at t = {t:.4f} s"
    if not math.isfinite(f) or abs(f) > DIVERGED_FORCE:
        return k, f"contact force {f:.4g} N beyond {DIVERGED_FORCE:g} N at t = {t:.4f} s"
    return k, f"x2 error {xe:.4g} m beyond {DIVERGED_POSITION:g} m at t = {t:.4f} s"


def singular_event(row: np.void) -> tuple[str, str]:
    """(level, message) of the /events entry when H enters or leaves the damped region."""
    if row["singular"]:
        return "warning", (
            f"near-singular H: sigma_min = {row['sigma_min']:.3g} m/rad below singular_sigma; "
            f"damped least-squares inverse, mu = {row['damping']:.3g} m/rad"
        )
    return "info", f"H regular again: sigma_min = {row['sigma_min']:.3g} m/rad; exact inverse"


def inert_warning(scenario: Scenario, m: Metrics) -> str | None:
    """The warning text when the scenario's network is inert (see INERT_COVERAGE), else None."""
    if scenario.controller not in NETWORK_CONTROLLERS or m.steps == 0 or m.coverage >= INERT_COVERAGE:
        return None
    return (
        f"RBF network inert: its largest activation exceeded {ACTIVE_ZETA:g} on "
        f"{100 * m.coverage:.2f} % of the steps (largest {m.zeta_peak:.3g}); W^ cannot learn "
        f"(final |W^| = {m.w_norm:.3g}). Size the network from the signals: rbf_centres, "
        f"rbf_scale_force, n_centres, gamma_w_dt (as the 'learning' preset does)."
    )


def run_episode(
    scenario: Scenario,
    *,
    log_path: Path | None = None,
    overwrite: bool = False,
    record: bool = True,
    on_batch: OnBatch | None = None,
    context: foxglove.Context | None = None,
) -> EpisodeResult:
    """Run ``scenario`` to its end or until it fails.

    log_path: write an MCAP log there (refused if it exists unless overwrite).
    context: the foxglove Context the log writes into (default a new one); see
    :mod:`hfpc.view.live` for one that also feeds a WebSocket server and /camera/side.
    record: keep the rows in memory (``EpisodeResult.series``, the log's names).
    on_batch: called with every batch of rows (HOOK_BATCH steps). The episode never raises for a
    failing simulation: the status says why (a failed log write, e.g. a full disk: status
    "error", the reason says so, the log stops there and stays at its ``.part``).
    SIGINT and SIGTERM end the episode cleanly with status "interrupted" (see
    :class:`_StopFlag`); ``stop_signal`` says which.
    """
    if record:
        check_record_memory(scenario)
    compiled.ensure()
    sim = make_sim(scenario)
    acc = MetricsAccumulator()
    kept: list[np.ndarray] | None = [] if record else None
    log = None
    status, reason = "completed", f"reached t = {scenario.duration:g} s"
    stop = _StopFlag()
    raised: list[str] = []  # warnings raised while the episode runs (torque chatter)
    with stop:  # from before the log opens: a signal from here on ends the episode cleanly
        if log_path is not None:
            from hfpc.log.metadata import open_episode_log

            log = open_episode_log(scenario, sim.plant, log_path, overwrite, context=context)
        try:
            with sim.running():
                why = _loop(sim, scenario, acc, kept, log, on_batch, stop, raised)
                if why is not None:
                    status, reason = "diverged", why
        except KeyboardInterrupt as exc:
            signum = stop.signum or getattr(exc, "signum", signal.SIGINT)
            stop.signum = signum
            why = "interrupted by the user (Ctrl-C)" if signum == signal.SIGINT else "terminated by SIGTERM"
            status, reason = "interrupted", why
        except DivergedError as exc:
            status, reason = "diverged", str(exc)
        except StorageError as exc:
            kept_at = (f"; nothing more was written, the partial log stays at {log.part} (hfpc plot "
                       "reads it)") if log is not None else ""
            status, reason = "error", f"{exc} at t = {acc.t_end:.3f} s{kept_at}"
        except Exception as exc:  # the simulation failed: record why, keep the log
            status, reason = "error", f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
        finally:
            so_far = acc.result(status, reason)
            notes = [w for w in (inert_warning(scenario, so_far),) if w is not None]
            verdict = judge(so_far, scenario)
            try:
                for w in notes if log is not None and not log.write_failed else ():
                    log.event(acc.t_end, "warning", w)  # type: ignore[union-attr]
                if log is not None and not log.write_failed and verdict.poor:
                    log.event(acc.t_end, "error" if verdict.level == "failed" else "warning", verdict.line())
            except StorageError:
                pass  # the log keeps what was written; close() ends it
            final: Path | None = (log.close(status, reason, verdict.to_dict()) if log is not None
                                  else None)  # fmt: skip
    if log is not None and log.write_failed and status != "error":  # the disk filled at the very end
        status, reason = "error", (f"writing the log '{log.part}' failed at its close: {log.write_failed}; "
                                   f"the partial log stays at {log.part} (hfpc plot reads it)")
    metrics = acc.result(status, reason)
    if metrics.status != so_far.status:
        verdict = judge(metrics, scenario)
    return EpisodeResult(
        scenario=scenario,
        metrics=metrics,
        warnings=raised + notes,
        series=step_record.series(np.concatenate(kept), sim.n) if kept else {},
        log_path=final,
        model_xml=sim.model_xml,
        stop_signal=stop.signum,
        verdict=verdict,
    )


def _loop(sim: Sim, scenario: Scenario, acc: MetricsAccumulator, kept: list[np.ndarray] | None,
          log: EpisodeLog | None, on_batch: OnBatch | None, stop: _StopFlag,
          chatter: list[str]) -> str | None:
    """The batches of :func:`run_episode`: the compiled step writes a batch of rows; metrics,
    the kept rows, the hook and the log take it, with its events in time order (torque chatter,
    H entering or leaving the damped region, faults, MuJoCo's warnings). Returns why the
    episode diverged, or None."""
    size = HOOK_BATCH if on_batch is not None else BATCH
    buf, flags = step_record.empty(size, sim.n), np.zeros(size)
    state = _Transitions(scenario)
    done, n_steps = 0, scenario.n_steps
    while done < n_steps:
        if stop.requested:
            raise KeyboardInterrupt
        n = sim.steps(buf, flags, min(size, n_steps - done))
        rows = step_record.rows(buf[:n])
        if kept is not None or on_batch is not None:  # they keep the rows past this batch
            rows = rows.copy()
        diverged = divergence(rows)
        if diverged is not None:
            rows = rows[:diverged[0] + 1]
        acc.add(rows)
        noted = acc.pop_chatter_notes()
        chatter.extend(note for _t, note in noted)
        events = [(t, "warning", note) for t, note in noted] + state.events(rows, flags[:len(rows)], log)
        warnings = sim.warnings()
        end_t = float(rows["t"][-1]) if len(rows) else acc.t_end
        events += [(end_t, "warning", w) for w in warnings]
        if kept is not None:
            kept.append(rows)
        _write(log, rows, events)  # before the hook: what it logs or shows comes after the states
        if on_batch is not None and len(rows):
            on_batch(rows)
        done += len(rows)
        if diverged is not None:
            return diverged[1]
        if warnings:
            return warnings[0]
        stopped = halted(sim.blob)
        if stopped is not None:
            raise stopped
        if n == 0:
            raise HfpcError("the plant wrote no step")
    return None


def _write(log: EpisodeLog | None, rows: np.ndarray, events: list[tuple[float, str, str]]) -> None:
    """The rows and the events into the log, in time order (an event after the rows up to
    its time)."""
    if log is None:
        return
    start = 0
    for t, level, message in sorted(events, key=lambda e: e[0]):
        end = int(np.searchsorted(rows["t"], t, side="right"))
        if end > start:
            log.write(rows[start:end])
            start = end
        log.event(t, level, message)
    if start < len(rows):
        log.write(rows[start:])


class _Transitions:
    """What changes from one row to the next and becomes an event: H's damped region, the
    faults (their notes and the wall's moves, handed to the log at once)."""

    def __init__(self, s: Scenario) -> None:
        self.singular = 0.0
        self.flags = 0
        self.amounts = {"retract": s.retract_distance, "spike": s.spike_amplitude,
                        "stiffness": s.stiffness_step}

    def events(self, rows: np.ndarray, flags: np.ndarray,
               log: EpisodeLog | None) -> list[tuple[float, str, str]]:
        """(t [s], level, message) of the batch's transitions; the wall's moves go to the log."""
        if not len(rows):
            return []
        sing = rows["singular"]
        out = [(float(rows["t"][k]), *singular_event(rows[k]))
               for k in np.flatnonzero(np.diff(np.concatenate([[self.singular], sing]))).tolist()]
        self.singular = float(sing[-1])
        notes, moves, self.flags = fault_events(rows["t"], flags, self.flags, **self.amounts)
        out += [(t, "warning", note) for t, note in notes]
        for t, offset in moves:
            if log is not None:
                log.wall_moved(t, offset)
        return out


class _StopFlag:
    """Within the block, Ctrl-C (SIGINT) and SIGTERM set ``requested`` instead of raising
    at a random point (inside the MuJoCo callback or the log writer): the episode loop
    checks it once per step and ends cleanly with status "interrupted"; ``signum`` says
    which signal. A repeated SIGTERM is ignored until the block ends (schedulers, GNU
    timeout and a sweep send it more than once); a second Ctrl-C raises KeyboardInterrupt
    as usual, for a user who wants out at once. Only in the main thread; SIGINT only if
    Python's default handler is installed, SIGTERM if its handler is the default or
    :func:`raise_terminated`; otherwise a no-op."""

    def __init__(self) -> None:
        self.requested = False
        self.signum: int | None = None
        self._previous: dict[int, object] = {}

    def _handler(self, signum: int, frame: object) -> None:
        self.requested = True
        self.signum = self.signum or signum
        if signum == signal.SIGTERM:
            # the same request again (GNU timeout sends it to the command, then to its group;
            # a sweep passes it on to workers that got it too): it must not cut the log's close
            signal.signal(signum, signal.SIG_IGN)
            return
        previous = self._previous.get(signum, signal.default_int_handler)  # absent only mid-__enter__
        signal.signal(signum, previous)  # type: ignore[arg-type]

    def __enter__(self) -> _StopFlag:
        if threading.current_thread() is not threading.main_thread():
            return self
        if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
            self._previous[signal.SIGINT] = signal.signal(signal.SIGINT, self._handler)
        if signal.getsignal(signal.SIGTERM) in (signal.SIG_DFL, raise_terminated):
            self._previous[signal.SIGTERM] = signal.signal(signal.SIGTERM, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)  # type: ignore[arg-type]
        self._previous = {}
