"""Episodes end to end on both plants: convergence, agreement, and the callback's guard."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from helpers import capture_sims, poison_reading
from hfpc.control.controller import Controller
from hfpc.errors import HfpcError
from hfpc.log.reader import iter_records
from hfpc.log.writer import EpisodeLog
from hfpc.model.arm import TwoLinkArm
from hfpc.scenario import Scenario
from hfpc.sim import episode, record
from hfpc.sim.build import make_sim
from hfpc.sim.episode import BATCH, HOOK_BATCH, EpisodeResult, run_episode
from hfpc.sim.metrics import ACTIVE_ZETA
from hfpc.sim.mujoco_plant import MujocoSim
from hfpc.sim.step import Sim, halted
from hfpc.sim.stepper import PS_STATUS, PS_T, SINGULAR_H

PLANT_FIELDS = ("t", "q", "qd", "x", "force", "force_error", "contact", "unknown_torque")
"""The row's fields the plant writes (NaN in a command evaluated from Python)."""

EXACT = dict(disturbance=0.0, friction1=0.0, friction2=0.0)  # exact model, nothing unknown


@pytest.fixture(scope="module")
def paper_runs() -> dict[str, EpisodeResult]:
    """The paper scenario, 15 s, literally, on both plants."""
    return {p: run_episode(Scenario(plant=p)) for p in ("ideal", "mujoco")}


@pytest.mark.parametrize("plant", ["ideal", "mujoco"])
def test_exact_model_drives_errors_to_zero(plant: str) -> None:
    """Measured here: late force RMS 1.1e-4 N (ideal), 7.3e-3 N (MuJoCo, one-step sensor
    delay); late x2 RMS 8.5e-9 m and 2.1e-7 m. Asserted with ~10x margin."""
    m = run_episode(Scenario(plant=plant, duration=4.0, **EXACT)).metrics
    assert m.status == "completed" and m.contact_fraction > 0.999  # all but t = 0 (zero force)
    assert m.force_rms_late < (1e-3 if plant == "ideal" else 0.08)
    assert m.x2_rms_late < (1e-7 if plant == "ideal" else 3e-6)


def test_lyapunov_candidate_does_not_increase() -> None:
    """(33) with W* = 0, phi* = 0 is the true candidate when nothing is unknown (ideal plant).

    Measured: largest one-step increase 2.3e-7 J against L(0) = 3.55 J, from the
    discontinuous robust term in discrete time; L falls to 0.3 % of L(0) in 5 s.
    """
    s = run_episode(Scenario(plant="ideal", duration=5.0, **EXACT)).series
    lyap = s["lyapunov"]
    assert np.max(np.diff(lyap)) < 1e-5 * lyap[0]
    assert lyap[-1] < 0.01 * lyap[0]


def test_paper_scenario_plants_agree(paper_runs: dict[str, EpisodeResult]) -> None:
    """MuJoCo (semi-implicit Euler, 1 ms sensor delay) and the ideal plant (RK4, no delay)
    differ at O(dt): measured 0.1 % on the force RMS and 0.2 % on the x2 RMS; allowed 2 % and 5 %."""
    a, b = paper_runs["ideal"].metrics, paper_runs["mujoco"].metrics
    assert a.status == b.status == "completed"
    assert b.force_rms == pytest.approx(a.force_rms, rel=0.02)
    assert b.force_rms_late == pytest.approx(a.force_rms_late, rel=0.02)
    assert b.x2_rms == pytest.approx(a.x2_rms, rel=0.05)
    assert b.contact_fraction == pytest.approx(a.contact_fraction, abs=0.02)
    fa, fb = paper_runs["ideal"].series["force"], paper_runs["mujoco"].series["force"]
    assert np.sqrt(np.mean((fa - fb) ** 2)) < 0.05 * np.sqrt(np.mean(fa**2))


