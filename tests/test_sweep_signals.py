"""A sweep stopped by any signal pattern a scheduler or a terminal uses ends with 128 + the
signal, its episodes' logs closed, and no process of it left: SIGTERM or SIGINT to the sweep
alone or to its whole process group (GNU timeout, job schedulers, Ctrl-C in a terminal),
repeated, during the workers' start-up, mid-episode, at the queue's hand-offs, in the last
episode; a long queue (5000 episodes) changes nothing. Each sweep runs in its own session,
so "no process left" is checked over its whole process group, whatever the sweep started.

Every episode is 3600 s of simulation unless said otherwise: far longer than any test
waits, so the signal lands where the test waited for (an event), on any machine.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Callable, Iterator
from pathlib import Path

import psutil
import pytest

from hfpc.log.reader import read_metadata
from rel_helpers import Watched, group_alive, start, wait_for

LONG_QUEUE = "mass_scale=" + ",".join(f"{1 + k * 1e-5:.5f}" for k in range(5000))
"""5000 grid points: the queue that left workers and multiprocessing's helpers running."""
WHY = {signal.SIGTERM: "terminated by SIGTERM", signal.SIGINT: "interrupted by the user (Ctrl-C)"}
LAST_LINE = {signal.SIGTERM: "hfpc: terminated (SIGTERM)", signal.SIGINT: "hfpc: interrupted"}


Sweep = Callable[..., Watched]


@pytest.fixture
def sweep(tmp_path: Path) -> Iterator[Sweep]:
    """Start ``hfpc sweep --grid GRID FLAGS`` (2 workers, logs in sw/mcap) in its own session;
    whatever the test's outcome, nothing of its group outlives the test."""
    started: list[Watched] = []

    def run(grid: str, *flags: str, workers: int = 2) -> Watched:
        w = Watched(start("sweep", "--grid", grid, "--workers", str(workers), "--quiet", "--mcap",
                          "--out", str(tmp_path / "sw"), *flags, cwd=tmp_path))
        started.append(w)
        return w

    yield run
    for w in started:
        if group_alive(w.proc.pid):
            os.killpg(w.proc.pid, signal.SIGKILL)
        try:
            w.finish()  # closes its pipes, once nothing holds them
        except AssertionError:
            pass


def _files(tmp_path: Path, suffix: str) -> list[Path]:
    mcap = tmp_path / "sw" / "mcap"
    return sorted(mcap.glob(f"*{suffix}")) if mcap.is_dir() else []


def _stopped(w: Watched, tmp_path: Path, sig: int) -> list[Path]:
    """The sweep ended with 128 + sig and its one line, no process of its group is left, no
    log is left unfinished; returns its logs."""
    w.proc.wait(timeout=120)
    wait_for(lambda: not group_alive(w.proc.pid), timeout=60, what="every process of the sweep to end")
    r = w.finish()
    assert r.code == 128 + sig, (r.code, r.err)
    assert "Traceback" not in r.err and r.err_lines[-1] == LAST_LINE[sig], r.err
    assert _files(tmp_path, ".part") == []
    assert not (tmp_path / "sw" / "results.csv").exists()
    return _files(tmp_path, ".mcap")


@pytest.mark.parametrize(("target", "sig", "times", "workers"), [
    ("group", signal.SIGTERM, 3, 2), ("group", signal.SIGINT, 1, 1),
    ("sweep", signal.SIGTERM, 1, 1), ("sweep", signal.SIGINT, 2, 1),
])
def test_a_signal_mid_episode_stops_a_long_sweep(sweep: Sweep, tmp_path: Path, target: str, sig: int,
                                                 times: int, workers: int) -> None:
    """Each worker in an episode of a 5000-episode queue; the signal goes to the sweep's group
    (every worker gets it too) or to the sweep alone, once or repeatedly. Before its first
    episode the sweep said how long it would take (stderr, from a measurement)."""
    w = sweep(LONG_QUEUE, "--set", "duration=3600", workers=workers)
    wait_for(lambda: len(_files(tmp_path, ".part")) == workers, timeout=120, what="each worker in an episode")
    on = f" on {workers} processes" if workers > 1 else ""
    assert any(line.startswith("hfpc: 5000 episodes, 1.8e+10 steps in all: about ") and on in line
               for line in w.err_lines), w.err_lines
    for _ in range(times):
        os.killpg(w.proc.pid, sig) if target == "group" else w.proc.send_signal(sig)
    logs = _stopped(w, tmp_path, sig)
    assert len(logs) == workers
    for log in logs:  # the two episodes that ran, closed with the signal's reason
        result = read_metadata(log)["result"]
        why = WHY[sig] if target == "group" else WHY[signal.SIGTERM]  # the sweep passes SIGTERM on
        assert (result["status"], result["reason"]) == ("interrupted", why), result


