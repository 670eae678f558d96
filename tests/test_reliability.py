"""Failing episodes end cleanly: divergence, forced NaN, SIGKILL, Ctrl-C, near-singular H,
and determinism. Every subprocess has a timeout: nothing may hang."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from helpers import poison_reading
from hfpc.cli import main
from hfpc.control.controller import Controller
from hfpc.log.reader import iter_records, read_events, read_metadata, read_states
from hfpc.log.writer import part_path
from hfpc.model.arm import TwoLinkArm
from hfpc.scenario import Scenario
from hfpc.sim.build import paper_law
from hfpc.sim.episode import run_episode

SRC = str(Path(__file__).resolve().parents[1] / "src")
ENV = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
HFPC = [sys.executable, "-m", "hfpc"]
"""This checkout's CLI (never an ``hfpc`` from PATH)."""

# The stretched-out case: the wall is so far (0.85 m) that pushing 20 N into it
# (2 mm) needs |x| > l1 + l2 = 0.864 m at x2 = 0.15 m: the arm ends up straight (q2 -> 0).
STRETCHED = dict(wall_x=0.85, x2_final=0.15, x2_tau=0.3, duration=2.0)


# --- divergence ---------------------------------------------------------------------------


@pytest.mark.parametrize("plant", ["mujoco", "ideal"])
def test_gain_that_really_diverges(plant: str, tmp_path: Path) -> None:
    """kd = 5000 N m s/rad: explicit torque feedback with kd dt / M22 ~ 2.4 > 2 grows about
    3x a step (5.8e3 N m at t = 0 to 1e5 N m at t = 3 ms); the episode stops there."""
    r = run_episode(Scenario(plant=plant, kd=5000.0, duration=1.0), log_path=tmp_path / "d.mcap")
    m = r.metrics
    assert m.status == "diverged" and "torque" in m.reason and m.steps < 20
    last = read_events(tmp_path / "d.mcap")[-1]
    assert last.level == "error" and "status=diverged" in last.message and "torque" in last.message
    assert len(read_states(tmp_path / "d.mcap")["t"]) == m.steps


