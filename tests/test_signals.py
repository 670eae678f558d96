"""SIGTERM is handled like Ctrl-C: ``hfpc run`` closes its log with an end event that says so
and exits 143; ``hfpc sweep --serial`` stops after its running episode; an error in a
parallel sweep reaps its workers. (A parallel sweep under every signal pattern:
tests/test_sweep_signals.py.)"""

from __future__ import annotations

import signal
import subprocess
from pathlib import Path
from typing import Any

import pytest

from hfpc.errors import HfpcError
from hfpc.log.reader import read_events, read_metadata, read_states
from rel_helpers import start, wait_for


def _states(part: Path) -> int:
    """States readable in a log being written (0 before it holds a complete chunk)."""
    try:
        return len(read_states(part, recover=True)["t"]) if part.exists() else 0
    except HfpcError:  # not yet a readable MCAP prefix
        return 0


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
    p = start("run", "paper", "--name", "sig", "--duration", "3600", "--rate", "5", "--no-plot",
              "--out", str(out), cwd=tmp_path)
    wait_for(lambda: _states(out / "sig.mcap.part") >= 100, what="100 steps in the .part")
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


def test_run_under_gnu_timeouts_two_sigterms(tmp_path: Path) -> None:
    """GNU timeout sends SIGTERM to the command, then to its process group: the run gets it
    twice within microseconds. The second is the same request; the log closes whole."""
    import os

    out = tmp_path / "runs"
    p = start("run", "paper", "--name", "t", "--duration", "3600", "--rate", "5", "--no-plot",
              "--out", str(out), cwd=tmp_path)
    wait_for(lambda: _states(out / "t.mcap.part") >= 100, what="100 steps in the .part")
    p.send_signal(signal.SIGTERM)
    os.killpg(p.pid, signal.SIGTERM)
    _out, err = _communicate(p)
    assert p.returncode == 143 and "Traceback" not in err, err
    assert err.strip().splitlines()[-1] == "hfpc: episode interrupted: terminated by SIGTERM", err
    result = read_metadata(out / "t.mcap")["result"]
    assert result["status"] == "interrupted" and len(read_states(out / "t.mcap")["t"]) == int(result["steps"])


def test_run_episode_sigterm_in_process(tmp_path: Path) -> None:
    """The Python API: SIGTERM during run_episode ends it "interrupted", stop_signal says
    SIGTERM. The signal is sent from another thread once the episode reaches step 100 (an
    event set by the on_batch hook, so it never comes before the episode's handler is in place)."""
    import os
    import threading

    import numpy as np

    from hfpc.presets import preset
    from hfpc.sim.episode import run_episode

    reached, done = threading.Event(), threading.Event()

    def send_when_reached() -> None:
        reached.wait(timeout=120)
        if not done.is_set():  # never after the episode: this process has no handler then
            os.kill(os.getpid(), signal.SIGTERM)

    def on_batch(rows: np.ndarray) -> None:
        if rows["t"][-1] >= 0.1:
            reached.set()

    sender = threading.Thread(target=send_when_reached)
    sender.start()
    s = preset("paper").with_overrides({"duration": 3600.0})
    try:
        r = run_episode(s, log_path=tmp_path / "t.mcap", record=False, on_batch=on_batch)
    finally:
        done.set()
        reached.set()
        sender.join()
    assert r.metrics.status == "interrupted" and r.stop_signal == signal.SIGTERM
    assert "SIGTERM" in read_events(tmp_path / "t.mcap")[-1].message


def test_serial_sweep_stops_at_sigterm(tmp_path: Path) -> None:
    """--serial: the running episode ends cleanly and no later one starts; exit 143."""
    p = start("sweep", "--serial", "--grid", "mass_scale=0.8,0.9,1.0", "--set", "duration=3600", "--mcap",
              "--quiet", "--out", str(tmp_path / "sw"), cwd=tmp_path)
    first = tmp_path / "sw" / "mcap" / "0000-paper-paper-mass_scale=0.8.mcap.part"
    wait_for(lambda: _states(first) >= 100, timeout=120, what="100 steps of the first episode")
    p.send_signal(signal.SIGTERM)
    _out, err = _communicate(p)
    assert p.returncode == 143, err
    logs = sorted((tmp_path / "sw" / "mcap").iterdir())
    assert len(logs) == 1 and logs[0].suffix == ".mcap", logs
    assert read_metadata(logs[0])["result"]["status"] == "interrupted"


class _Boom:
    """A progress bar whose first update raises: an error in the middle of a parallel sweep."""

    def __init__(self, *a: Any, **k: Any) -> None:
        pass

    def __enter__(self) -> _Boom:
        return self

    def __exit__(self, *a: object) -> None:
        pass

    def update(self, n: int) -> None:
        raise RuntimeError("boom")


def test_sweep_error_reaps_every_process(monkeypatch: pytest.MonkeyPatch) -> None:
    """An error in the sweep process (here its progress bar) stops and reaps every worker,
    and leaves no other process behind (the pool starts none besides its workers)."""
    import psutil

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
    assert not started, [(c.pid, c.cmdline()) for c in started]