def test_paper_scenario_literal_result(paper_runs: dict[str, EpisodeResult]) -> None:
    """The literal settings do not make the force error converge to zero (a result, not a bug):
    the 80 N m disturbance is left to K_d and a bound that grows about 3.6 N m/s; the tip leaves
    the wall for part of every disturbance period, and the RBF network is inert (zeta ~ 1e-130)."""
    m = paper_runs["mujoco"].metrics
    assert m.force_rms_late > 5.0
    assert m.contact_fraction < 0.95
    assert m.zeta_max < 1e-100 and m.w_norm < 1e-9
    assert m.beta_hat > 10.0


def _mujoco_sim(**kw: object) -> MujocoSim:
    """A 0.3 s MuJoCo sim of the paper law."""
    sim = make_sim(Scenario(duration=0.3, **kw))  # type: ignore[arg-type]
    assert isinstance(sim, MujocoSim)
    return sim


def _trace(sim: MujocoSim, steps: int, extra_forward: bool) -> np.ndarray:
    """``steps`` physics steps one at a time (a user's mj_forward before each, if
    ``extra_forward``): each row's state and torque with the adaptive state after it."""
    buf, flags = record.empty(1), np.zeros(1)
    out = []
    with sim.running():
        for _ in range(steps):
            if extra_forward:
                mujoco.mj_forward(sim.model, sim.data)
            assert sim.steps(buf, flags, 1) == 1, f"no row; PS_STATUS {sim.blob['PS'][PS_STATUS]:g}"
            row = record.rows(buf)[0]
            out.append(np.r_[row["q"], row["qd"], row["tau"], sim.blob["S"][:4], sim.blob["W"].ravel()])
    return np.array(out)


def test_adaptation_advances_once_per_step_despite_extra_forward() -> None:
    """A user's mj_forward between steps (the callback runs in it too) does not move the
    adaptive state nor change the trace: the same rows, phi^ and W^ as without it."""
    base = _trace(_mujoco_sim(), 300, extra_forward=False)
    extra = _trace(_mujoco_sim(), 300, extra_forward=True)
    assert np.any(base[-1, 6:10] != 0.0)  # phi^ moved: the comparison covers the adaptation
    np.testing.assert_allclose(extra, base, rtol=0, atol=1e-9)


def test_adaptation_advances_once_per_step_with_rk4(nominal: TwoLinkArm) -> None:
    """RK4 runs the callback four times a step; the adaptive state moves once a step, with
    the command of the step's first call (the state at the step's start), which is also the
    command the step reports (its row; the applied torque is the last stage's). Checked
    against the same compiled law stepped from Python (Controller) on each row."""
    s = Scenario(duration=0.3, integrator="RK4")
    sim = make_sim(s)
    assert isinstance(sim, MujocoSim)
    n = 100
    buf, flags = record.empty(n), np.zeros(n)
    with sim.running():
        assert sim.steps(buf, flags, n) == n
    rows = record.rows(buf)
    ctrl = Controller(s, nominal)
    law = [f for f in record.NAMES if f not in PLANT_FIELDS + ("tau",)]
    later_stages = 0
    for row in rows:
        first = ctrl.command(float(row["t"]), row["q"][:2], row["qd"][:2], float(row["measured"]))
        mine = record.trim(np.frombuffer(row.tobytes()), 2)  # the row as the two-link command has it
        for name in law:  # the row is the first call's command
            np.testing.assert_array_equal(mine[name], first[name], err_msg=name)
        later_stages += not np.array_equal(mine["tau"], first["tau"])
        ctrl.advance(row, sim.dt)
    assert later_stages > n // 2  # the later stages did recompute the torque
    assert np.any(ctrl.state[:4] != 0.0)
    np.testing.assert_allclose(sim.blob["S"], ctrl.state, rtol=1e-12, atol=0)  # moved once a step
    np.testing.assert_allclose(sim.blob["W"], ctrl.W, rtol=1e-12, atol=0)