@pytest.mark.parametrize("controller", ["paper", "raibert-craig"])
@pytest.mark.parametrize("plant", ["mujoco", "ideal"])
def test_forced_nan_torque_stops_at_that_step(
    plant: str, controller: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    poison_reading(monkeypatch, 0.1, np.nan)
    r = run_episode(Scenario(plant=plant, controller=controller, duration=0.5), log_path=tmp_path / "n.mcap")
    assert r.metrics.status == "diverged"
    assert r.metrics.reason == "non-finite tau at t = 0.1000 s"
    assert r.metrics.steps == 101 and len(read_states(tmp_path / "n.mcap")["t"]) == 101
    assert np.all(np.isfinite(r.series["q"])) and np.all(np.isfinite(r.series["tau"][:-1]))
    assert not np.isfinite(r.series["tau"][-1]).any()
    assert "status=diverged: non-finite tau" in read_events(tmp_path / "n.mcap")[-1].message


def test_cli_forced_nan_exits_1(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                capsys: pytest.CaptureFixture[str]) -> None:
    poison_reading(monkeypatch, 0.0, np.inf)
    code = main(["run", "paper", "--out", str(tmp_path), "--name", "n", "--no-plot", "--duration", "0.1"])
    err = capsys.readouterr().err
    assert code == 1
    assert err.strip() == "hfpc: episode diverged: non-finite tau at t = 0.0000 s"
    assert (tmp_path / "n.mcap").exists() and not part_path(tmp_path / "n.mcap").exists()


@pytest.mark.parametrize("kd", ["1e6", "5000"])  # 1e6: the largest kd allowed
def test_cli_divergence_subprocess(tmp_path: Path, kd: str) -> None:
    proc = subprocess.run(
        [*HFPC, "run", "paper", "--kd", kd, "--out", str(tmp_path), "--name", "d", "--no-plot"],
        capture_output=True, text=True, timeout=120, env=ENV,
    )
    assert proc.returncode == 1, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hfpc: episode diverged: torque"), proc.stderr
    assert "Traceback" not in proc.stderr and "WARNING" not in proc.stderr
    assert read_metadata(tmp_path / "d.mcap")["result"]["status"] == "diverged"


# --- SIGKILL and Ctrl-C of a real `hfpc run` ------------------------------------------------


def _start_run(tmp_path: Path, name: str) -> tuple[subprocess.Popen[str], Path]:
    log = tmp_path / f"{name}.mcap"
    proc = subprocess.Popen(
        [*HFPC, "run", "paper", "--duration", "600", "--out", str(tmp_path), "--name", name, "--no-plot"],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=ENV,
    )
    return proc, log


def _wait_for_states(part: Path, n: int, proc: subprocess.Popen[str], timeout: float = 60.0) -> int:
    """Wait until the .part holds at least n readable states; return how many it holds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, "hfpc run ended early"
        if part.exists():
            got = len(read_states(part, recover=True)["t"])
            if got >= n:
                return got
        time.sleep(0.1)
    raise AssertionError(f"no {n} states in {part} after {timeout} s")


def test_sigkill_mid_episode_leaves_readable_part(tmp_path: Path) -> None:
    proc, log = _start_run(tmp_path, "killed")
    part = part_path(log)
    try:
        before = _wait_for_states(part, 2000, proc)
        _wait_for_states(part, before + 1, proc)  # killed while writing on, not at a chunk's end
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
        assert proc.stderr is not None
        proc.stderr.close()
    assert proc.returncode == -signal.SIGKILL and part.exists() and not log.exists()
    st = read_states(part, recover=True)
    n = len(st["t"])
    # a clean prefix, at least what was readable before the kill
    assert n >= before, (n, before)
    np.testing.assert_allclose(st["t"], np.arange(n) * 1e-3, rtol=0, atol=1e-9)  # no gap
    assert np.all(np.isfinite(st["q"])) and np.all(np.isfinite(st["tau"]))
    assert read_metadata(part, recover=True)["scenario"]["duration"] == "600.0"


def test_ctrl_c_stops_cleanly(tmp_path: Path) -> None:
    proc, log = _start_run(tmp_path, "interrupted")
    try:
        _wait_for_states(part_path(log), 1000, proc)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == 130, err
    assert err.strip() == "hfpc: episode interrupted: interrupted by the user (Ctrl-C)"
    assert log.exists() and not part_path(log).exists()
    events = read_events(log)  # a complete file: read through its summary, CRCs checked
    assert events[-1].level == "warning" and "status=interrupted" in events[-1].message
    result = read_metadata(log)["result"]
    assert result["status"] == "interrupted"
    assert int(result["steps"]) == len(read_states(log)["t"]) >= 1000


# --- near-singular H ------------------------------------------------------------------------


@pytest.mark.parametrize("plant", ["mujoco", "ideal"])
def test_stretched_arm_is_damped_and_warned(plant: str, tmp_path: Path) -> None:
    """Measured (3 s): with the exact inverse (singular_sigma = 0) the torque passes 1e5 N m
    at t = 1.61 s; damped, the episode completes with peak |tau| 1165 N m through q2 = 0."""
    exact = run_episode(Scenario(plant=plant, singular_sigma=0.0, disturbance=0.0, **STRETCHED))
    assert exact.metrics.status == "diverged"
    r = run_episode(Scenario(plant=plant, disturbance=0.0, **STRETCHED), log_path=tmp_path / "s.mcap")
    assert r.metrics.status == "completed", r.metrics.reason
    for k in ("q", "qd", "tau", "force"):
        assert np.all(np.isfinite(r.series[k]))
    assert np.min(np.abs(r.series["q"][:, 1])) < 0.05  # really stretched (sigma_min < 0.01)
    assert r.metrics.tau_peak < 2000.0
    warn = [e for e in read_events(tmp_path / "s.mcap") if "near-singular H" in e.message]
    assert len(warn) == 1 and warn[0].level == "warning"  # once per entry: it entered once


def _controller(nominal: TwoLinkArm, **kw: object) -> Controller:
    return Controller(Scenario(**kw), nominal)  # type: ignore[arg-type]


@pytest.mark.parametrize("q2", [0.0, np.pi, 1e-9, -1e-9])
def test_exactly_singular_q_gives_finite_torque(q2: float, nominal: TwoLinkArm) -> None:
    ctrl = _controller(nominal)
    for dq in ((0.0, 0.0), (0.3, -0.5)):
        for F in (0.0, 25.0):
            ctrl.reset()
            cmd = ctrl.command(0.7, np.array([0.4, q2]), np.array(dq), F)
            inside = ctrl.internals()
            dphi, dq_r, ddq_r = (np.asarray(inside[k], dtype=float) for k in ("dphi", "dq_r", "ddq_r"))
            ctrl.advance(cmd, 1e-3)  # dW = -Gamma_W zeta r^T and dphi, over one step
            for a in (cmd["tau"], ctrl.W, dphi, ctrl.state[:4]):
                assert np.all(np.isfinite(a))
            assert cmd["singular"] and cmd["sigma_min"] < 1e-6
            assert cmd["damping"] == pytest.approx(0.02, rel=1e-6)
            assert np.all(np.isfinite(ddq_r)) and np.hypot(*dq_r) < 1e4


def test_damping_off_above_threshold_and_continuous(nominal: TwoLinkArm) -> None:
    ctrl = _controller(nominal)

    def command(c: Controller, q2: float, dq: float) -> np.void:
        return c.command(0.3, np.array([0.3, q2]), np.array([dq, dq]), 5.0)

    regular = command(ctrl, 1.2, 0.0)
    assert not regular["singular"] and regular["damping"] == 0.0
    exact = command(_controller(nominal, singular_sigma=0.0), 1.2, 0.0)
    assert regular["tau"].tobytes() == exact["tau"].tobytes()  # bit-identical above the threshold
    # across the threshold (sigma_min = 0.02 near q2 = 0.1037 rad) tau is continuous
    taus = [command(ctrl, q2, 0.1) for q2 in np.linspace(0.100, 0.108, 81)]
    flags = [bool(c["singular"]) for c in taus]
    assert any(flags) and not all(flags)
    steps = np.abs(np.diff([c["tau"] for c in taus], axis=0)).max(axis=1)
    k = flags.index(False) - 1  # the step that crosses the threshold
    # no jump: the crossing step is like its neighbours (measured 28.6 vs 28.3-28.6 N m)
    assert steps[k] < 1.05 * max(steps[k - 3 : k].max(), steps[k + 1 : k + 4].max())


# --- determinism ----------------------------------------------------------------------------


def _state_payloads(path: Path) -> list[tuple[int, bytes]]:
    topics: dict[int, str] = {}
    out = []
    for rec in iter_records(path):
        name = type(rec).__name__
        if name == "Channel":
            topics[rec.id] = rec.topic
        elif name == "Message" and topics.get(rec.channel_id) == "/hfpc/state":
            out.append((rec.log_time, bytes(rec.data)))
    return out


@pytest.mark.parametrize("plant", ["mujoco", "ideal"])
def test_same_seed_bit_identical(plant: str, tmp_path: Path) -> None:
    s = Scenario(plant=plant, duration=1.0, seed=3, sensor_noise=0.5)
    a = run_episode(s, log_path=tmp_path / "a.mcap")
    b = run_episode(s, log_path=tmp_path / "b.mcap")
    assert a.series.keys() == b.series.keys()
    for k in a.series:
        assert np.array_equal(a.series[k], b.series[k]), k
    pa, pb = _state_payloads(tmp_path / "a.mcap"), _state_payloads(tmp_path / "b.mcap")
    assert len(pa) == 1000 and pa == pb


def test_different_seed() -> None:
    """A new seed draws new RBF centres (and new sensor noise). Under the literal paper
    settings the network is inert (zeta ~ 1e-130, so W^T zeta is far below one ulp of tau):
    the state trace is bit-identical anyway. With a normalised input (input_norm, sigma = 20)
    the network acts, and the trace changes."""
    c0 = paper_law(Scenario(seed=0)).rbf.centres
    c1 = paper_law(Scenario(seed=1)).rbf.centres
    assert not np.array_equal(c0, c1)
    lit = [run_episode(Scenario(plant="ideal", duration=1.0, seed=k)).series for k in (0, 1)]
    assert np.array_equal(lit[0]["q"], lit[1]["q"]) and np.array_equal(lit[0]["tau"], lit[1]["tau"])
    imp = Scenario(name="improved", input_norm=True, sigma=20.0, plant="ideal", duration=1.0)
    runs = [run_episode(Scenario(**{**imp.to_dict(), "seed": k})).series for k in (0, 1)]
    assert not np.array_equal(runs[0]["tau"], runs[1]["tau"])
    assert np.all(np.isfinite(runs[1]["tau"]))
