"""Two runs, one log name: a name in use by a running episode is refused whatever the flags;
no run truncates or renames another's log; a SIGKILLed run blocks nothing."""

from __future__ import annotations

import csv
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

# an hour of simulation at 5x real time: it outlasts any test on any machine, which stops it
LONG = ("run", "paper", "--name", "same", "--duration", "3600", "--rate", "5", "--no-plot")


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
        a.send_signal(signal.SIGTERM)
        out_a, err_a = a.communicate(timeout=120)
    finally:
        if a.poll() is None:
            a.kill()
            a.communicate()
    assert a.returncode == 143, err_a
    log = out / "same.mcap"
    assert log.exists() and not (out / "same.mcap.part").exists()
    assert not lock_path(log).exists()
    result = read_metadata(log)["result"]
    assert result["status"] == "interrupted" and len(read_states(log)["t"]) == int(result["steps"])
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


def test_a_stopped_sweeps_part_log_is_refused_naming_force(tmp_path: Path) -> None:
    """A .part left by a killed sweep's episode: refused, naming --force; --force replaces it."""
    mcap = tmp_path / "sw" / "mcap"
    mcap.mkdir(parents=True)
    from hfpc.log.writer import part_path
    from hfpc.sim.sweep import build_episodes

    first = build_episodes({"duration": 0.05}, (), ["paper"], ["paper"], mcap)[0].log_path
    assert first is not None
    part_path(first).write_bytes(b"")  # what a killed sweep's episode leaves
    r = inproc("sweep", "--out", str(tmp_path / "sw"), "--mcap", "--serial", "--duration", "0.05")
    assert_refused(r)
    assert "of an unfinished sweep" in r.err and "--force" in r.err
    r = inproc("sweep", "--out", str(tmp_path / "sw"), "--mcap", "--serial", "--duration", "0.05", "--force")
    assert r.code == 0, r.err
    assert sorted(p.name for p in mcap.iterdir()) == [first.name]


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


# --- one sweep per output folder ------------------------------------------------------------

TINY_SWEEP = ("sweep", "--grid", "kd=150,250", "--serial", "--quiet", "--duration", "0.02")


def test_a_second_sweep_into_a_folder_in_use_is_refused_naming_its_pid(tmp_path: Path) -> None:
    from hfpc.log.lock import SweepLock

    sw = tmp_path / "sw"
    sw.mkdir()
    with SweepLock(sw):  # what a running sweep holds
        r = inproc(*TINY_SWEEP, "--out", str(sw), "--force")
    assert_refused(r)
    assert "in use by a running sweep" in r.err and f"pid {os.getpid()}" in r.err, r.err
    assert list(sw.iterdir()) == []


def test_a_finished_sweeps_results_are_replaced_only_with_force(tmp_path: Path) -> None:
    sw = tmp_path / "sw"
    assert inproc(*TINY_SWEEP, "--out", str(sw)).code == 0
    before = {p.name: p.read_bytes() for p in sw.iterdir()}
    assert set(before) == {"results.csv", "results.md", "heatmap.png"}
    r = inproc("sweep", "--grid", "kd=350", "--serial", "--quiet", "--duration", "0.02", "--out", str(sw))
    assert_refused(r)
    assert "holds a finished sweep's results (results.csv); pass --force" in r.err, r.err
    assert {p.name: p.read_bytes() for p in sw.iterdir()} == before
    r = inproc("sweep", "--grid", "kd=350", "--serial", "--quiet", "--duration", "0.02", "--out", str(sw),
               "--force")
    assert r.code == 0, r.err
    with open(sw / "results.csv", newline="") as f:
        assert [row["kd"] for row in csv.DictReader(f)] == ["350.0"]


def test_two_mcap_sweeps_started_together_one_runs(tmp_path: Path) -> None:
    """Whichever takes the folder first runs; the other is refused in one line, naming the
    first's pid if it still runs (or without it when it came between the first's lock and
    the first's writing its pid into the lock file: the race two processes started at once
    can have), its finished results if not; never both running."""
    args = ("sweep", "--grid", "kd=150,250", "--serial", "--quiet", "--mcap", "--duration", "0.05",
            "--out", str(tmp_path / "sw"))
    procs = [start(*args, cwd=tmp_path) for _ in range(2)]
    ran = [(p.pid, p.returncode, err) for p in procs for _out, err in [p.communicate(timeout=180)]]
    codes = sorted(code for _pid, code, _err in ran)
    assert codes == [0, 2], ran
    (winner, _, _), = [r for r in ran if r[1] == 0]
    (_, _, err), = [r for r in ran if r[1] == 2]
    assert len(err.strip().splitlines()) == 1, err
    running = (f"in use by a running sweep (pid {winner});", "in use by a running sweep;")
    assert any(m in err for m in running) or "holds a finished sweep's results" in err, err
    logs = sorted((tmp_path / "sw" / "mcap").iterdir())
    assert len(logs) == 2 and all(read_metadata(p)["result"]["status"] == "completed" for p in logs)
