"""Episodes end to end on both plants: convergence, agreement, and the callback's guard."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hfpc.control.command import Command
from hfpc.control.law import PaperController
from hfpc.errors import HfpcError
from hfpc.log.reader import iter_records
from hfpc.log.writer import EpisodeLog
from hfpc.model.plant import build_plant
from hfpc.scenario import Scenario
from hfpc.sim.build import make_controller, make_sim
from hfpc.sim.episode import LOG_BATCH, EpisodeResult, run_episode, series
from hfpc.sim.mujoco_plant import MujocoSim
from hfpc.sim.step import Step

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


def _mujoco_sim(wrap: Callable[[PaperController], None] | None = None, **kw: object) -> MujocoSim:
    """A 0.3 s MuJoCo sim of the paper law; ``wrap`` may replace the controller's command or
    advance before the sim takes them (the sim binds ``command`` when it is built)."""
    s = Scenario(duration=0.3, **kw)  # type: ignore[arg-type]
    ctrl = make_controller(s, build_plant(s))
    assert isinstance(ctrl, PaperController)
    if wrap is not None:
        wrap(ctrl)
    sim = make_sim(s, ctrl)
    assert isinstance(sim, MujocoSim) and sim.controller is ctrl
    return sim


def _trace(sim: MujocoSim, steps: int, extra_forward: bool) -> tuple[np.ndarray, int]:
    calls = 0
    ctrl = sim.controller
    assert isinstance(ctrl, PaperController)
    advance = ctrl.advance

    def counted(cmd, dt):  # type: ignore[no-untyped-def]
        nonlocal calls
        calls += 1
        advance(cmd, dt)

    ctrl.advance = counted
    rows = []
    with sim.running():
        for _ in range(steps):
            if extra_forward:
                mujoco.mj_forward(sim.model, sim.data)
            rec = sim.step()
            rows.append(np.r_[rec.q1, rec.q2, rec.dq1, rec.dq2, rec.tau1, rec.tau2, ctrl.phi, ctrl.W.ravel()])
    return np.array(rows), calls


def test_adaptation_advances_once_per_step_despite_extra_forward() -> None:
    base, n_base = _trace(_mujoco_sim(), 300, extra_forward=False)
    extra, n_extra = _trace(_mujoco_sim(), 300, extra_forward=True)
    assert n_base == n_extra == 300
    np.testing.assert_allclose(extra, base, rtol=0, atol=1e-9)


def test_adaptation_advances_once_per_step_with_rk4() -> None:
    """RK4 runs the callback four times a step; the adaptive state moves once a step, with
    the command of the step's first call (the state at the step's start), which is also the
    command the step reports."""
    calls: list[tuple[float, Command]] = []
    advanced: list[Command] = []
    phi_rates = []

    def wrap(ctrl: PaperController) -> None:
        command, advance = ctrl.command, ctrl.advance

        def counted(t, *args):  # type: ignore[no-untyped-def]
            cmd = command(t, *args)
            calls.append((t, cmd))
            return cmd

        def recorded(cmd, dt):  # type: ignore[no-untyped-def]
            advanced.append(cmd)
            phi_rates.append(np.array(cmd.dphi) * dt)
            advance(cmd, dt)

        ctrl.command, ctrl.advance = counted, recorded

    sim = _mujoco_sim(wrap, integrator="RK4")
    with sim.running():
        recs = [sim.step() for _ in range(100)]
    assert len(calls) == 400  # the callback ran four times a step
    assert len(phi_rates) == len(advanced) == 100  # the adaptive state moved once a step
    np.testing.assert_allclose(sim.controller.phi, np.sum(phi_rates, axis=0), rtol=1e-12)  # type: ignore[attr-defined]
    for k, rec in enumerate(recs):
        t_first, first = calls[4 * k]
        assert t_first == rec.t and first is advanced[k] is rec.cmd


def test_previous_callback_restored_on_error() -> None:
    def other(m: mujoco.MjModel, d: mujoco.MjData) -> None:
        pass

    def wrap(ctrl: PaperController) -> None:
        def boom(*args):  # type: ignore[no-untyped-def]
            raise RuntimeError("controller failed")

        ctrl.command = boom

    mujoco.set_mjcb_control(other)
    try:
        sim = _mujoco_sim(wrap)
        warning_before = mujoco.get_mju_user_warning()
        with pytest.raises(RuntimeError, match="controller failed"):
            with sim.running():
                sim.step()
        assert mujoco.get_mjcb_control() is other
        assert mujoco.get_mju_user_warning() is warning_before
    finally:
        mujoco.set_mjcb_control(None)


def test_force_reading_is_one_step_old() -> None:
    """The controller at step k sees the touch sensor value of step k-1."""
    sim = _mujoco_sim(x2_start=0.0)
    with sim.running():
        recs = [sim.step() for _ in range(50)]
    forces = [r.force for r in recs]
    measured = [r.measured for r in recs]
    assert max(forces) > 1.0
    np.testing.assert_array_equal(measured[1:], forces[:-1])


def _same_steps(a: list[Step], b: list[Step]) -> None:
    """Steps equal bit for bit, the command's RBF activations (an array or None) included."""
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert x[:12] == y[:12]
        assert {k: v for k, v in x.cmd._asdict().items() if k != "zeta"} == {
            k: v for k, v in y.cmd._asdict().items() if k != "zeta"}
        assert (x.cmd.zeta is None) == (y.cmd.zeta is None)
        if x.cmd.zeta is not None:
            assert np.array_equal(x.cmd.zeta, y.cmd.zeta)