def test_previous_callback_restored_on_error() -> None:
    """An error inside the step (here the sensor's error stream fails) leaves the control
    callback and the warning printer installed before the block in place."""
    def other(m: mujoco.MjModel, d: mujoco.MjData) -> None:
        pass

    def boom(k: int) -> np.ndarray:
        raise RuntimeError("sensor failed")

    mujoco.set_mjcb_control(other)
    try:
        sim = _mujoco_sim()
        sim.errors = boom
        warning_before = mujoco.get_mju_user_warning()
        buf, flags = record.empty(1), np.zeros(1)
        with pytest.raises(RuntimeError, match="sensor failed"):
            with sim.running():
                assert mujoco.get_mjcb_control() is not other
                sim.steps(buf, flags, 1)
        assert mujoco.get_mjcb_control() is other
        assert mujoco.get_mju_user_warning() is warning_before
    finally:
        mujoco.set_mjcb_control(None)


def test_force_reading_is_one_step_old() -> None:
    """The controller at step k sees the touch sensor value of step k-1."""
    sim = _mujoco_sim(x2_start=0.0)
    buf, flags = record.empty(50), np.zeros(50)
    with sim.running():
        assert sim.steps(buf, flags, 50) == 50
    rows = record.rows(buf)
    assert rows["force"].max() > 1.0
    np.testing.assert_array_equal(rows["measured"][1:], rows["force"][:-1])


def test_step_refuses_outside_running_and_identical_sims_step_alike() -> None:
    """steps() refuses outside ``with sim.running()``; inside, two sims of one scenario give
    the same rows, fault bits and adaptive state, bit for bit."""
    s = Scenario(duration=0.05)
    a, b = make_sim(s), make_sim(s)
    assert isinstance(a, MujocoSim) and isinstance(b, MujocoSim)
    bufs, flags = [record.empty(30), record.empty(30)], [np.zeros(30), np.zeros(30)]
    fresh = bufs[0].copy()
    with pytest.raises(RuntimeError, match="inside `with sim.running"):
        a.steps(bufs[0], flags[0], 30)
    assert bufs[0].tobytes() == fresh.tobytes()  # nothing written
    for sim, buf, fl in zip((a, b), bufs, flags, strict=True):
        with sim.running():
            assert sim.steps(buf, fl, 30) == 30
    assert bufs[0].tobytes() == bufs[1].tobytes() and flags[0].tobytes() == flags[1].tobytes()
    assert a.blob.data.tobytes() == b.blob.data.tobytes()


