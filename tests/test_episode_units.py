"""run_episode in-process on short ideal-plant episodes: how an episode ends (signals, a
failing hook, a non-finite state, a full disk) and what its result and log then say; the
stop flag's handlers; the record-memory guard; the texts of the inert and singular events;
the recorded series."""

from __future__ import annotations

import errno
import os
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

import foxglove
import numpy as np
import pytest
from mcap.records import Channel, Message

import hfpc.log.writer as writer
from helpers import capture_sims, enospc, fill_disk_at_close, make_rows
from hfpc.errors import ConfigError, Terminated, raise_terminated
from hfpc.log.reader import iter_records, read_attachments, read_events, read_metadata, read_states
from hfpc.scenario import Scenario
from hfpc.sim.episode import (
    BATCH,
    HOOK_BATCH,
    MAX_RECORD_BYTES,
    EpisodeResult,
    _StopFlag,
    check_record_memory,
    inert_warning,
    run_episode,
    singular_event,
)
from hfpc.sim.ideal_plant import IdealSim
from hfpc.sim.metrics import Metrics, MetricsAccumulator
from hfpc.sim.record import BYTES_PER_STEP, FIELDS, NAMES, series
from hfpc.sim.stepper import PS_Q, PS_T

SHORT = Scenario(plant="ideal", duration=0.2)
"""200 steps of the paper's law on the analytic arm: well under a second to build and run;
10 batches of HOOK_BATCH steps when a hook is given."""

ENOSPC = f"{os.strerror(errno.ENOSPC)} (errno {errno.ENOSPC})"
"""How the log names a full disk."""


@contextmanager
def handlers(sigterm: Any = raise_terminated) -> Iterator[None]:
    """Python's own SIGINT handler and ``sigterm`` for SIGTERM (by default the CLI's, so that
    a flag that failed to catch a signal raises instead of killing the test process), then
    whatever the test runner had."""
    before = signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, sigterm)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, before[0])
        signal.signal(signal.SIGTERM, before[1])


@pytest.fixture
def cli_handlers() -> Iterator[None]:
    with handlers():
        yield


def caught(sig: int) -> None:
    """Raise ``sig`` in this process; it must be caught by a stop flag. A KeyboardInterrupt
    leaking out would end the whole pytest session instead of failing one test."""
    try:
        signal.raise_signal(sig)
    except KeyboardInterrupt as exc:  # Terminated is one too
        raise AssertionError(f"{signal.Signals(sig).name} was not caught: {type(exc).__name__}") from None


def hook_at(k: int, action: Callable[[], None], done: list[float]) -> Callable[[np.ndarray], None]:
    """An on_batch hook that runs ``action`` during the batch holding step k and notes the
    times of the rows of each batch it finished."""
    def on_batch(rows: np.ndarray) -> None:
        if len(done) <= k < len(done) + len(rows):
            action()
        done.extend(rows["t"].tolist())
    return on_batch


def through(k: int) -> int:
    """The steps an episode with a hook has run when the hook of step k's batch returns."""
    return (k // HOOK_BATCH + 1) * HOOK_BATCH


# --- the stop flag ------------------------------------------------------------------------


def test_first_ctrl_c_sets_the_flag_and_the_second_raises(cli_handlers: None) -> None:
    """The first Ctrl-C only asks the episode to stop; the flag then steps aside, so a second
    one stops the process as it would without the flag (KeyboardInterrupt)."""
    before = signal.getsignal(signal.SIGINT)
    with _StopFlag() as stop:
        assert not stop.requested and stop.signum is None
        caught(signal.SIGINT)
        assert stop.requested and stop.signum == signal.SIGINT
        assert signal.getsignal(signal.SIGINT) is before
        with pytest.raises(KeyboardInterrupt) as exc:
            signal.raise_signal(signal.SIGINT)
        assert type(exc.value) is KeyboardInterrupt
    assert signal.getsignal(signal.SIGINT) is before


def test_a_repeated_sigterm_is_ignored_until_the_block_ends(cli_handlers: None) -> None:
    """GNU timeout sends SIGTERM to the command and then to its group, and a sweep passes it
    on to workers that got it already: the same request, which must not cut the log's close."""
    before = signal.getsignal(signal.SIGTERM)
    with _StopFlag() as stop:
        caught(signal.SIGTERM)
        assert stop.requested and stop.signum == signal.SIGTERM
        assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
        for _ in range(3):
            signal.raise_signal(signal.SIGTERM)  # ignored: nothing raises, the test goes on
        assert stop.signum == signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) is before


