"""Episodes end to end on both plants: convergence, agreement, and the callback's guard."""

from __future__ import annotations

import contextlib
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hfpc.scenario import Scenario
from hfpc.sim.episode import EpisodeResult, run_episode
from hfpc.sim.factory import make_sim
from hfpc.sim.mujoco_sim import MujocoSim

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


def _mujoco_sim(fast: bool = False, **kw: object) -> MujocoSim:
    """The general controller unless fast (these tests wrap command / advance)."""
    sim = make_sim(Scenario(duration=0.3, **kw), fast=fast)  # type: ignore[arg-type]
    assert isinstance(sim, MujocoSim)
    return sim


def _trace(sim: MujocoSim, steps: int, extra_forward: bool) -> tuple[np.ndarray, int]:
    calls = 0
    advance = sim.controller.advance

    def counted(cmd, dt):  # type: ignore[no-untyped-def]
        nonlocal calls
        calls += 1
        advance(cmd, dt)

    sim.controller.advance = counted  # type: ignore[method-assign]
    rows = []
    with sim.running():
        for _ in range(steps):
            if extra_forward:
                mujoco.mj_forward(sim.model, sim.data)
            rec = sim.step()
            rows.append(np.r_[rec.q, rec.dq, rec.tau, sim.controller.phi, sim.controller.W.ravel()])
    return np.array(rows), calls


def test_adaptation_advances_once_per_step_despite_extra_forward() -> None:
    base, n_base = _trace(_mujoco_sim(), 300, extra_forward=False)
    extra, n_extra = _trace(_mujoco_sim(), 300, extra_forward=True)
    assert n_base == n_extra == 300
    np.testing.assert_allclose(extra, base, rtol=0, atol=1e-9)


def test_adaptation_advances_once_per_step_with_rk4() -> None:
    sim = _mujoco_sim(integrator="RK4")
    commands = 0
    command = sim.controller.command

    def counted(obs):  # type: ignore[no-untyped-def]
        nonlocal commands
        commands += 1
        return command(obs)

    sim.controller.command = counted  # type: ignore[method-assign]
    phi_rates = []
    advance = sim.controller.advance

    def recorded(cmd, dt):  # type: ignore[no-untyped-def]
        phi_rates.append(np.array(cmd.dphi) * dt)
        advance(cmd, dt)

    sim.controller.advance = recorded  # type: ignore[method-assign]
    with sim.running():
        for _ in range(100):
            sim.step()
    assert commands == 400  # the callback ran four times a step
    assert len(phi_rates) == 100  # the adaptive state moved once a step
    np.testing.assert_allclose(sim.controller.phi, np.sum(phi_rates, axis=0), rtol=1e-12)


def test_previous_callback_restored_on_error() -> None:
    def other(m: mujoco.MjModel, d: mujoco.MjData) -> None:
        pass

    mujoco.set_mjcb_control(other)
    try:
        sim = _mujoco_sim()

        def boom(obs):  # type: ignore[no-untyped-def]
            raise RuntimeError("controller failed")

        sim.controller.command = boom  # type: ignore[method-assign]
        with pytest.raises(RuntimeError, match="controller failed"):
            with sim.running():
                sim.step()
        assert mujoco.get_mjcb_control() is other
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


def test_fast_path_is_used_and_advances_once_per_step_with_rk4() -> None:
    """The FastPaperController twin: compute four times a step, advance_last once, with the
    first call's step (as the general path's first-command rule)."""
    from hfpc.control.fast import FastPaperController

    sim = _mujoco_sim(fast=True, integrator="RK4")
    fast = sim.controller
    assert isinstance(fast, FastPaperController)
    computes, advanced = 0, []
    compute, advance_last = fast.compute, fast.advance_last

    def counted(*args: float):  # type: ignore[no-untyped-def]
        nonlocal computes
        computes += 1
        return compute(*args)

    def recorded(dt, step=None):  # type: ignore[no-untyped-def]
        advanced.append(step)
        advance_last(dt, step)

    sim._compute = counted  # type: ignore[method-assign]
    fast.advance_last = recorded  # type: ignore[method-assign]
    with sim.running():
        recs = [sim.step() for _ in range(100)]
    assert computes == 400 and len(advanced) == 100
    assert all(st is not None and st.t == rec.t for st, rec in zip(advanced, recs, strict=True))