@pytest.mark.parametrize("plant", ["mujoco", "ideal"])
def test_stepping_by_hand_equals_the_episode_loop(plant: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """The same scenario (network active, boundary layer on), stepped by hand through the Sim
    protocol (batches of 37) and run by run_episode: the same rows, series and adaptive
    state, bit for bit."""
    s = Scenario(plant=plant, duration=0.5, boundary_layer=0.02, input_norm=True, sigma=20.0)
    sim = make_sim(s)
    parts = []
    with sim.running():
        done = 0
        while done < s.n_steps:
            buf, flags = record.empty(37), np.zeros(37)
            n = sim.steps(buf, flags, min(37, s.n_steps - done))
            assert n > 0, halted(sim.blob)
            parts.append(record.rows(buf[:n]).copy())
            done += n
    steps = np.concatenate(parts)
    kept: list[np.ndarray] = []
    built = capture_sims(monkeypatch)
    res = run_episode(s, on_batch=kept.append)
    assert res.ok and res.metrics.steps == s.n_steps
    assert len(kept) > 1 and steps.tobytes() == np.concatenate(kept).tobytes()
    by_hand = record.series(steps)
    assert by_hand.keys() == res.series.keys()
    for k in by_hand:
        assert np.array_equal(by_hand[k], res.series[k]), k
    for block in ("S", "W"):
        assert sim.blob[block].tobytes() == built[0].blob[block].tobytes(), block
    assert float(steps["zeta_max"].max()) > ACTIVE_ZETA  # the network acts in this case
    assert float(np.abs(res.series["nn_out"]).max()) > 0.0
    assert np.any(sim.blob["W"] != 0.0)


# -- the one loop's paths: record=True / False, with and without an on_batch hook ---------

LOOP_CASES = {
    "paper": dict(duration=2.0),
    "noise": dict(duration=1.0, seed=3, sensor_noise=0.5),
    "input_norm": dict(duration=1.0, input_norm=True, sigma=20.0),
    "faults": dict(duration=3.0, tau_limit=300.0, dropout_start=0.5, dropout_end=0.7,
                   spike_amplitude=5.0, spike_period=0.4, retract_distance=0.01,
                   retract_start=1.0, retract_end=1.5, stiffness_step=2e4, stiffness_step_time=2.0),
    "singular": dict(wall_x=0.85, x2_final=0.15, x2_tau=0.3, duration=2.0, disturbance=0.0),
    "diverged": dict(kd=5000.0, duration=1.0),
}


def _messages(path: Path) -> list[tuple[str, int, bytes]]:
    """(topic, log_time, payload) of every message of an MCAP log, in file order."""
    topics: dict[int, str] = {}
    out = []
    for rec in iter_records(path):
        name = type(rec).__name__
        if name == "Channel":
            topics[rec.id] = rec.topic
        elif name == "Message":
            out.append((topics[rec.channel_id], rec.log_time, bytes(rec.data)))
    return out


PATHS = {
    "batched": dict(record=False),
    "recorded": dict(record=True),
    "hooked": dict(record=False, on_batch=True),
}
"""The loop's paths: no series, BATCH steps a batch (what the CLI and sweeps run); the
series kept; an on_batch hook, which makes every batch HOOK_BATCH steps."""


def _paths(s: Scenario, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, EpisodeResult]:
    """The episode through each of PATHS, all logged; checks each path batches as it should."""
    writes: list[int] = []
    write = EpisodeLog.write

    def recorded(self: EpisodeLog, rows: np.ndarray) -> None:
        writes.append(len(rows))
        write(self, rows)

    monkeypatch.setattr(EpisodeLog, "write", recorded)
    out = {}
    for name, kw in PATHS.items():
        writes.clear()
        hooked: list[int] = []

        def hook(rows: np.ndarray, hooked: list[int] = hooked) -> None:
            hooked.append(len(rows))

        res = run_episode(s, record=bool(kw["record"]), on_batch=hook if "on_batch" in kw else None,
                          log_path=tmp_path / f"{name}.mcap")
        n = res.metrics.steps
        assert sum(writes) == n > 0  # every step logged once
        if "on_batch" in kw:  # HOOK_BATCH steps a batch (the last one cut short), the hook saw each
            assert sum(hooked) == n and set(hooked[:-1]) <= {HOOK_BATCH} and 0 < hooked[-1] <= HOOK_BATCH
            assert max(writes) <= HOOK_BATCH
        else:  # BATCH steps a batch (an event splits the log's writes of a batch)
            assert max(writes) <= min(BATCH, n) and (n <= HOOK_BATCH or max(writes) > HOOK_BATCH)
        if kw["record"]:
            assert len(res.series["t"]) == n
        else:
            assert res.series == {}
        out[name] = res
    return out


def _assert_same(a_res: EpisodeResult, b_res: EpisodeResult) -> None:
    a, b = a_res.metrics.to_dict(), b_res.metrics.to_dict()
    assert a.keys() == b.keys()
    for k in a:  # bit-identical, NaN included (the late metrics of an early end)
        assert repr(a[k]) == repr(b[k]), (k, a[k], b[k])
    assert a_res.log_path is not None and b_res.log_path is not None
    ma, mb = _messages(a_res.log_path), _messages(b_res.log_path)
    assert len(ma) == len(mb) and ma == mb  # in file order, though the paths batch differently


@pytest.mark.parametrize("case", list(LOOP_CASES))
def test_loop_paths_agree(case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Same metrics (bit for bit) and the same log, every message of every topic, whether the
    series is recorded or not and whether an on_batch hook makes the batches HOOK_BATCH long."""
    runs = _paths(Scenario(**LOOP_CASES[case]), tmp_path, monkeypatch)  # type: ignore[arg-type]
    base = runs["batched"]
    for name in ("recorded", "hooked"):
        _assert_same(base, runs[name])
    events = [m for m in _messages(base.log_path) if m[0] == "/events"]  # type: ignore[arg-type]
    assert len(events) >= (1 if case == "diverged" else 2)  # contact, faults, near-singular H
    if case == "diverged":
        assert base.metrics.status == "diverged" and "torque" in base.metrics.reason
    expected = {"singular": b"near-singular H", "faults": b"fault: wall stiffness"}.get(case)
    assert expected is None or any(expected in m[2] for m in events)


def halt_at(monkeypatch: pytest.MonkeyPatch, k_halt: int) -> None:
    """The episode's compiled step refuses step k_halt as it does when H is exactly
    singular: the rows before it written, then PS_STATUS = SINGULAR_H at its time."""
    def halting(s: Scenario) -> Sim:
        sim = make_sim(s)
        steps, done = sim.steps, [0]

        def until_halt(buf: np.ndarray, flags: np.ndarray, k: int) -> int:
            n = steps(buf, flags, min(k, k_halt - done[0]))
            done[0] += n
            if done[0] >= k_halt:
                sim.blob["PS"][PS_STATUS], sim.blob["PS"][PS_T] = SINGULAR_H, k_halt * s.dt
            return n

        sim.steps = until_halt  # type: ignore[method-assign, assignment]
        return sim

    monkeypatch.setattr(episode, "make_sim", halting)


@pytest.mark.parametrize("fail", ["nan", "halt"])
def test_loop_paths_agree_on_failure(fail: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A NaN torque (divergence check) or the compiled step halting (H exactly singular) at
    t = 0.1 s: the same status, reason, metrics of the steps done, and log, on every path."""
    if fail == "nan":
        poison_reading(monkeypatch, 0.1, np.nan)
    else:
        halt_at(monkeypatch, 100)
    runs = _paths(Scenario(duration=0.5), tmp_path, monkeypatch)
    for name in ("recorded", "hooked"):
        _assert_same(runs["batched"], runs[name])
    m = runs["batched"].metrics
    assert (m.status, m.reason) == {
        "nan": ("diverged", "non-finite tau at t = 0.1000 s"),
        "halt": ("error", "HfpcError: H is exactly singular at t = 0.1000 s (no inverse)"),
    }[fail]
    assert m.steps == (101 if fail == "nan" else 100)


def test_log_failure_ends_episode_without_duplicates(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A write that fails half-way through a batch of steps ends the episode with status
    "error"; the log is still closed, and no step is handed over twice."""
    original = EpisodeLog.write
    failed: list[int] = []

    def failing(self: EpisodeLog, rows: np.ndarray) -> None:
        if not failed and rows["t"][0] >= 1.0 - 1e-9:  # the second batch: half of a write, then "full"
            failed.append(len(rows) // 2)
            original(self, rows[: len(rows) // 2])
            raise HfpcError("disk full")
        original(self, rows)

    monkeypatch.setattr(EpisodeLog, "write", failing)
    res = run_episode(Scenario(duration=2.5), record=False, log_path=tmp_path / "fail.mcap")
    assert res.metrics.status == "error" and "disk full" in res.metrics.reason
    assert res.metrics.steps == 2 * BATCH  # the batch that failed counted, none after it
    assert res.log_path is not None and res.log_path.exists()
    times = [t for topic, t, _ in _messages(res.log_path) if topic == "/hfpc/state"]
    assert failed and failed[0] > 0
    assert len(times) == len(set(times)) == BATCH + failed[0]  # the first batch and half a write, none twice