def test_the_first_of_two_signals_is_the_one_reported(cli_handlers: None) -> None:
    with _StopFlag() as stop:
        caught(signal.SIGTERM)
        caught(signal.SIGINT)
        assert stop.requested and stop.signum == signal.SIGTERM


def test_handlers_are_restored_after_the_block(cli_handlers: None) -> None:
    with _StopFlag():
        assert signal.getsignal(signal.SIGINT) is not signal.default_int_handler
        assert signal.getsignal(signal.SIGTERM) is not raise_terminated
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    assert signal.getsignal(signal.SIGTERM) is raise_terminated


def test_default_sigterm_is_taken_over_and_given_back() -> None:
    """The Python API's case: SIGTERM at its default action (killing the process) is handled
    by the flag within the block and back to the default after it."""
    with handlers(sigterm=signal.SIG_DFL):
        with _StopFlag():
            inside = signal.getsignal(signal.SIGTERM)
        assert inside not in (signal.SIG_DFL, signal.SIG_IGN, None)
        assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL


def test_a_handler_of_someone_else_is_left_alone(cli_handlers: None) -> None:
    """A SIGINT handler the application installed itself keeps receiving SIGINT; SIGTERM is
    still the flag's."""
    got: list[int] = []

    def mine(signum: int, frame: object) -> None:
        got.append(signum)

    signal.signal(signal.SIGINT, mine)
    with _StopFlag() as stop:
        assert signal.getsignal(signal.SIGINT) is mine
        signal.raise_signal(signal.SIGINT)
        assert got == [signal.SIGINT] and not stop.requested
        caught(signal.SIGTERM)
        assert stop.requested and stop.signum == signal.SIGTERM
    assert signal.getsignal(signal.SIGINT) is mine
    signal.signal(signal.SIGTERM, mine)
    with _StopFlag():
        assert signal.getsignal(signal.SIGTERM) is mine


def test_a_flag_guards_one_block_after_another(cli_handlers: None) -> None:
    stop = _StopFlag()
    for _ in range(2):
        with stop:
            assert signal.getsignal(signal.SIGTERM) is not raise_terminated
        assert signal.getsignal(signal.SIGTERM) is raise_terminated
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_an_episode_in_a_worker_thread_leaves_the_handlers_alone(cli_handlers: None) -> None:
    """Signal handlers belong to the main thread: there the flag does nothing, and the
    episode runs as usual."""
    out: list[EpisodeResult | BaseException] = []
    seen: list[object] = []

    def body() -> None:
        try:
            out.append(run_episode(Scenario(plant="ideal", duration=0.1), record=False,
                                   on_batch=lambda rows: seen.append(signal.getsignal(signal.SIGTERM))))
        except BaseException as exc:  # noqa: BLE001 -- handed to the main thread
            out.append(exc)

    worker = threading.Thread(target=body)
    worker.start()
    worker.join()
    assert len(out) == 1 and isinstance(out[0], EpisodeResult), out
    assert out[0].metrics.status == "completed" and out[0].stop_signal is None
    assert seen and all(h is raise_terminated for h in seen)


# --- episodes stopped by a signal -----------------------------------------------------------