@pytest.mark.parametrize("plant", ["mujoco", "ideal"])
def test_fast_and_general_episodes_agree(plant: str) -> None:
    """Same scenario, fast path vs general controller: the same records to ~1e-9."""
    s = Scenario(plant=plant, duration=0.5, boundary_layer=0.02, input_norm=True, sigma=20.0)
    out = {}
    for fast in (True, False):
        sim = make_sim(s, fast=fast)
        rows = []
        with sim.running() if hasattr(sim, "running") else contextlib.nullcontext():  # type: ignore[attr-defined]
            for _ in range(s.n_steps):
                rec = sim.step()
                d = rec.cmd.diagnostics
                rows.append(np.r_[rec.q, rec.dq, rec.tau, rec.force, d.r, d.h_hat, d.beta_hat, d.w_norm,
                                  sim.controller.phi, sim.controller.W.ravel()])
        out[fast] = np.array(rows)
    np.testing.assert_allclose(out[True], out[False], rtol=1e-9, atol=1e-9)


# -- the lean loop (record=False, no on_step) against the plain one ----------------------

LEAN_CASES = {
    "paper": dict(duration=2.0),
    "noise": dict(duration=1.0, seed=3, sensor_noise=0.5),
    "improved": dict(duration=1.0, input_norm=True, sigma=20.0),
    "faults": dict(duration=3.0, tau_limit=300.0, dropout_start=0.5, dropout_end=0.7,
                   spike_amplitude=5.0, spike_period=0.4, retract_distance=0.01,
                   retract_start=1.0, retract_end=1.5, stiffness_step=2e4, stiffness_step_time=2.0),
    "singular": dict(wall_x=0.85, x2_final=0.15, x2_tau=0.3, duration=2.0, disturbance=0.0),
    "diverged": dict(kd=5000.0, duration=1.0),
}


def _messages(path: Path) -> list[tuple[str, int, bytes]]:
    """(topic, log_time, payload) of every message of an MCAP log, in file order."""
    from hfpc.log.reader import iter_records

    topics: dict[int, str] = {}
    out = []
    for rec in iter_records(path):
        name = type(rec).__name__
        if name == "Channel":
            topics[rec.id] = rec.topic
        elif name == "Message":
            out.append((topics[rec.channel_id], rec.log_time, bytes(rec.data)))
    return out


