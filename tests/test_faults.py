"""Injected faults (hfpc.sim.faults) on both plants: finite traces and a visible effect.

Each episode is the paper preset, 2.5 s, with the fault's window at [1, 2) s. The
fault-free runs are the comparison (module fixture, one per plant).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hfpc.errors import ConfigError
from hfpc.log.reader import read_events
from hfpc.scenario import Scenario
from hfpc.sim.build import make_sim
from hfpc.sim.episode import EpisodeResult, run_episode
from hfpc.sim.faults import DROPOUT_READING, fault_events
from hfpc.sim.record import COLUMN, empty
from hfpc.sim.stepper import P_FAULTS, clip, sense, wall_state

PLANTS = ["mujoco", "ideal"]
T = 2.5


def _run(plant: str, tmp: Path | None = None, **kw: object) -> EpisodeResult:
    s = Scenario(plant=plant, duration=T, **kw)  # type: ignore[arg-type]
    r = run_episode(s, log_path=None if tmp is None else tmp / "f.mcap")
    assert r.metrics.status == "completed", r.metrics.reason
    for k in ("q", "qd", "tau", "force", "measured", "x"):
        assert np.all(np.isfinite(r.series[k])), k
    return r


@pytest.fixture(scope="module")
def clean() -> dict[str, EpisodeResult]:
    return {p: _run(p) for p in PLANTS}


def _win(r: EpisodeResult, a: float = 1.0, b: float = 2.0) -> np.ndarray:
    t = r.series["t"]
    return (t >= a - 1e-9) & (t < b - 1e-9)


@pytest.mark.parametrize("plant", PLANTS)
def test_dropout_reads_zero(plant: str, clean: dict[str, EpisodeResult], tmp_path: Path) -> None:
    r = _run(plant, tmp_path, dropout_start=1.0, dropout_end=2.0)
    w = _win(r)
    assert np.all(r.series["measured"][w] == DROPOUT_READING)
    assert np.any(r.series["measured"][~w] > 1.0)  # the sensor works outside the window
    # blind to the wall, the controller pushes harder: measured mean 40 N vs 5 N clean
    assert r.series["force"][w].mean() > 3 * clean[plant].series["force"][w].mean()
    notes = [e.message for e in read_events(tmp_path / "f.mcap") if e.message.startswith("fault:")]
    assert notes == ["fault: force sensor dropout begins (reads 0 N)", "fault: force sensor dropout ends"]


@pytest.mark.parametrize("plant", PLANTS)
def test_force_spikes(plant: str, clean: dict[str, EpisodeResult]) -> None:
    r = _run(plant, spike_amplitude=200.0, spike_period=0.5)
    extra = r.series["measured"] - r.series["force"]
    spikes = np.flatnonzero(extra > 100.0)
    # one step each at t = 0.5, 1.0, 1.5, 2.0 s (MuJoCo reads the force one step late,
    # so there the difference is the spike plus one step's force change)
    np.testing.assert_allclose(r.series["t"][spikes], [0.5, 1.0, 1.5, 2.0], atol=1e-9)
    assert r.metrics.tau_peak > clean[plant].metrics.tau_peak


@pytest.mark.parametrize("plant", PLANTS)
def test_contact_loss(plant: str, clean: dict[str, EpisodeResult]) -> None:
    """The wall retracts 5 cm in [1, 2) s: measured contact 0 % there (clean: 50 %); the
    tip passes where the wall face was (x1e = 0.61 m) with zero force, then finds it again."""
    r = _run(plant, retract_distance=0.05, retract_start=1.0, retract_end=2.0)
    w = _win(r)
    assert r.series["contact"][w].mean() == 0.0 < clean[plant].series["contact"][w].mean()
    assert np.all(r.series["force"][w] == 0.0)
    assert r.series["x"][w, 0].max() > 0.61 + 0.02
    assert r.series["contact"][_win(r, 2.0, T)].mean() > 0.05  # back on the wall (measured 10 %)


@pytest.mark.parametrize("plant", PLANTS)
def test_scene_draws_the_retracted_wall(plant: str, tmp_path: Path) -> None:
    """/scene shows the wall where it is: 5 cm back in [1, 2) s, in place before and after,
    with the series recorded and without (record=False) alike."""
    from hfpc.log.reader import iter_decoded

    s = Scenario(plant=plant, duration=T, retract_distance=0.05, retract_start=1.0, retract_end=2.0)
    for record in (True, False):
        path = tmp_path / f"scene-{record}.mcap"
        assert run_episode(s, log_path=path, record=record).metrics.status == "completed"
        faces = {}
        for _ch, msg, m in iter_decoded(path, ["/scene"]):
            (wall,) = [e for e in m.entities if e.id == "wall"]
            cube = wall.cubes[0]
            faces[msg.log_time] = cube.pose.position.x - 0.5 * cube.size.x
        # the wall moves at the steps the /events notes name (their t: the step's start time)
        moves = [e.t for e in read_events(path) if e.message.startswith("fault: wall")]
        assert len(moves) == 2 and moves[0] == pytest.approx(1.0) and moves[1] == pytest.approx(2.0, abs=2e-3)
        t = np.array(sorted(faces)) / 1e9
        face = np.array([faces[k] for k in sorted(faces)])
        inside = (t >= moves[0]) & (t < moves[1])
        assert 49 <= inside.sum() <= 51 and (~inside).sum() > 60  # 50 Hz, 1 s of 2.5
        np.testing.assert_allclose(face[inside], 0.61 + 0.05, atol=1e-12)
        np.testing.assert_allclose(face[~inside], 0.61, atol=1e-12)


@pytest.mark.parametrize("plant", PLANTS)
def test_torque_saturation(plant: str, clean: dict[str, EpisodeResult]) -> None:
    r = _run(plant, tau_limit=300.0)
    assert np.abs(r.series["tau"]).max() == 300.0 < clean[plant].metrics.tau_peak
    assert r.metrics.tau_peak == 300.0


@pytest.mark.parametrize("plant", PLANTS)
def test_stiffness_step(plant: str) -> None:
    """kappa 1e4 -> 3e4 N/m at t = 1 s: the same push gives 3x the force per metre."""
    r = _run(plant, stiffness_step=3e4, stiffness_step_time=1.0)
    s = r.series
    pen = s["x"][:, 0] - 0.61
    on = s["force"] > 1.0
    before, after = on & (s["t"] < 1.0), on & (s["t"] >= 1.01)
    k_before = np.median(s["force"][before] / pen[before])
    k_after = np.median(s["force"][after] / pen[after])
    assert k_before == pytest.approx(1e4, rel=0.02)
    assert k_after == pytest.approx(3e4, rel=0.02)


def test_fault_fields_validated_by_scenario() -> None:
    """The fault fields are Scenario fields: their checks are Scenario's, one line each."""
    for kw, msg in (
        (dict(dropout_start=2.0, dropout_end=1.0), "dropout_end must be >= dropout_start"),
        (dict(retract_start=2.0, retract_end=1.0), "retract_end must be >= retract_start"),
        (dict(retract_distance=-0.1), "retract_distance must be a finite number >= 0"),
        (dict(tau_limit=float("nan")), "tau_limit must be a finite number"),
        (dict(spike_amplitude=5.0), "spike_period must be >= dt"),
        (dict(spike_amplitude=5.0, spike_period=1e-4), "spike_period must be >= dt"),
        (dict(spike_amplitude=float("inf"), spike_period=1.0), "spike_amplitude must be a finite number"),
    ):
        with pytest.raises(ConfigError, match=msg) as info:
            Scenario(**kw)  # type: ignore[arg-type]
        assert "\n" not in str(info.value)
        with pytest.raises(ConfigError, match=msg):  # the same through overrides (CLI, TOML, sweep)
            Scenario().with_overrides(kw)
    with pytest.raises(ConfigError, match="stiffness_step must be <="):
        Scenario(stiffness_step=1e7, stiffness_step_time=1.0)
    assert not Scenario().faults_on
    # the compiled step's fault functions on a default scenario's plant blocks: all pass-through
    blob = make_sim(Scenario()).blob
    P, PS = blob["P"], blob["PS"].copy()
    assert P[P_FAULTS] == 0.0  # the step's fault switch is off
    for t in (0.0, 1.0, 7.5):
        assert sense(P, PS, t, 3.0, 0.0) == (3.0, 0)
        assert wall_state(P, t) == (0.0, 0.0, 0)
    np.testing.assert_array_equal(PS, blob["PS"])  # no spike scheduled
    row = empty(1)[0]
    tau = slice(COLUMN["tau"], COLUMN["tau"] + 2)
    row[tau] = (1e6, -1e6)
    clip(P, row, 2)
    assert tuple(row[tau]) == (1e6, -1e6)
    assert fault_events(np.arange(5) * 1e-3, np.zeros(5), 0) == ([], [], 0)