@pytest.mark.parametrize(("sig", "why"), [(signal.SIGINT, "interrupted by the user (Ctrl-C)"),
                                          (signal.SIGTERM, "terminated by SIGTERM")])
def test_a_signal_ends_the_episode_after_its_batch(
        cli_handlers: None, tmp_path: Path, sig: int, why: str) -> None:
    """The batch the signal arrived in is finished (the hook returns normally), none starts
    after it; the result and the closed log say which signal."""
    done: list[float] = []
    path = tmp_path / "sig.mcap"
    r = run_episode(SHORT, log_path=path, on_batch=hook_at(30, lambda: caught(sig), done))
    n = through(30)
    assert n == 40 and len(done) == n
    m = r.metrics
    assert (m.status, m.reason) == ("interrupted", why)
    assert r.stop_signal == sig and not r.ok
    assert m.steps == n and len(r.series["t"]) == n and r.series["t"][-1] == done[-1] == m.t_end
    assert r.log_path == path and path.exists()
    assert len(read_states(path)["t"]) == n
    assert read_events(path)[-1].message == f"episode end: status=interrupted: {why}"
    result = read_metadata(path)["result"]
    assert (result["status"], result["reason"], result["steps"]) == ("interrupted", why, str(n))
    assert signal.getsignal(sig) is (signal.default_int_handler if sig == signal.SIGINT else raise_terminated)


def test_a_second_ctrl_c_stops_within_the_batch(cli_handlers: None) -> None:
    done: list[float] = []

    def twice() -> None:
        caught(signal.SIGINT)
        signal.raise_signal(signal.SIGINT)  # raises out of the hook: the episode ends at once

    r = run_episode(SHORT, on_batch=hook_at(30, twice, done))
    assert len(done) == HOOK_BATCH  # the hook of step 30's batch never finished
    assert (r.metrics.status, r.metrics.reason, r.stop_signal) == \
        ("interrupted", "interrupted by the user (Ctrl-C)", signal.SIGINT)
    assert r.metrics.steps == through(30)  # the batch itself was taken before the hook ran


def test_a_repeated_sigterm_ends_the_episode_as_one_does(cli_handlers: None, tmp_path: Path) -> None:
    """Three SIGTERMs in one batch: the batch's hook finishes, the episode ends after it, the
    log is closed and says SIGTERM once."""
    done: list[float] = []

    def thrice() -> None:
        caught(signal.SIGTERM)
        for _ in range(2):
            signal.raise_signal(signal.SIGTERM)

    path = tmp_path / "t.mcap"
    r = run_episode(SHORT, log_path=path, on_batch=hook_at(30, thrice, done))
    assert len(done) == r.metrics.steps == through(30)
    assert (r.metrics.status, r.metrics.reason, r.stop_signal) == \
        ("interrupted", "terminated by SIGTERM", signal.SIGTERM)
    assert read_events(path)[-1].message == "episode end: status=interrupted: terminated by SIGTERM"
    assert sum("SIGTERM" in e.message for e in read_events(path)) == 1
    assert signal.getsignal(signal.SIGTERM) is raise_terminated


def test_sigterm_then_ctrl_c_reports_sigterm(cli_handlers: None) -> None:
    def both() -> None:
        caught(signal.SIGTERM)
        caught(signal.SIGINT)

    r = run_episode(SHORT, record=False, on_batch=hook_at(3, both, []))
    assert (r.metrics.status, r.metrics.reason) == ("interrupted", "terminated by SIGTERM")
    assert r.stop_signal == signal.SIGTERM and r.metrics.steps == through(3)


