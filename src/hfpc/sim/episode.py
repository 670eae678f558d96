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

from hfpc.control.command import Array, Command
from hfpc.control.gains import NETWORK_CONTROLLERS
from hfpc.errors import ConfigError, DivergedError, StorageError
from hfpc.scenario import Scenario
from hfpc.sim.build import make_sim
from hfpc.sim.metrics import ACTIVE_ZETA, Metrics, MetricsAccumulator
from hfpc.sim.step import Sim, Step
from hfpc.sim.verdict import Verdict, judge

if TYPE_CHECKING:
    import foxglove

    from hfpc.log.writer import EpisodeLog

LOG_BATCH: Final = 200
"""Steps gathered before metrics and the log take them at once (one tight loop each).
With an on_step hook (live view, video, pacing) every step is handed over at once, so
what the hook shows or logs comes after the state it belongs to."""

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

RECORD_BYTES_PER_STEP: Final = 3000
"""Memory one step takes with record=True [bytes]: the kept Step and Command objects and the
arrays :func:`series` makes of them (2.9 kB measured with tracemalloc on the paper episode)."""
MAX_RECORD_BYTES: Final = 2 * 1024**3
"""record=True is refused for an episode whose series would take more than this [bytes]."""

OnStep = Callable[[Step], None]


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised like Ctrl-C's KeyboardInterrupt (hfpc.cli installs the handler)."""

    signum = signal.SIGTERM


def check_record_memory(scenario: Scenario) -> None:
    """ConfigError if record=True would keep more than MAX_RECORD_BYTES in memory."""
    need = scenario.n_steps * RECORD_BYTES_PER_STEP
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


def divergence(st: Step) -> str | None:
    """Why this step counts as diverged, or None."""
    t, _q1, _q2, _dq1, _dq2, _x1, x2, force, _measured, _contact, tau1, tau2, cmd, _u1, _u2 = st
    a1, a2 = abs(tau1), abs(tau2)
    tau_abs = a2 if a2 > a1 else a1
    x_err = x2 - cmd.x_s2
    if tau_abs <= DIVERGED_TORQUE and abs(force) <= DIVERGED_FORCE and not abs(x_err) > DIVERGED_POSITION:
        return None  # NaN fails every comparison, so this is the common case only
    if not (math.isfinite(st.tau1) and math.isfinite(st.tau2)):
        return f"non-finite tau at t = {st.t:.4f} s"
    if tau_abs > DIVERGED_TORQUE:
        return f"torque {tau_abs:.4g} N m beyond {DIVERGED_TORQUE:g} N m at t = {st.t:.4f} s"
    if not math.isfinite(st.force) or abs(st.force) > DIVERGED_FORCE:
        return f"contact force {st.force:.4g} N beyond {DIVERGED_FORCE:g} N at t = {st.t:.4f} s"
    return f"x2 error {x_err:.4g} m beyond {DIVERGED_POSITION:g} m at t = {st.t:.4f} s"


def singular_event(cmd: Command) -> tuple[str, str]:
    """(level, message) of the /events entry when H enters or leaves the damped region."""
    if cmd.singular:
        return "warning", (
            f"near-singular H: sigma_min = {cmd.sigma_min:.3g} m/rad below singular_sigma; "
            f"damped least-squares inverse, mu = {cmd.damping:.3g} m/rad"
        )
    return "info", f"H regular again: sigma_min = {cmd.sigma_min:.3g} m/rad; exact inverse"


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
    on_step: OnStep | None = None,
    context: foxglove.Context | None = None,
) -> EpisodeResult:
    """Run ``scenario`` to its end or until it fails.

    log_path: write an MCAP log there (refused if it exists unless overwrite).
    context: the foxglove Context the log writes into (default a new one); see
    :mod:`hfpc.view.live` for one that also feeds a WebSocket server and /camera/side.
    record: keep the time series in memory (:func:`series`; the CLI does not, the log
    holds them). on_step: called with every Step. The episode never raises for a
    failing simulation: the status says why (a failed log write, e.g. a full disk: status
    "error", the reason says so, the log stops there and stays at its ``.part``).
    SIGINT and SIGTERM end the episode cleanly with status "interrupted" (see
    :class:`_StopFlag`); ``stop_signal`` says which.
    """
    if record:
        check_record_memory(scenario)
    sim = make_sim(scenario)
    acc = MetricsAccumulator()
    kept: list[Step] | None = [] if record else None
    log = None
    status, reason = "completed", f"reached t = {scenario.duration:g} s"
    stop = _StopFlag()
    raised: list[str] = []  # warnings raised while the episode runs (torque chatter)
    with stop:  # from before the log opens: a signal from here on ends the episode cleanly
        if log_path is not None:
            from hfpc.log.metadata import open_episode_log

            log = open_episode_log(scenario, sim.model_xml, log_path, overwrite, context=context)
        try:
            with sim.running():
                why = _loop(sim, scenario.n_steps, acc, kept, log, on_step, stop, raised)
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
        series=series(kept) if kept is not None else {},
        log_path=final,
        model_xml=sim.model_xml,
        stop_signal=stop.signum,
        verdict=verdict,
    )


