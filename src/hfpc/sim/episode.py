"""Run one episode: plant + controller for the scenario's duration, with metrics,
optional time series and an optional MCAP log that is closed whatever happens."""

from __future__ import annotations

import math
import signal
import threading
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, cast

import numpy as np

from hfpc.control.fast import FastPaperController
from hfpc.dynamics import Array
from hfpc.errors import DivergedError
from hfpc.scenario import Scenario
from hfpc.sim.factory import make_sim
from hfpc.sim.metrics import Metrics, MetricsAccumulator
from hfpc.sim.mujoco_sim import MujocoSim
from hfpc.sim.series import SeriesRecorder
from hfpc.sim.step import PlantSim, StepRecord

if TYPE_CHECKING:
    import foxglove

    from hfpc.control.law import Diagnostics
    from hfpc.log.state_schema import StateRow
    from hfpc.log.writer import EpisodeLog

LEAN_LOG_BATCH = 200
"""State rows the lean loop gathers before handing them to the log at once. The plain
loop, which may feed a live viewer, leaves batching to EpisodeLog (50 rows: 50 ms at
real time); nobody watches the lean loop live, and longer batches are ~0.3 us a step
cheaper (the simulation and the logger take turns less often)."""

DIVERGED_FORCE = 1.0e4
"""|F| beyond this [N] ends the episode as diverged (500 x the paper's reference)."""
DIVERGED_POSITION = 2.0
"""|x - x_s| beyond this [m] ends the episode as diverged (longer than the arm)."""
DIVERGED_TORQUE = 1.0e5
"""|tau_i| beyond this [N m] ends the episode as diverged (about 100 x the paper run's peak,
922 N m; MuJoCo itself zeroes a control beyond 1e10 with mjWARN_BADCTRL)."""


@dataclass
class EpisodeResult:
    """What an episode produced: metrics, time series (if recorded), the log path."""

    scenario: Scenario
    metrics: Metrics
    series: dict[str, Array] = field(default_factory=dict)
    log_path: Path | None = None
    model_xml: str = ""

    @property
    def ok(self) -> bool:
        return self.metrics.status == "completed"


def divergence(rec: StepRecord, x_err: float) -> str | None:
    """Why this step counts as diverged, or None (plain-float checks first: ~0.5 us)."""
    isfinite = math.isfinite
    if not (isfinite(rec.q1) and isfinite(rec.q2) and isfinite(rec.dq1) and isfinite(rec.dq2)
            and isfinite(rec.tau1) and isfinite(rec.tau2)):
        for name, v in (("q", rec.q), ("dq", rec.dq), ("tau", rec.tau)):
            if not np.all(np.isfinite(v)):
                return f"non-finite {name} at t = {rec.t:.4f} s"
    tau_peak = max(abs(rec.tau1), abs(rec.tau2))
    if tau_peak > DIVERGED_TORQUE:
        return f"torque {tau_peak:.4g} N m beyond {DIVERGED_TORQUE:g} N m at t = {rec.t:.4f} s"
    if not isfinite(rec.force) or abs(rec.force) > DIVERGED_FORCE:
        return f"contact force {rec.force:.4g} N beyond {DIVERGED_FORCE:g} N at t = {rec.t:.4f} s"
    if abs(x_err) > DIVERGED_POSITION:
        return f"x2 error {x_err:.4g} m beyond {DIVERGED_POSITION:g} m at t = {rec.t:.4f} s"
    return None


def run_episode(
    scenario: Scenario,
    *,
    log_path: Path | None = None,
    overwrite: bool = False,
    record: bool = True,
    on_step: Callable[[StepRecord], None] | None = None,
    context: foxglove.Context | None = None,
) -> EpisodeResult:
    """Run ``scenario`` to its end or until it fails.

    log_path: write an MCAP log there (refused if it exists unless overwrite).
    context: the foxglove Context the log writes into (default a new one); see
    :mod:`hfpc.live` for one that also feeds a WebSocket server and /camera/side.
    record: keep time series in memory (the CLI does not: the log holds them).
    The episode never raises for a failing simulation: the status says why.
    """
    sim = make_sim(scenario)
    n_steps = scenario.n_steps
    acc = MetricsAccumulator()
    rec_series = SeriesRecorder(n_steps) if record else None
    log = _open_log(scenario, sim.model_xml, log_path, overwrite, context) if log_path is not None else None
    status, reason = "completed", f"reached t = {scenario.duration:g} s"
    stop = _StopFlag()
    try:
        with _running(sim), stop:
            if isinstance(sim, MujocoSim) and sim.fast and rec_series is None and on_step is None:
                why = _lean_loop(sim, n_steps, acc, log, stop)  # nobody needs a StepRecord
            else:
                why = _plain_loop(sim, n_steps, acc, rec_series, log, on_step, stop)
            if why is not None:
                status, reason = "diverged", why
    except KeyboardInterrupt:
        status, reason = "interrupted", "interrupted by the user (Ctrl-C)"
    except DivergedError as exc:
        status, reason = "diverged", str(exc)
    except Exception as exc:  # the simulation failed: record why, keep the log
        status, reason = "error", f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
    finally:
        final: Path | None = log.close(status, reason) if log is not None else None
    metrics = acc.result(status, reason)
    return EpisodeResult(
        scenario=scenario,
        metrics=metrics,
        series=rec_series.arrays() if rec_series is not None else {},
        log_path=final,
        model_xml=sim.model_xml,
    )