@pytest.mark.parametrize(("exc", "sig", "why"), [
    (KeyboardInterrupt, signal.SIGINT, "interrupted by the user (Ctrl-C)"),
    (Terminated, signal.SIGTERM, "terminated by SIGTERM"),
])  # fmt: skip
def test_an_interrupt_raised_without_the_flag_counts_as_its_signal(
        cli_handlers: None, exc: type[KeyboardInterrupt], sig: int, why: str) -> None:
    """Ctrl-C where the flag could not take SIGINT, or the CLI's SIGTERM handler, raise
    from wherever the episode is (here its hook): it still ends "interrupted"."""
    def boom() -> None:
        raise exc

    r = run_episode(SHORT, on_batch=hook_at(45, boom, []))
    assert (r.metrics.status, r.metrics.reason, r.stop_signal) == ("interrupted", why, sig)
    assert r.metrics.steps == through(45)


def test_sigterm_at_its_default_action_ends_the_episode_cleanly(tmp_path: Path) -> None:
    """Without the CLI's handler, SIGTERM during run_episode ends it "interrupted" rather than
    killing the process."""
    def term() -> None:
        if signal.getsignal(signal.SIGTERM) != signal.SIG_DFL:  # else the test process would die
            caught(signal.SIGTERM)

    with handlers(sigterm=signal.SIG_DFL):
        r = run_episode(SHORT, log_path=tmp_path / "t.mcap", on_batch=hook_at(50, term, []))
        assert signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
    assert (r.metrics.status, r.metrics.reason) == ("interrupted", "terminated by SIGTERM")
    assert r.stop_signal == signal.SIGTERM and r.metrics.steps == through(50)


def test_an_episode_that_is_not_interrupted_has_no_stop_signal(cli_handlers: None) -> None:
    r = run_episode(SHORT, record=False)
    assert r.metrics.status == "completed" and r.ok and r.stop_signal is None


# --- other ways an episode ends --------------------------------------------------------------


@pytest.mark.parametrize(("message", "reason"), [("hook failed\nsecond line", "RuntimeError: hook failed"),
                                                 ("", "RuntimeError: ")])
def test_a_failing_hook_ends_the_episode_with_an_error(tmp_path: Path, message: str, reason: str) -> None:
    """The reason is the exception's type and the first line of its message; the log is
    closed with it."""
    def boom() -> None:
        raise RuntimeError(message)

    path = tmp_path / "e.mcap"
    r = run_episode(SHORT, log_path=path, on_batch=hook_at(27, boom, []))
    assert (r.metrics.status, r.metrics.reason) == ("error", reason)
    assert r.metrics.steps == through(27) and r.stop_signal is None and not r.ok
    assert r.log_path == path
    result = read_metadata(path)["result"]
    assert (result["status"], result["reason"]) == ("error", reason.strip())


