"""Before long work, its size and an estimate from a quick measurement go to stderr; short
work starts without a word and without the measurement. The decision is tested with given
step costs (no test depends on this machine's speed); the end-to-end test uses work of
1e8 steps, which is over a minute wherever a step costs more than 0.6 us (a bare mj_step
of this arm alone costs 2 to 9 us)."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest

import hfpc.sim.estimate as estimate
from hfpc.log.reader import read_metadata
from hfpc.presets import preset
from hfpc.sim.estimate import LONG_S, duration_text, estimate_text, long_work_note
from rel_helpers import Watched, start, wait_for


def test_short_work_is_not_announced() -> None:
    assert estimate_text("x", 10_000, 30e-6, 1) is None  # 0.3 s
    assert estimate_text("x", int(LONG_S / 30e-6), 30e-6, 1) is None  # exactly LONG_S: not over it


def test_long_work_is_announced_with_its_size_and_estimate() -> None:
    text = estimate_text("1e+08 steps", 100_000_000, 30e-6, 1)
    assert text is not None
    assert text.startswith("hfpc: 1e+08 steps: about 50 min, from 30 us a step measured here on ")
    assert "Ctrl-C or SIGTERM stops it with its logs closed" in text
    assert "about 25 min on 2 processes" in (estimate_text("x", 100_000_000, 30e-6, 2) or "")


def test_paced_work_is_at_least_its_simulated_time(monkeypatch: pytest.MonkeyPatch) -> None:
    text = estimate_text("x", 15_000, 30e-6, 1, paced_s=3600.0)
    assert text is not None and "about 60 min (paced to the wall clock)" in text
    assert "us a step" in text  # the measured cost is still said

    def no_probe(*a: object) -> float:
        raise AssertionError("paced work was measured")

    monkeypatch.setattr(estimate, "step_cost", no_probe)
    long_paced = preset("paper").with_overrides({"duration": 3600.0})
    note = long_work_note("3.6e+06 steps", [long_paced], 1, pace=5.0)
    assert note is not None
    assert note.startswith("hfpc: 3.6e+06 steps: at least 12 min (paced to the wall clock);")
    assert long_work_note("15000 steps", [preset("paper")], 1, pace=1.0) is None  # 15 s: not long


@pytest.mark.parametrize(("seconds", "shown"), [(75, "75 s"), (840, "14 min"), (8280, "2.3 h"),
                                                (267840, "3.1 days")])
def test_durations_read_in_their_unit(seconds: float, shown: str) -> None:
    assert duration_text(seconds) == shown


def test_work_below_the_probe_threshold_is_not_measured(monkeypatch: pytest.MonkeyPatch) -> None:
    def no_probe(*a: object) -> float:
        raise AssertionError("short work was measured")

    monkeypatch.setattr(estimate, "step_cost", no_probe)
    assert long_work_note("15000 steps", [preset("paper")], 1) is None


def test_long_work_is_measured_on_its_longest_episode(monkeypatch: pytest.MonkeyPatch) -> None:
    seen = []

    def cost(s: object, log: bool) -> float:
        seen.append((s, log))
        return 20e-6

    monkeypatch.setattr(estimate, "step_cost", cost)
    short, long = preset("paper"), preset("paper").with_overrides({"duration": 3600.0})
    work = [short, long, short]  # 3.63e6 steps at 20 us: 73 s on one process, 36 s on two
    assert long_work_note("3 episodes", work, 2, log=False) is None
    note = long_work_note("3 episodes", work, 1, log=False)
    assert seen == [(long, False), (long, False)]
    assert note is not None and note.startswith("hfpc: 3 episodes: about 73 s, from 20 us a step")


def test_step_cost_is_a_positive_time_per_step() -> None:
    """The measurement itself: two short episodes, their difference per step (a time, not a
    speed check: any positive number passes)."""
    c = estimate.step_cost(preset("paper"), log=True)
    assert 0.0 < c < 1.0


def test_a_long_run_says_so_before_it_starts(tmp_path: Path) -> None:
    w = Watched(start("run", "paper", "--duration", "3600", "--dt", "3.6e-5", "--no-plot", "--name", "long",
                      "--out", str(tmp_path / "o"), cwd=tmp_path))
    try:
        wait_for(lambda: w.has_line("hfpc: 1e+08 steps (3600 s at dt = 3.6e-05 s): about "), timeout=120,
                 what="the estimate on stderr")
        wait_for((tmp_path / "o" / "long.mcap.part").exists, timeout=60, what="the episode's log")
        w.proc.send_signal(signal.SIGTERM)
        r = w.finish()
    finally:
        if w.proc.poll() is None:
            w.proc.kill()
            w.finish()
    assert r.code == 143, r.err
    assert len([line for line in r.err_lines if "about" in line]) == 1  # one line, before the work
    assert read_metadata(tmp_path / "o" / "long.mcap")["result"]["status"] == "interrupted"
