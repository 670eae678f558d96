"""SIGTERM is handled like Ctrl-C: ``hfpc run`` closes its log with an end event that says so
and exits 143; ``hfpc sweep`` stops and reaps every worker (and the forkserver) on SIGINT,
SIGTERM or an error."""

from __future__ import annotations

import signal
import subprocess
import time
from pathlib import Path
from typing import Any

import psutil
import pytest

from hfpc.log.reader import read_events, read_metadata
from rel_helpers import start, wait_for


def _communicate(p: subprocess.Popen[str], timeout: float = 60) -> tuple[str, str]:
    try:
        return p.communicate(timeout=timeout)
    finally:
        if p.poll() is None:
            p.kill()
            p.communicate()


@pytest.mark.parametrize(("sig", "code", "why"), [(signal.SIGTERM, 143, "terminated by SIGTERM"),
                                                  (signal.SIGINT, 130, "interrupted by the user")])
def test_run_signal_closes_the_log(tmp_path: Path, sig: int, code: int, why: str) -> None:
    out = tmp_path / "runs"
    p = start("run", "paper", "--name", "sig", "--rate", "5", "--no-plot", "--out", str(out), cwd=tmp_path)
    wait_for((out / "sig.mcap.part").exists, what="the .part")
    time.sleep(0.3)
    p.send_signal(sig)
    _out, err = _communicate(p)
    assert p.returncode == code, err
    assert "Traceback" not in err
    log = out / "sig.mcap"
    assert log.exists() and not (out / "sig.mcap.part").exists()
    last = read_events(log)[-1]
    assert last.message == f"episode end: status=interrupted: {read_metadata(log)['result']['reason']}"
    assert why in last.message
    assert read_metadata(log)["result"]["status"] == "interrupted"


def _descendants(pid: int) -> list[psutil.Process]:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


SWEEP = ("sweep", "--grid", "mass_scale=0.8,0.9,1.0,1.1", "--workers", "2", "--quiet")


@pytest.mark.parametrize(("sig", "code"), [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_sweep_signal_reaps_every_process(tmp_path: Path, sig: int, code: int) -> None:
    # 4 episodes of 15 s on 2 workers with logs: long enough to be stopped mid-way
    p = start(*SWEEP, "--mcap", "--out", str(tmp_path / "sw"), cwd=tmp_path)
    seen: dict[int, psutil.Process] = {}

    def workers_busy() -> bool:
        for c in _descendants(p.pid):
            seen[c.pid] = c
        return len(list((tmp_path / "sw" / "mcap").glob("*.part"))) >= 2 if (tmp_path / "sw").exists() \
            else False

    wait_for(workers_busy, timeout=90, what="two running sweep episodes")
    for c in _descendants(p.pid):
        seen[c.pid] = c
    assert len(seen) >= 3, seen  # the forkserver (and resource tracker) and the workers
    p.send_signal(sig)
    _out, err = _communicate(p, timeout=60)
    assert p.returncode == code, err
    assert "Traceback" not in err
    gone, alive = psutil.wait_procs(list(seen.values()), timeout=10)
    assert not alive, [(a.pid, a.cmdline()) for a in alive]
    # the stopped workers closed their episodes' logs: no .part is left behind
    assert not list((tmp_path / "sw" / "mcap").glob("*.part"))


class _Boom:
    def __init__(self, *a: Any, **k: Any) -> None:
        pass

    def __enter__(self) -> _Boom:
        return self

    def __exit__(self, *a: object) -> None:
        pass

    def update(self, n: int) -> None:
        raise RuntimeError("boom")


def test_sweep_error_reaps_every_process(monkeypatch: pytest.MonkeyPatch) -> None:
    import hfpc.sim.sweep as sw
    from hfpc.presets import preset

    me = psutil.Process()
    before = {c.pid for c in me.children(recursive=True)}
    monkeypatch.setattr(sw, "_progress", _Boom)
    base = preset("paper").with_overrides({"duration": 0.5})
    episodes = [sw.EpisodeSpec(i, (), "paper", "paper", base) for i in range(3)]
    with pytest.raises(RuntimeError, match="boom"):
        sw.run_parallel(episodes, workers=2, quiet=True)
    started = [c for c in me.children(recursive=True) if c.pid not in before]
    started = [c for c in started if "resource_tracker" not in " ".join(c.cmdline())]
    assert not started, [(c.pid, c.cmdline()) for c in started]


def test_run_episode_sigterm_in_process(tmp_path: Path) -> None:
    """The Python API: SIGTERM during run_episode ends it "interrupted", stop_signal says SIGTERM."""
    import os
    import threading

    from hfpc.presets import preset
    from hfpc.sim.episode import run_episode

    s = preset("paper").with_overrides({"duration": 5.0})
    timer = threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGTERM))
    timer.start()
    try:
        r = run_episode(s, log_path=tmp_path / "t.mcap", record=False, on_step=lambda st: time.sleep(1e-4))
    finally:
        timer.cancel()
    assert r.metrics.status == "interrupted" and r.stop_signal == signal.SIGTERM
    assert "SIGTERM" in read_events(tmp_path / "t.mcap")[-1].message


def test_serial_sweep_stops_at_sigterm(tmp_path: Path) -> None:
    """--serial: the running episode ends cleanly and no later one starts; exit 143."""
    p = start("sweep", "--serial", "--grid", "mass_scale=0.8,0.9,1.0", "--mcap", "--quiet",
              "--out", str(tmp_path / "sw"), cwd=tmp_path)
    wait_for(lambda: any((tmp_path / "sw" / "mcap").glob("*.part")) if (tmp_path / "sw" / "mcap").exists()
             else False, timeout=60, what="the first episode")
    time.sleep(0.2)
    p.send_signal(signal.SIGTERM)
    _out, err = _communicate(p)
    assert p.returncode == 143, err
    logs = sorted((tmp_path / "sw" / "mcap").iterdir())
    assert len(logs) == 1 and logs[0].suffix == ".mcap", logs
    assert read_metadata(logs[0])["result"]["status"] == "interrupted"
