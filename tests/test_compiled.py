"""The compiled step as the episode runs it: batches of any size give the same episode,
MuJoCo's callback is installed only while an episode runs (whatever ends it), a foreign
MjData is left alone, and the first compilation says so (or that it cannot be cached)."""

from __future__ import annotations

import signal
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from hfpc.log.reader import read_events, read_states
from hfpc.scenario import Scenario
from hfpc.sim import compiled, episode
from hfpc.sim.build import make_sim
from hfpc.sim.episode import run_episode
from hfpc.sim.mujoco_plant import MujocoSim

FAULTS = dict(dropout_start=0.05, dropout_end=0.08, spike_amplitude=5.0, spike_period=0.04,
              retract_distance=0.01, retract_start=0.1, retract_end=0.12, stiffness_step=2e4,
              stiffness_step_time=0.15, tau_limit=900.0, sensor_noise=0.3)  # fmt: skip


@pytest.mark.parametrize("plant", ["mujoco", "ideal"])
def test_batches_of_1_and_k_give_the_same_log_and_metrics(tmp_path: Path, plant: str,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """The paper episode with every fault and sensor noise, in batches of 1, 7 and the default:
    the metrics, every logged state and every event are the same, bit for bit, and so are the
    log files' bytes."""
    s = Scenario(plant=plant, duration=0.2, **FAULTS)
    out = {}
    for size in (1, 7, episode.BATCH):
        monkeypatch.setattr(episode, "BATCH", size)
        path = tmp_path / f"b{size}.mcap"
        res = run_episode(s, log_path=path, record=True)
        assert res.metrics.status == "completed", res.metrics.reason
        out[size] = (res.metrics.to_dict(), read_states(path), read_events(path), path.read_bytes(),
                     res.series)
    ref = out[episode.BATCH]
    assert any("fault: force spike" in e.message for e in ref[2])
    for size in (1, 7):
        metrics, states, events, raw, series = out[size]
        assert metrics == ref[0]
        for name, values in states.items():
            np.testing.assert_array_equal(values, ref[1][name], err_msg=name)
        assert events == ref[2]
        assert raw == ref[3]
        for name, values in series.items():
            np.testing.assert_array_equal(values, ref[4][name], err_msg=name)


def _fails(rows: np.ndarray) -> None:
    raise RuntimeError("hook failed")


@pytest.mark.parametrize("how", ["hook", "signal", "diverged", "completed"])
def test_the_callback_is_installed_only_while_the_episode_runs(how: str) -> None:
    """However a MuJoCo episode ends (a failing hook, SIGINT, a divergence, its end), the
    control callback installed before it is back afterwards."""
    assert mujoco.get_mjcb_control() is None
    s = Scenario(duration=1.0 if how == "diverged" else 0.1, kd=5000.0 if how == "diverged" else 200.0)
    seen: list[Any] = []

    def hook(rows: np.ndarray) -> None:
        seen.append(mujoco.get_mjcb_control())
        if how == "signal" and len(seen) == 2:
            signal.raise_signal(signal.SIGINT)

    res = run_episode(s, record=False, on_batch=_fails if how == "hook" else hook)
    want = {"hook": "error", "signal": "interrupted", "diverged": "diverged", "completed": "completed"}[how]
    assert res.metrics.status == want, res.metrics.reason
    assert mujoco.get_mjcb_control() is None
    if how != "hook":
        assert seen and all(cb is not None for cb in seen)  # installed while it ran


def test_an_exception_inside_the_block_restores_the_previous_callback() -> None:
    sim = make_sim(Scenario(duration=0.01))
    assert isinstance(sim, MujocoSim)
    with pytest.raises(ZeroDivisionError), sim.running():
        assert mujoco.get_mjcb_control() is not None
        raise ZeroDivisionError
    assert mujoco.get_mjcb_control() is None


def test_a_foreign_mjdata_is_left_alone() -> None:
    """While an episode's callback is installed, stepping another MjData of the same model
    neither writes its controls nor moves the episode."""
    sim = make_sim(Scenario(duration=0.01))
    assert isinstance(sim, MujocoSim)
    other = mujoco.MjData(sim.model)
    other.ctrl[:] = (1.5, -2.5)
    before = sim.blob.data.copy()
    from hfpc.sim import record

    buf, flags = record.empty(3), np.zeros(3)
    with sim.running():
        sim.steps(buf, flags, 3)
        after = sim.blob.data.copy()
        mujoco.mj_step(sim.model, other)
        np.testing.assert_array_equal(other.ctrl, (1.5, -2.5))
        np.testing.assert_array_equal(sim.blob.data, after)
    assert not np.array_equal(before, after)


def test_first_compilation_is_said_and_an_uncachable_one_too(monkeypatch: pytest.MonkeyPatch,
                                                             capsys: pytest.CaptureFixture[str]) -> None:
    """With no cached copy, ensure() says it compiles before it does, then how long it took;
    when the cache cannot be written it says that every process will compile again and how
    to choose another folder. With a cached copy it says nothing."""
    calls: list[str] = []
    state = {"cached": False, "writable": True}

    def cached(cache: Any) -> bool:
        return state["cached"]

    def warm() -> None:
        calls.append("warm")
        state["cached"] = state["writable"]

    monkeypatch.setattr(compiled, "cached", cached)
    monkeypatch.setattr(compiled, "_warm", warm)
    for writable in (True, False):
        monkeypatch.setattr(compiled, "_CHECKED", [])
        monkeypatch.setattr(compiled.os, "access", lambda path, mode, w=writable: w)
        state.update(cached=False, writable=writable)
        compiled.ensure()
        err = capsys.readouterr().err
        assert "compiling the controller" in err and "compiled in" in err
        assert ("not writable" in err and "NUMBA_CACHE_DIR" in err) == (not writable)
    monkeypatch.setattr(compiled, "_CHECKED", [])
    state["cached"] = True
    compiled.ensure()
    assert capsys.readouterr().err == "" and calls == ["warm", "warm"]


def test_this_environment_has_the_compiled_step_cached() -> None:
    """After an episode ran, every entry point's machine code is in numba's cache."""
    run_episode(Scenario(duration=0.01), record=False)
    run_episode(Scenario(duration=0.01, plant="ideal"), record=False)
    assert all(compiled.cached(c) for c in compiled._entry_points())
