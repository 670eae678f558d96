"""Two runs, one log name: a name in use by a running episode is refused whatever the flags;
no run truncates or renames another's log; a SIGKILLed run blocks nothing."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from hfpc.errors import ConfigError
from hfpc.log.lock import NameLock, lock_path
from hfpc.log.reader import read_events, read_metadata, read_states
from hfpc.log.scene import ArmGeometry
from hfpc.log.writer import EpisodeLog
from rel_helpers import assert_refused, hfpc, inproc, start, wait_for

# 15 s of simulation at 5x real time: about 3 s of wall time, long enough to collide with
LONG = ("run", "paper", "--name", "same", "--rate", "5", "--no-plot")


def test_second_run_of_a_running_name_is_refused_even_with_force(tmp_path: Path) -> None:
    out = tmp_path / "runs"
    a = start(*LONG, "--out", str(out), cwd=tmp_path)
    try:
        part = out / "same.mcap.part"
        wait_for(part.exists, what="A's .part")
        size_before = part.stat().st_size
        for extra in (("--force",), ()):
            b = hfpc("run", "paper", "--name", "same", "--out", str(out), "--duration", "0.1", "--no-plot",
                     *extra, cwd=tmp_path)
            assert_refused(b)
            assert "in use by a running episode" in b.err and f"pid {a.pid}" in b.err, b.err
        assert part.exists() and part.stat().st_size >= size_before  # A's file untouched
        out_a, err_a = a.communicate(timeout=120)
    finally:
        if a.poll() is None:
            a.kill()
            a.communicate()
    assert a.returncode == 0, err_a
    log = out / "same.mcap"
    assert log.exists() and not (out / "same.mcap.part").exists()
    assert not lock_path(log).exists()
    assert read_metadata(log)["result"]["status"] == "completed"
    assert read_states(log)["t"][-1] == pytest.approx(15.0, abs=2e-3)
    assert "stays at" not in err_a


def test_sigkilled_run_leaves_nothing_that_blocks_the_next(tmp_path: Path) -> None:
    out = tmp_path / "runs"
    a = start(*LONG, "--out", str(out), cwd=tmp_path)
    wait_for((out / "same.mcap.part").exists, what="A's .part")
    os.killpg(a.pid, signal.SIGKILL)
    a.communicate(timeout=30)
    # the stale .part is refused naming --force (not the Python API's overwrite=True) ...
    b = hfpc("run", "paper", "--name", "same", "--out", str(out), "--duration", "0.1", "--no-plot",
             cwd=tmp_path)
    assert_refused(b)
    assert "--force" in b.err and "overwrite=True" not in b.err and "in use" not in b.err, b.err
    # ... and with --force the next run goes ahead: the dead run's lock is gone with it
    c = hfpc("run", "paper", "--name", "same", "--out", str(out), "--duration", "0.1", "--no-plot",
             "--force", cwd=tmp_path)
    assert c.code == 0, c.err
    assert read_events(out / "same.mcap")[-1].message.startswith("episode end: status=completed")


def _log(path: Path, overwrite: bool = False) -> EpisodeLog:
    return EpisodeLog(path, ArmGeometry(wall_x=0.61), metadata={}, attachments={}, overwrite=overwrite)


def test_episode_log_of_an_open_name_is_refused_in_process(tmp_path: Path) -> None:
    path = tmp_path / "x.mcap"
    first = _log(path)
    try:
        with pytest.raises(ConfigError, match="in use by a running episode"):
            _log(path, overwrite=True)
        assert first.part.exists()
    finally:
        first.close("completed", "test")
    assert path.exists() and not lock_path(path).exists()
    _log(path, overwrite=True).close("completed", "again")  # free again once closed


def test_lock_file_removed_and_reacquired(tmp_path: Path) -> None:
    path = tmp_path / "y.mcap"
    lock = NameLock(path).acquire()
    assert lock_path(path).read_text().strip() == str(os.getpid())
    with pytest.raises(ConfigError, match=f"pid {os.getpid()}"):
        NameLock(path).acquire()
    lock.release()
    assert not lock_path(path).exists()
    with NameLock(path):
        pass


def test_cli_refuses_running_name_in_process(tmp_path: Path) -> None:
    out = tmp_path / "o"
    out.mkdir()
    with NameLock(out / "busy.mcap"):
        r = inproc("run", "paper", "--out", str(out), "--name", "busy", "--force", "--duration", "0.05",
                   "--no-plot")
    assert_refused(r)
    assert sorted(p.name for p in out.iterdir()) == []


def test_second_sweep_into_a_running_sweeps_folder_is_refused(tmp_path: Path) -> None:
    mcap = tmp_path / "sw" / "mcap"
    mcap.mkdir(parents=True)
    from hfpc.log.writer import part_path
    from hfpc.sim.sweep import build_episodes

    first = build_episodes({"duration": 0.05}, (), ["paper"], ["paper"], mcap)[0].log_path
    assert first is not None
    part_path(first).write_bytes(b"")  # what a running sweep's episode leaves
    r = inproc("sweep", "--out", str(tmp_path / "sw"), "--mcap", "--serial", "--duration", "0.05")
    assert_refused(r)
    assert "running or unfinished sweep" in r.err


def test_simultaneous_starts_one_wins(tmp_path: Path) -> None:
    """Two runs started at the same moment, both with --force: they never write one file
    together; the loser (if they overlap) is refused with exit 2, the log is complete."""
    out = tmp_path / "runs"
    for _ in range(3):
        procs = [start("run", "paper", "--name", "race", "--out", str(out), "--duration", "1", "--rate", "4",
                       "--no-plot", "--force", cwd=tmp_path) for _ in range(2)]
        results = [(p.returncode, err) for p in procs for _out, err in [p.communicate(timeout=120)]]
        codes = sorted(code for code, _err in results)
        assert codes in ([0, 0], [0, 2]), results
        for code, err in results:
            if code == 2:
                assert "in use by a running episode" in err and len(err.strip().splitlines()) == 1, err
        log = out / "race.mcap"
        assert read_metadata(log)["result"]["status"] == "completed"
        assert read_states(log)["t"][-1] == pytest.approx(1.0, abs=2e-3)
        assert sorted(p.name for p in out.iterdir()) == ["race.mcap"]