def test_a_group_signal_during_the_workers_start_up(sweep: Sweep, tmp_path: Path) -> None:
    """SIGTERM to the group the moment the first worker process exists (it is importing):
    it ends without a word, and the sweep with 143."""
    w = sweep(LONG_QUEUE, "--set", "duration=3600")
    wait_for(lambda: bool(_workers(w)), timeout=120, what="a worker process")
    os.killpg(w.proc.pid, signal.SIGTERM)
    _stopped(w, tmp_path, signal.SIGTERM)


def _workers(w: Watched) -> list[psutil.Process]:
    """The sweep's worker processes (mujoco's import starts a short-lived helper of its own)."""
    try:
        children = psutil.Process(w.proc.pid).children()
    except psutil.Error:
        return []
    found = []
    for c in children:
        try:  # a worker that has finished is a zombie until the sweep reaps it
            if "hfpc.sim.worker" in " ".join(c.cmdline()):
                found.append(c)
        except psutil.Error:
            pass
    return found


def test_a_group_signal_at_the_queues_hand_offs(sweep: Sweep, tmp_path: Path) -> None:
    """Episodes of one step: the workers spend their time taking the next one and handing
    back the last; the signal lands in those hand-offs."""
    w = sweep(LONG_QUEUE, "--set", "duration=0.001")
    wait_for(lambda: len(_files(tmp_path, ".mcap")) >= 20, timeout=120, what="20 finished episodes")
    os.killpg(w.proc.pid, signal.SIGTERM)
    logs = _stopped(w, tmp_path, signal.SIGTERM)
    assert len(logs) < 5000


def test_a_group_signal_in_the_last_episode(sweep: Sweep, tmp_path: Path) -> None:
    w = sweep("duration=0.001,0.002,3600")
    wait_for(lambda: len(_files(tmp_path, ".mcap")) == 2 and len(_files(tmp_path, ".part")) == 1,
             timeout=120, what="the first two episodes done and the last one running")
    os.killpg(w.proc.pid, signal.SIGTERM)
    logs = _stopped(w, tmp_path, signal.SIGTERM)
    statuses = [read_metadata(log)["result"]["status"] for log in logs]
    assert statuses == ["completed", "completed", "interrupted"]


def test_a_signal_to_one_worker_stops_the_sweep(sweep: Sweep, tmp_path: Path) -> None:
    """SIGTERM to one worker alone (a scheduler that signals processes one by one): its
    episode ends with its log closed, and the sweep stops the other worker and exits 143."""
    w = sweep(LONG_QUEUE, "--set", "duration=3600")
    wait_for(lambda: len(_files(tmp_path, ".part")) == 2, timeout=120, what="two running episodes")
    os.kill(_workers(w)[0].pid, signal.SIGTERM)
    assert len(_stopped(w, tmp_path, signal.SIGTERM)) == 2


def test_workers_of_a_killed_sweep_close_their_logs_and_end(sweep: Sweep, tmp_path: Path) -> None:
    """SIGKILL to the sweep alone (nothing of it can run): the kernel sends its workers
    SIGTERM, and each ends its episode with the log closed."""
    w = sweep(LONG_QUEUE, "--set", "duration=3600")
    wait_for(lambda: len(_files(tmp_path, ".part")) == 2, timeout=120, what="two running episodes")
    w.proc.send_signal(signal.SIGKILL)
    assert w.proc.wait(timeout=120) == -signal.SIGKILL
    wait_for(lambda: not group_alive(w.proc.pid), timeout=60, what="the orphaned workers to end")
    w.finish()
    assert _files(tmp_path, ".part") == []
    for log in _files(tmp_path, ".mcap"):
        assert read_metadata(log)["result"]["reason"] == WHY[signal.SIGTERM]


def test_a_worker_killed_mid_episode_fails_that_episode_only(sweep: Sweep, tmp_path: Path) -> None:
    """SIGKILL (the OOM killer's signal, no stop request) to the worker of a long episode: the
    sweep records that episode as failed with the worker's exit code and finishes the others."""
    w = sweep("duration=3600,0.001,0.002")
    wait_for(lambda: len(_files(tmp_path, ".mcap")) == 2 and len(_files(tmp_path, ".part")) == 1,
             timeout=120, what="the short episodes done and the long one running")
    (busy,) = _workers(w)
    busy.send_signal(signal.SIGKILL)
    w.proc.wait(timeout=120)
    r = w.finish()
    assert r.code == 1 and "Traceback" not in r.err, (r.code, r.err)  # 1: an episode did not complete
    assert "; 1 did not complete;" in r.out, r.out
    rows = (tmp_path / "sw" / "results.csv").read_text().splitlines()
    long_row = next(line for line in rows[1:] if line.startswith("3600"))
    assert "the worker process ended during the episode (exit code -9)" in long_row, rows
    assert sum("completed" in line for line in rows[1:]) == 2, rows
    wait_for(lambda: not group_alive(w.proc.pid), timeout=60, what="every process of the sweep to end")