def test_a_non_finite_state_ends_the_episode_as_diverged(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The state turns NaN between two steps (every row so far finite: torque and force
    too; here the hook writes NaN into the ideal plant's state, its blob's PS block): the
    compiled step finds it non-finite at the next step and writes no row."""
    built = capture_sims(monkeypatch)
    done: list[float] = []

    def blow_up() -> None:
        built[0].blob["PS"][PS_Q + 1] = np.nan  # q2 after the batch of steps 20-39

    path = tmp_path / "d.mcap"
    r = run_episode(SHORT, log_path=path, on_batch=hook_at(30, blow_up, done))
    assert (r.metrics.status, r.metrics.reason) == ("diverged", "non-finite state at t = 0.0400 s")
    assert r.metrics.steps == len(done) == 40 and np.isfinite(r.series["tau"]).all()
    assert read_metadata(path)["result"]["status"] == "diverged"
    assert read_events(path)[-1].message == "episode end: status=diverged: non-finite state at t = 0.0400 s"


@pytest.fixture
def disk_full_from_first_batch(monkeypatch: pytest.MonkeyPatch) -> None:
    """The disk fills as the first steps go to the log (its header and model went through)."""
    pwrite, write = os.pwrite, writer.EpisodeLog.write
    full = {"on": False}

    def failing_pwrite(fd: int, data: bytes, offset: int) -> int:
        if full["on"]:
            raise enospc()
        return pwrite(fd, data, offset)

    def filling_write(self: writer.EpisodeLog, rows: np.ndarray) -> None:
        full["on"] = True
        write(self, rows)

    monkeypatch.setattr(writer.os, "pwrite", failing_pwrite)
    monkeypatch.setattr(writer.EpisodeLog, "write", filling_write)


def test_a_full_disk_stops_the_episode_at_the_failed_batch(
        tmp_path: Path, disk_full_from_first_batch: None) -> None:
    """Steps reach the log BATCH at a time: the first batch's write fails, no later step
    runs, nothing is handed over twice; the reason names the .part that stays."""
    path = tmp_path / "full.mcap"
    part = writer.part_path(path)
    r = run_episode(Scenario(plant="ideal", duration=2.5), log_path=path)
    m = r.metrics
    assert m.status == "error" and not r.ok
    assert m.steps == BATCH and len(r.series["t"]) == BATCH
    assert m.t_end == r.series["t"][-1]
    assert m.reason == (f"writing the log '{part}' failed: {ENOSPC} at t = {m.t_end:.3f} s; nothing more was "
                        f"written, the partial log stays at {part} (hfpc plot reads it)")
    assert r.log_path == part and part.exists() and not path.exists()
    assert r.warnings  # the inert network's warning is still reported, only not logged


def test_a_storage_error_without_a_log_is_an_error_too() -> None:
    """A hook that writes files of its own (a video, say) and finds the disk full: the
    episode ends with an error, it does not raise."""
    from hfpc.errors import StorageError

    def full() -> None:
        raise StorageError("cannot write the frame: No space left on device")

    r = run_episode(SHORT, on_batch=hook_at(27, full, []))
    m = r.metrics
    assert m.status == "error" and m.steps == through(27) == 40
    assert m.reason == "cannot write the frame: No space left on device at t = 0.039 s"  # no log to name


def test_a_disk_that_fills_at_the_close_is_an_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every step ran; the end of the log could not be written: not "completed"."""
    fill_disk_at_close(monkeypatch)
    path = tmp_path / "c.mcap"
    part = writer.part_path(path)
    r = run_episode(SHORT, log_path=path)
    m = r.metrics
    assert m.steps == SHORT.n_steps
    assert (m.status, m.reason) == ("error", f"writing the log '{part}' failed at its close: {ENOSPC}; "
                                             f"the partial log stays at {part} (hfpc plot reads it)")
    assert r.log_path == part and part.exists() and not path.exists()


def test_a_simulator_warning_ends_the_episode_and_is_logged_once(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """MuJoCo's warnings (an unstable simulation) end the episode as diverged, the warning
    its reason, on /events once, at the last step of the batch it appeared in."""
    text = "MuJoCo warning mjWARN_BADQACC (x1, info 0): Nan, Inf or huge value in QACC at DOF 0."
    monkeypatch.setattr(IdealSim, "warnings", lambda self: [text] if self.blob["PS"][PS_T] > 1.2 else [])
    path = tmp_path / "w.mcap"
    r = run_episode(Scenario(plant="ideal", duration=3.0), log_path=path)
    assert (r.metrics.status, r.metrics.reason, r.metrics.steps) == ("diverged", text, 2 * BATCH)
    logged = [(e.t, e.level) for e in read_events(path) if e.message == text]
    assert logged == [(pytest.approx(r.metrics.t_end), "warning")] and r.metrics.t_end == pytest.approx(1.999)


def test_entering_the_damped_region_is_one_event(tmp_path: Path) -> None:
    """singular_sigma above the arm's sigma_min (about 0.27 m/rad here): the damped inverse
    from the first step on, said once."""
    path = tmp_path / "s.mcap"
    r = run_episode(Scenario(plant="ideal", duration=0.05, singular_sigma=1.0), log_path=path)
    assert r.ok
    about_h = [e for e in read_events(path) if " H" in e.message]
    assert [(e.t, e.level) for e in about_h] == [(0.0, "warning")]
    assert about_h[0].message.startswith("near-singular H: sigma_min = 0.267 m/rad below singular_sigma; ")


def test_a_signal_in_a_batch_that_fails_is_still_reported(cli_handlers: None) -> None:
    """SIGTERM arrives, then the same batch fails: the episode ended by the error, and the
    signal is reported so that a sweep stops too."""
    def both() -> None:
        caught(signal.SIGTERM)
        raise RuntimeError("hook failed")

    r = run_episode(SHORT, on_batch=hook_at(4, both, []))
    assert (r.metrics.status, r.metrics.reason, r.stop_signal) == (
        "error", "RuntimeError: hook failed", signal.SIGTERM)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_in_the_last_batch_completes_the_episode_and_is_reported(
        cli_handlers: None, sig: int) -> None:
    """No step is left to stop at: every step ran, so "completed", and the caller still
    learns of the signal (hfpc run exits with its code instead of drawing the figures)."""
    done: list[float] = []
    r = run_episode(SHORT, on_batch=hook_at(SHORT.n_steps - 1, lambda: caught(sig), done))
    assert len(done) == r.metrics.steps == SHORT.n_steps
    assert (r.metrics.status, r.ok, r.stop_signal) == ("completed", True, sig)


@pytest.mark.parametrize(("sig", "fallback"), [(signal.SIGINT, signal.default_int_handler),
                                               (signal.SIGTERM, signal.SIG_IGN)])
def test_a_signal_before_the_previous_handler_is_known_falls_back_to_pythons(
        cli_handlers: None, sig: int, fallback: object) -> None:
    """A signal between installing the handler and noting the previous one: a second Ctrl-C
    then gets Python's own behaviour (KeyboardInterrupt), a second SIGTERM is ignored; never
    a kill."""
    before = signal.getsignal(sig)
    try:
        flag = _StopFlag()
        flag._handler(sig, None)
        assert flag.requested and signal.getsignal(sig) is fallback
    finally:
        signal.signal(sig, before)  # type: ignore[arg-type]


def test_divergence_names_the_quantity_beyond_its_limit() -> None:
    """A quantity exactly at its limit is within it, also when another one is beyond."""
    from hfpc.sim.episode import DIVERGED_FORCE, DIVERGED_POSITION, DIVERGED_TORQUE, divergence

    def rows(tau: float, force: float, x_err: float) -> np.ndarray:
        """A fine row at t = 1.499 s, then one at t = 1.5 s with these values (x2s = 0.1 m)."""
        out = make_rows(2, t=(1.499, 1.5), x=(0.61, 0.1), x_des=(0.61, 0.1), force=10.0, force_des=10.0,
                        measured=10.0, contact=1.0)
        out[1]["tau"][:2], out[1]["force"], out[1]["x"] = (tau, -tau), force, (0.61, 0.1 + x_err)
        return out

    assert divergence(rows(DIVERGED_TORQUE, DIVERGED_FORCE, -DIVERGED_POSITION)) is None  # at the limits
    assert divergence(rows(DIVERGED_TORQUE, 2 * DIVERGED_FORCE, 0.0)) == (
        1, "contact force 2e+04 N beyond 10000 N at t = 1.5000 s")
    assert divergence(rows(0.0, DIVERGED_FORCE, 3.0)) == (1, "x2 error 3 m beyond 2 m at t = 1.5000 s")
    assert divergence(rows(-2 * DIVERGED_TORQUE, 0.0, 0.0)) == (
        1, "torque 2e+05 N m beyond 100000 N m at t = 1.5000 s")
    assert divergence(rows(np.nan, 0.0, 0.0)) == (1, "non-finite tau at t = 1.5000 s")
    assert divergence(rows(0.0, np.inf, 0.0)) == (1, "contact force inf N beyond 10000 N at t = 1.5000 s")
    assert divergence(make_rows(0)) is None


# --- what a completed episode gives ---------------------------------------------------------


def test_a_completed_episode_result_and_its_log(tmp_path: Path) -> None:
    path = tmp_path / "ok.mcap"
    r = run_episode(SHORT, log_path=path)
    m = r.metrics
    assert (m.status, m.reason, m.steps) == ("completed", "reached t = 0.2 s", 200) and r.ok
    assert r.scenario is SHORT and r.log_path == path and not writer.part_path(path).exists()
    assert r.model_xml.startswith("<mujoco") and read_attachments(path)["model.xml"].decode() == r.model_xml
    result = read_metadata(path)["result"]
    assert (result["status"], result["reason"], result["steps"]) == ("completed", "reached t = 0.2 s", "200")
    # the paper's network is inert on this episode: warned in the result and on /events
    assert r.warnings == [inert_warning(SHORT, m)] and r.warnings[0].startswith("RBF network inert")
    events = read_events(path)
    warned = [e for e in events if e.level == "warning"]
    assert [(e.t, e.message) for e in warned] == [(pytest.approx(m.t_end), r.warnings[0])]
    assert events[-1].message == "episode end: status=completed: reached t = 0.2 s"
    # the recorded series are the logged states, every field of the record
    states = read_states(path)
    assert sorted(r.series) == sorted(NAMES)
    for f in FIELDS:
        logged = states[f.name].astype(float) if f.wire == "?" else states[f.name]
        np.testing.assert_array_equal(r.series[f.name], logged, err_msg=f.name)


def test_a_controller_without_network_gives_no_warning(tmp_path: Path) -> None:
    path = tmp_path / "m.mcap"
    r = run_episode(Scenario(plant="ideal", duration=0.05, controller="model"), log_path=path)
    assert r.ok and r.warnings == []
    assert [e for e in read_events(path) if e.level == "warning"] == []


def test_an_existing_log_is_refused_unless_overwrite(tmp_path: Path) -> None:
    path = tmp_path / "old.mcap"
    path.write_bytes(b"keep me")
    with pytest.raises(ConfigError, match="path must not exist unless overwrite=True"):
        run_episode(SHORT, log_path=path, record=False)
    assert path.read_bytes() == b"keep me" and not writer.part_path(path).exists()
    r = run_episode(SHORT, log_path=path, record=False, overwrite=True)
    assert r.ok and read_metadata(path)["result"]["status"] == "completed"


def test_the_log_writes_into_the_given_context(tmp_path: Path) -> None:
    """A caller's Context gives the episode more channels (the live view's camera): the file
    records them too, each hook message after the state of its step."""
    ctx = foxglove.Context()
    extra = foxglove.Channel("/extra", context=ctx)
    path = tmp_path / "ctx.mcap"

    def on_batch(rows: np.ndarray) -> None:
        for t in rows["t"].tolist():
            extra.log({"t": t}, log_time=round(t * 1e9))

    r = run_episode(SHORT, log_path=path, record=False, context=ctx, on_batch=on_batch)
    assert r.ok
    topics: dict[int, str] = {}
    states = hooks = 0
    for rec in iter_records(path):
        if isinstance(rec, Channel):
            topics[rec.id] = rec.topic
        elif isinstance(rec, Message):
            topic = topics[rec.channel_id]
            if topic == "/hfpc/state":
                states += 1
            elif topic == "/extra":
                hooks += 1
                assert states >= hooks, f"the hook's message {hooks} came before its step's state"
    assert states == hooks == SHORT.n_steps


# --- the record-memory guard ----------------------------------------------------------------


def test_record_memory_guard() -> None:
    """record=True keeps one ROW (BYTES_PER_STEP, about 430 B) a step: one step more than
    fits in 2 GiB is refused before anything is built; the most that fit are accepted."""
    fit = MAX_RECORD_BYTES // BYTES_PER_STEP
    assert 4_000_000 < fit < 10_000_000  # about 5 M steps: 80 min at the paper's dt
    dt = 1e-4
    check_record_memory(Scenario(duration=fit * dt, dt=dt))
    over = Scenario(duration=(fit + 1) * dt, dt=dt)
    assert over.n_steps == fit + 1
    with pytest.raises(ConfigError) as exc:
        run_episode(over)
    assert str(exc.value) == (
        f"record=True would keep about 2.15 GB of series for {fit + 1} steps (limit 2.15 GB); pass "
        "record=False (the log keeps them) or a shorter duration / larger dt"
    )
    with pytest.raises(ConfigError, match=r"about 15\.\d GB of series for 36000000 steps"):
        run_episode(Scenario(duration=3600.0, dt=dt))


# --- event texts ----------------------------------------------------------------------------


def test_singular_event_texts() -> None:
    assert singular_event(make_rows(1, singular=1.0, sigma_min=0.0123, damping=0.00456)[0]) == (
        "warning",
        "near-singular H: sigma_min = 0.0123 m/rad below singular_sigma; "
        "damped least-squares inverse, mu = 0.00456 m/rad",
    )
    assert singular_event(make_rows(1, singular=0.0, sigma_min=0.0314, damping=0.00456)[0]) == (
        "info", "H regular again: sigma_min = 0.0314 m/rad; exact inverse",
    )


def _metrics(steps: int, coverage: float) -> Metrics:
    return replace(MetricsAccumulator().result("completed", "test"), steps=steps, coverage=coverage,
                   zeta_peak=0.00789, w_norm=1.23e-15)


def test_inert_warning_text_and_when_it_is_given() -> None:
    paper = Scenario(plant="ideal")
    assert inert_warning(paper, _metrics(1000, 0.009)) == (
        "RBF network inert: its largest activation exceeded 0.01 on 0.90 % of the steps (largest 0.00789); "
        "W^ cannot learn (final |W^| = 1.23e-15). Size the network from the signals: rbf_centres, "
        "rbf_scale_force, n_centres, gamma_w_dt (as the 'learning' preset does)."
    )
    assert inert_warning(Scenario(plant="ideal", controller="model+nn"), _metrics(1000, 0.0)) is not None
    assert inert_warning(paper, _metrics(1000, 0.01)) is None  # 1 % of the steps is enough
    assert inert_warning(paper, _metrics(1000, 0.5)) is None
    assert inert_warning(paper, _metrics(0, 0.0)) is None  # nothing ran, nothing to judge
    for controller in ("model", "model+bound", "raibert-craig"):  # no network to be inert
        assert inert_warning(Scenario(plant="ideal", controller=controller), _metrics(1000, 0.0)) is None


# --- series ---------------------------------------------------------------------------------


def test_series_columns_from_hand_made_rows() -> None:
    """Each column reads its own field (every field a different number), one entry per row;
    pairs are (n, 2) float64 arrays, scalars (n,), each a copy of the rows."""
    k = np.arange(3.0)
    values = {f.name: (np.c_[100 * i + k, 100 * i + 10 + k] if f.repeated else 100 * i + k)
              for i, f in enumerate(FIELDS)}
    rows = make_rows(3, **values)
    s = series(rows)
    assert list(s) == list(NAMES)
    for f in FIELDS:
        np.testing.assert_array_equal(s[f.name], values[f.name], err_msg=f.name)
        assert s[f.name].shape == ((3, 2) if f.repeated else (3,)) and s[f.name].dtype == np.float64, f.name
    s["q"][0, 0] = -1.0
    assert rows["q"][0, 0] == values["q"][0, 0]  # a copy, not a view of the rows
    empty = series(make_rows(0))
    assert empty["q"].shape == (0, 2) and empty["t"].shape == (0,)