def _plain_loop(
    sim: PlantSim,
    n_steps: int,
    acc: MetricsAccumulator,
    rec_series: SeriesRecorder | None,
    log: EpisodeLog | None,
    on_step: Callable[[StepRecord], None] | None,
    stop: _StopFlag,
) -> str | None:
    """The steps of :func:`run_episode`, one StepRecord each: metrics, time series, log
    rows, on_step, then the checks and events. Returns why the episode diverged, or None."""
    warned: set[str] = set()
    faults = getattr(sim, "faults", None)
    singular = False
    step, add = sim.step, acc.add
    for _ in range(n_steps):
        if stop.requested:
            raise KeyboardInterrupt
        rec = step()
        x2_err = rec.x2 - rec.x_des2
        add(
            rec.t,
            rec.force - rec.force_des,
            x2_err,
            rec.contact,
            max(abs(rec.tau1), abs(rec.tau2)),
            rec.beta_hat,
            rec.w_norm,
            rec.zeta_max,
        )
        if rec_series is not None:
            rec_series.add(rec, rec.x_des, rec.force_des)
        if log is not None:
            log.log_row((
                rec.t, rec.q1, rec.q2, rec.dq1, rec.dq2, rec.x1, rec.x2, rec.x_des1,
                rec.x_des2, rec.force, rec.force_des, rec.tau1, rec.tau2, rec.r1, rec.r2,
                rec.beta_hat, rec.w_norm, rec.zeta_max, rec.contact,
            ))
        if on_step is not None:
            on_step(rec)
        why = divergence(rec, x2_err)
        if rec.singular != singular:
            singular = rec.singular
            if log is not None:
                log.event(rec.t, *singular_event(rec.cmd.diagnostics))
        if faults is not None and faults.notes and log is not None:
            for t_move, offset in faults.pop_wall_moves():
                log.wall_moved(t_move, offset)
            for t_note, note in faults.pop_notes():
                log.event(t_note, "warning", note)
        for w in sim.warnings():
            if w not in warned:
                warned.add(w)
                if log is not None:
                    log.event(rec.t, "warning", w)
                why = why or w
        if why is not None:
            return why
    return None