def _loop(sim: Sim, n_steps: int, acc: MetricsAccumulator, kept: list[Step] | None,
          log: EpisodeLog | None, on_step: OnStep | None, stop: _StopFlag, chatter: list[str]) -> str | None:
    """The steps of :func:`run_episode`. Every step goes into a batch that metrics, the
    kept series and the log take at once; then on_step, the checks and the events (a run of
    torque chatter is logged, and added to ``chatter``, at the time).
    Returns why the episode diverged, or None."""
    step, warnings, faults = sim.step, sim.warnings, sim.faults
    batch: list[Step] = []
    add = batch.append
    size = 1 if on_step is not None else LOG_BATCH
    left = size

    def hand_over() -> None:
        """Metrics, series and log take the batch; a new batch starts first, so a failing
        write cannot hand the same steps over twice."""
        nonlocal batch, add, left
        full, batch = batch, []
        add, left = batch.append, size
        acc.add(full)
        if kept is not None:
            kept.extend(full)
        if log is not None and full:
            log.write(full)

    def event(t: float, level: str, message: str) -> None:
        """An /events entry after the steps gathered so far (the file stays in time order)."""
        if log is not None:
            hand_over()
            log.event(t, level, message)

    singular = False
    why: str | None = None
    try:
        for _ in range(n_steps):
            if stop.requested:
                raise KeyboardInterrupt
            st = step()
            add(st)
            left -= 1
            if not left:
                hand_over()
            if on_step is not None:
                on_step(st)
            why = divergence(st)
            if acc.chatter_notes:
                for t_note, note in acc.pop_chatter_notes():
                    chatter.append(note)
                    event(t_note, "warning", note)
            if st.cmd.singular != singular:
                singular = st.cmd.singular
                event(st.t, *singular_event(st.cmd))
            if faults.notes and log is not None:
                for t_move, offset in faults.pop_wall_moves():
                    log.wall_moved(t_move, offset)
                for t_note, note in faults.pop_notes():
                    event(t_note, "warning", note)
            for w in warnings():  # any warning ends the episode, so each is logged once
                event(st.t, "warning", w)
                why = why or w
            if why is not None:
                break
    finally:
        hand_over()  # the steps done, whatever ended the loop
    return why


def series(steps: list[Step]) -> dict[str, Array]:
    """The time series of an episode's steps, one row per step.

    t [s], q [rad], dq [rad/s], x, x_des [m], force, measured, force_des [N], tau,
    h_hat, nn_out, robust, u (the unknown torque) [N m], r [rad/s], beta_hat [N m], w_norm, zeta_max,
    lyapunov [J], contact (0/1).
    """
    c = [st.cmd for st in steps]

    def pair(a: list[float], b: list[float]) -> Array:
        return np.array([a, b], dtype=float).T.reshape(-1, 2)

    return {
        "t": np.array([st.t for st in steps]),
        "q": pair([st.q1 for st in steps], [st.q2 for st in steps]),
        "dq": pair([st.dq1 for st in steps], [st.dq2 for st in steps]),
        "x": pair([st.x1 for st in steps], [st.x2 for st in steps]),
        "x_des": pair([k.x_s1 for k in c], [k.x_s2 for k in c]),
        "force": np.array([st.force for st in steps]),
        "measured": np.array([st.measured for st in steps]),
        "force_des": np.array([k.F_s for k in c]),
        "tau": pair([st.tau1 for st in steps], [st.tau2 for st in steps]),
        "r": pair([k.r1 for k in c], [k.r2 for k in c]),
        "h_hat": pair([k.h_hat1 for k in c], [k.h_hat2 for k in c]),
        "nn_out": pair([k.nn_out1 for k in c], [k.nn_out2 for k in c]),
        "robust": pair([k.robust1 for k in c], [k.robust2 for k in c]),
        "u": pair([st.u1 for st in steps], [st.u2 for st in steps]),
        "beta_hat": np.array([k.beta_hat for k in c]),
        "w_norm": np.array([k.w_norm for k in c]),
        "zeta_max": np.array([k.zeta_max for k in c]),
        "lyapunov": np.array([k.lyapunov for k in c]),
        "contact": np.array([float(st.contact) for st in steps]),
    }


def raise_terminated(signum: int, frame: object) -> None:
    """A SIGTERM handler that raises :class:`Terminated` (as SIGINT raises KeyboardInterrupt)."""
    raise Terminated()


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