def _lean_and_plain(s: Scenario, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> tuple[
        EpisodeResult, EpisodeResult]:
    """The episode through the lean loop (checked to be used) and through the plain loop
    (an on_step hook forces it), both logged."""
    calls = 0
    value_stepper = MujocoSim.value_stepper

    def counting_stepper(self: MujocoSim):  # type: ignore[no-untyped-def]
        step = value_stepper(self)

        def counted():  # type: ignore[no-untyped-def]
            nonlocal calls
            calls += 1
            return step()

        return counted

    monkeypatch.setattr(MujocoSim, "value_stepper", counting_stepper)
    lean = run_episode(s, record=False, log_path=tmp_path / "lean.mcap")
    n = calls
    assert n - lean.metrics.steps in (0, 1) and n > 0  # + 1: a step that raised
    plain = run_episode(s, record=False, on_step=lambda rec: None, log_path=tmp_path / "plain.mcap")
    assert calls == n  # the plain loop does not use the value stepper
    return lean, plain


def _assert_same(lean: EpisodeResult, plain: EpisodeResult) -> None:
    a, b = lean.metrics.to_dict(), plain.metrics.to_dict()
    assert a.keys() == b.keys()
    for k in a:  # bit-identical, NaN included (the late metrics of an early end)
        assert repr(a[k]) == repr(b[k]), (k, a[k], b[k])
    assert lean.log_path is not None and plain.log_path is not None
    ma, mb = _messages(lean.log_path), _messages(plain.log_path)
    assert len(ma) == len(mb) and ma == mb  # in file order, though the loops batch differently


@pytest.mark.parametrize("case", list(LEAN_CASES))
def test_lean_loop_equals_plain_loop(case: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Same metrics (bit for bit) and the same log, every message of every topic."""
    lean, plain = _lean_and_plain(Scenario(**LEAN_CASES[case]), tmp_path, monkeypatch)  # type: ignore[arg-type]
    _assert_same(lean, plain)
    events = [m for m in _messages(lean.log_path) if m[0] == "/events"]  # type: ignore[arg-type]
    assert len(events) >= (1 if case == "diverged" else 2)  # contact, faults, near-singular H
    if case == "diverged":
        assert lean.metrics.status == "diverged" and "torque" in lean.metrics.reason
    expected = {"singular": b"near-singular H", "faults": b"fault: wall stiffness"}.get(case)
    assert expected is None or any(expected in m[2] for m in events)


@pytest.mark.parametrize("fail", ["nan", "raise"])
def test_lean_loop_equals_plain_loop_on_failure(
    fail: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A NaN torque (divergence check) or an exception in the controller at t = 0.1 s: the
    same status, reason, metrics of the steps done, and log."""
    from hfpc.control.fast import FastPaperController, FastStep

    original = FastPaperController.compute

    def failing(self: FastPaperController, t: float, *args: float) -> FastStep:
        st = original(self, t, *args)
        if t >= 0.1 - 1e-9:
            if fail == "raise":
                raise RuntimeError("controller failed")
            return st._replace(tau1=np.nan)
        return st

    monkeypatch.setattr(FastPaperController, "compute", failing)
    lean, plain = _lean_and_plain(Scenario(duration=0.5), tmp_path, monkeypatch)
    _assert_same(lean, plain)
    status = {"nan": "diverged", "raise": "error"}[fail]
    assert lean.metrics.status == status and lean.metrics.steps == (101 if fail == "nan" else 100)


def test_value_stepper_checks_once_and_steps_like_step_values() -> None:
    """value_stepper() refuses outside running() and without the fast controller; inside,
    its callable gives what step_values() gives on an identical sim."""
    s = Scenario(duration=0.05)
    a, b = make_sim(s), make_sim(s)
    assert isinstance(a, MujocoSim) and isinstance(b, MujocoSim)
    with pytest.raises(RuntimeError, match="inside `with sim.running"):
        a.value_stepper()
    general = make_sim(s, fast=False)
    assert isinstance(general, MujocoSim)
    with general.running(), pytest.raises(RuntimeError, match="needs a FastPaperController"):
        general.value_stepper()
    with a.running():
        step = a.value_stepper()
        va = [step()[:12] for _ in range(30)]
    with b.running():
        vb = [b.step_values()[:12] for _ in range(30)]
    assert va == vb


def test_lean_loop_log_failure_ends_episode_without_duplicates(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A write that fails half-way through a batch of rows ends the episode with status
    "error"; the log is still closed, and no row is handed over twice."""
    from hfpc.errors import HfpcError
    from hfpc.log.writer import EpisodeLog

    original = EpisodeLog.log_rows
    calls = 0

    def failing(self: EpisodeLog, rows) -> None:  # type: ignore[no-untyped-def]
        nonlocal calls
        calls += 1
        if calls == 2:  # the second batch: half of it is written, then the disk "fails"
            original(self, rows[: len(rows) // 2])
            raise HfpcError("disk full")
        original(self, rows)

    monkeypatch.setattr(EpisodeLog, "log_rows", failing)
    res = run_episode(Scenario(duration=1.0), record=False, log_path=tmp_path / "fail.mcap")
    assert res.metrics.status == "error" and "disk full" in res.metrics.reason
    assert res.log_path is not None and res.log_path.exists()
    times = [t for topic, t, _ in _messages(res.log_path) if topic == "/hfpc/state"]
    assert len(times) == len(set(times)) == 300  # 200 + 100, none twice