def _lean_loop(
    sim: MujocoSim, n_steps: int, acc: MetricsAccumulator, log: EpisodeLog | None, stop: _StopFlag
) -> str | None:
    """The loop of :func:`run_episode` for a MujocoSim on the fast path when no StepRecord
    is needed (no time series, no on_step): the same steps, metrics, log rows, events and
    checks in the same order, on the plain values of :meth:`MujocoSim.step_values`.

    MetricsAccumulator.add is inlined on local floats (the same operations in the same
    order: ``if b > a: a = b`` is ``a = max(a, b)``), written back to ``acc`` at the end
    whatever happens; a StepRecord is built only for the rare slow branches (divergence
    message). Returns why the episode diverged, or None. tests/test_episode.py checks
    that metrics and the log are bit-identical to the plain loop's.
    """
    step, warnings = sim.value_stepper(), sim.warnings
    fast = cast(FastPaperController, sim.controller)  # sim.fast
    faults = sim.faults
    rows: list[StateRow] = []
    add_row = rows.append
    log_rows = log.log_rows if log is not None else None
    rows_left = LEAN_LOG_BATCH

    def hand_over() -> None:
        """Give the log the rows gathered so far; a new batch starts first, so a failing
        write cannot hand the same rows over twice."""
        nonlocal rows, add_row, rows_left
        full, rows = rows, []
        add_row, rows_left = rows.append, LEAN_LOG_BATCH
        if full and log_rows is not None:
            log_rows(full)

    def event(t: float, level: str, message: str) -> None:
        """log.event after the rows gathered so far (the file stays in time order)."""
        if log is not None:
            hand_over()
            log.event(t, level, message)
    late_start = acc.late_start - 1e-12
    n, n_late, n_contact = acc.n, acc.n_late, acc.n_contact
    sf, sx, sf_late, sx_late = acc.sf, acc.sx, acc.sf_late, acc.sx_late
    mf, mx, mf_late, mx_late = acc.mf, acc.mx, acc.mf_late, acc.mx_late
    tau_peak, t_end, last = acc.tau_peak, acc.t_end, None
    singular = False
    warned: set[str] = set()
    why: str | None = None
    try:
        for _ in range(n_steps):
            if stop.requested:
                raise KeyboardInterrupt
            t, q1, q2, dq1, dq2, x1, x2, force, measured, contact, tau1, tau2, st = step()
            # MetricsAccumulator.add(t, force - F_s, x2 - x2s, contact, max |tau_i|, ...)
            f_err = force - st.F_s
            x2_err = x2 - st.x_s2
            n += 1
            t_end = t
            af, ax = abs(f_err), abs(x2_err)
            sf += f_err * f_err
            sx += x2_err * x2_err
            if af > mf:
                mf = af
            if ax > mx:
                mx = ax
            if t >= late_start:
                n_late += 1
                sf_late += f_err * f_err
                sx_late += x2_err * x2_err
                if af > mf_late:
                    mf_late = af
                if ax > mx_late:
                    mx_late = ax
            n_contact += contact
            a1, a2 = abs(tau1), abs(tau2)
            tau_abs = a2 if a2 > a1 else a1  # max(a1, a2)
            if tau_abs > tau_peak:
                tau_peak = tau_abs
            last = st
            if log_rows is not None:
                add_row((
                    t, q1, q2, dq1, dq2, x1, x2, st.x_s1, st.x_s2, force, st.F_s, tau1, tau2,
                    st.r1, st.r2, st.beta_hat, st.w_norm, st.zeta_max, contact,
                ))  # fmt: skip
                rows_left -= 1
                if not rows_left:
                    hand_over()
            # divergence() is None whenever these hold (q, dq are finite: step_values
            # raised otherwise; NaN fails every comparison): ask it only when one fails
            if not (tau_abs <= DIVERGED_TORQUE and abs(force) <= DIVERGED_FORCE
                    and not abs(x2_err) > DIVERGED_POSITION):
                rec = StepRecord(
                    t, q1, q2, dq1, dq2, x1, x2, force, measured, contact, tau1, tau2, st.r1,
                    st.r2, st.beta_hat, st.w_norm, st.zeta_max, st.x_s1, st.x_s2, st.F_s,
                    st.singular, lazy=(fast.command_from, st),
                )  # fmt: skip
                why = divergence(rec, x2_err)
            if st.singular != singular:
                singular = st.singular
                event(t, *singular_event(fast.diagnostics(st)))
            if faults.notes and log is not None:
                for t_move, offset in faults.pop_wall_moves():
                    log.wall_moved(t_move, offset)
                for t_note, note in faults.pop_notes():
                    event(t_note, "warning", note)
            for w in warnings():  # the first new warning ends the episode
                if w not in warned:
                    warned.add(w)
                    event(t, "warning", w)
                    why = why or w
            if why is not None:
                break
    finally:
        hand_over()  # the steps done, whatever ended the loop
        acc.n, acc.n_late, acc.n_contact = n, n_late, n_contact
        acc.sf, acc.sx, acc.sf_late, acc.sx_late = sf, sx, sf_late, sx_late
        acc.mf, acc.mx, acc.mf_late, acc.mx_late = mf, mx, mf_late, mx_late
        acc.tau_peak, acc.t_end = tau_peak, t_end
        if last is not None:
            acc.final = (last.beta_hat, last.w_norm, last.zeta_max)
    return why


def singular_event(diag: Diagnostics) -> tuple[str, str]:
    """(level, message) of the /events entry when H enters or leaves the damped region."""
    if diag.singular:
        return "warning", (
            f"near-singular H: sigma_min = {diag.sigma_min:.3g} m/rad below singular_sigma; "
            f"damped least-squares inverse, mu = {diag.damping:.3g} m/rad"
        )
    return "info", f"H regular again: sigma_min = {diag.sigma_min:.3g} m/rad; exact inverse"


class _StopFlag:
    """Within the block, Ctrl-C (SIGINT) sets ``requested`` instead of raising at a random
    point (inside the MuJoCo callback or the log writer): the episode loop checks it
    once per step and ends cleanly with status "interrupted". A second Ctrl-C raises
    KeyboardInterrupt as usual. Only in the main thread and only if Python's default
    handler is installed; otherwise a no-op."""

    def __init__(self) -> None:
        self.requested = False
        self._previous: object = None

    def _handler(self, signum: int, frame: object) -> None:
        self.requested = True
        signal.signal(signal.SIGINT, signal.default_int_handler)

    def __enter__(self) -> _StopFlag:
        if threading.current_thread() is threading.main_thread() and (
            signal.getsignal(signal.SIGINT) is signal.default_int_handler
        ):
            self._previous = signal.signal(signal.SIGINT, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)  # type: ignore[arg-type]
            self._previous = None


class _running:
    """``sim.running()`` when the sim has one (MuJoCo's callback), else nothing."""

    def __init__(self, sim: object) -> None:
        self._cm = getattr(sim, "running", None)
        self._ctx: object = None

    def __enter__(self) -> None:
        if self._cm is not None:
            self._ctx = self._cm()
            self._ctx.__enter__()  # type: ignore[attr-defined]

    def __exit__(self, *exc: object) -> None:
        if self._ctx is not None:
            self._ctx.__exit__(*exc)  # type: ignore[attr-defined]


def _open_log(
    scenario: Scenario, model_xml: str, path: Path, overwrite: bool, context: foxglove.Context | None = None
) -> EpisodeLog:
    from hfpc.log.episode_log import open_episode_log

    return open_episode_log(scenario, model_xml, path, overwrite, context=context)