def test_step_refuses_outside_running_and_identical_sims_step_alike() -> None:
    """step() refuses outside ``with sim.running()``; inside, two sims of one scenario give
    the same steps, bit for bit."""
    s = Scenario(duration=0.05)
    a, b = make_sim(s), make_sim(s)
    assert isinstance(a, MujocoSim) and isinstance(b, MujocoSim)
    with pytest.raises(RuntimeError, match="inside `with sim.running"):
        a.step()
    with a.running():
        va = [a.step() for _ in range(30)]
    with b.running():
        vb = [b.step() for _ in range(30)]
    _same_steps(va, vb)


@pytest.mark.parametrize("plant", ["mujoco", "ideal"])
def test_stepping_by_hand_equals_the_episode_loop(plant: str) -> None:
    """The same scenario (network active, boundary layer on), stepped by hand through the Sim
    protocol and run by run_episode: the same steps, series and adaptive state, bit for bit."""
    s = Scenario(plant=plant, duration=0.5, boundary_layer=0.02, input_norm=True, sigma=20.0)
    sim = make_sim(s)
    with sim.running():
        steps = [sim.step() for _ in range(s.n_steps)]
    kept: list[Step] = []
    res = run_episode(s, on_step=kept.append)
    assert res.ok and res.metrics.steps == s.n_steps
    _same_steps(steps, kept)
    by_hand = series(steps)
    assert by_hand.keys() == res.series.keys()
    for k in by_hand:
        assert np.array_equal(by_hand[k], res.series[k]), k
    assert any(st.cmd.zeta is not None for st in steps)  # the network acts in this case
    assert float(np.abs(res.series["nn_out"]).max()) > 0.0


# -- the one loop's paths: record=True / False, with and without an on_step hook ----------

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
    "hooked": dict(record=False, on_step=True),
}
"""The loop's paths: no series, LOG_BATCH steps a batch (what the CLI and sweeps run); the
series kept; an on_step hook, which makes every batch one step."""


def _paths(s: Scenario, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> dict[str, EpisodeResult]:
    """The episode through each of PATHS, all logged; checks each path batches as it should."""
    batches: list[int] = []
    write = EpisodeLog.write

    def recorded(self: EpisodeLog, steps) -> None:  # type: ignore[no-untyped-def]
        batches.append(len(steps))
        write(self, steps)

    monkeypatch.setattr(EpisodeLog, "write", recorded)
    out = {}
    for name, kw in PATHS.items():
        batches.clear()
        hooked: list[float] = []
        hook = hooked.append if "on_step" in kw else None
        res = run_episode(s, record=bool(kw["record"]), on_step=hook, log_path=tmp_path / f"{name}.mcap")
        n = res.metrics.steps
        assert sum(batches) == n > 0  # every step logged once
        if "on_step" in kw:
            assert set(batches) == {1} and len(hooked) == n  # one step a batch, the hook saw each
        else:
            assert max(batches) == min(LOG_BATCH, n)  # LOG_BATCH steps a batch (events cut one short)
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
    series is recorded or not and whether an on_step hook makes the batches one step long."""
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


@pytest.mark.parametrize("fail", ["nan", "raise"])
def test_loop_paths_agree_on_failure(fail: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A NaN torque (divergence check) or an exception in the controller at t = 0.1 s: the
    same status, reason, metrics of the steps done, and log, on every path."""
    import hfpc.control.law as law

    original = law.command

    def failing(*args):  # type: ignore[no-untyped-def]
        cmd = original(*args)
        if args[2] >= 0.1 - 1e-9:  # (law, state, t, ...)
            if fail == "raise":
                raise RuntimeError("controller failed")
            return cmd._replace(tau1=np.nan)
        return cmd

    monkeypatch.setattr(law, "command", failing)  # PaperController binds law.command when built
    runs = _paths(Scenario(duration=0.5), tmp_path, monkeypatch)
    for name in ("recorded", "hooked"):
        _assert_same(runs["batched"], runs[name])
    status = {"nan": "diverged", "raise": "error"}[fail]
    m = runs["batched"].metrics
    assert m.status == status and m.steps == (101 if fail == "nan" else 100)


def test_log_failure_ends_episode_without_duplicates(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A write that fails half-way through a batch of steps ends the episode with status
    "error"; the log is still closed, and no step is handed over twice."""
    original = EpisodeLog.write
    calls = 0

    def failing(self: EpisodeLog, steps) -> None:  # type: ignore[no-untyped-def]
        nonlocal calls
        calls += 1
        if calls == 2:  # the second batch: half of it is written, then the disk "fails"
            original(self, steps[: len(steps) // 2])
            raise HfpcError("disk full")
        original(self, steps)

    monkeypatch.setattr(EpisodeLog, "write", failing)
    res = run_episode(Scenario(duration=1.0), record=False, log_path=tmp_path / "fail.mcap")
    assert res.metrics.status == "error" and "disk full" in res.metrics.reason
    assert res.log_path is not None and res.log_path.exists()
    times = [t for topic, t, _ in _messages(res.log_path) if topic == "/hfpc/state"]
    assert len(times) == len(set(times)) == LOG_BATCH + LOG_BATCH // 2  # 200 + 100, none twice
