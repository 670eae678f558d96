"""The tracking verdict from hand-made metrics, around each of its thresholds, and where it
shows: the run's table, stderr, /events, the log's result record, a sweep's table."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from helpers import make_rows
from hfpc.cli import main
from hfpc.log.reader import read_events, read_metadata
from hfpc.scenario import Scenario
from hfpc.sim.episode import run_episode
from hfpc.sim.metrics import CHATTER_SHARE, Metrics, MetricsAccumulator
from hfpc.sim.verdict import SHARE_MIN_U, judge

PAPER = Scenario()
GOOD = replace(
    MetricsAccumulator().result("completed", "reached t = 15 s"),
    steps=15000, t_end=14.999, force_rms_late=0.02, force_ref_late=20.0, contact_losses_late=0,
    u_rms=80.0, nn_share=0.99, chatter_late=0.001, w_norm_late_start=30.0, w_norm=20.0,
)  # fmt: skip
"""A good episode's metrics: every check far inside its limit."""


def level(m: Metrics, s: Scenario = PAPER) -> str:
    return judge(m, s).level


def test_a_good_episode_is_ok_and_says_its_force_error() -> None:
    v = judge(GOOD, PAPER)
    assert v.level == "ok" and not v.poor
    assert v.reason == "late force RMS 0.02 N is 0.1 % of the mean force 20 N"


@pytest.mark.parametrize(("share", "want"), [(0.0499, "ok"), (0.0501, "degraded"), (0.2499, "degraded"),
                                             (0.2501, "failed")])
def test_force_error_against_the_mean_force(share: float, want: str) -> None:
    assert level(replace(GOOD, force_rms_late=20.0 * share)) == want


def test_the_force_thresholds_are_the_scenarios() -> None:
    m = replace(GOOD, force_rms_late=2.0)  # 10 %
    assert level(m) == "degraded"
    assert level(m, Scenario(verdict_force_degraded=0.11)) == "ok"
    assert level(m, Scenario(verdict_force_degraded=0.01, verdict_force_failed=0.09)) == "failed"


def test_the_literal_paper_run_is_failed_in_words() -> None:
    m = replace(GOOD, force_rms_late=10.34, force_ref_late=19.74, contact_losses_late=1, nn_share=0.0)
    v = judge(m, PAPER)
    assert v.level == "failed"
    assert v.reasons == ("late force RMS 10.3 N is 52.4 % of the mean force 19.7 N",
                         "tip left the wall 1 time after t = 2 s", "the network cancels only 0 % of u")


@pytest.mark.parametrize(("losses", "want"), [(0, "ok"), (1, "degraded"), (9, "degraded"), (10, "failed")])
def test_contact_losses_after_the_approach(losses: int, want: str) -> None:
    v = judge(replace(GOOD, contact_losses_late=losses), PAPER)
    assert v.level == want
    assert (f"tip left the wall {losses} time" in v.reason) == (losses > 0)


@pytest.mark.parametrize(("share", "want"), [(0.51, "ok"), (0.49, "degraded"), (0.0, "degraded"),
                                             (-0.01, "failed")])
def test_the_share_of_u_the_network_cancels(share: float, want: str) -> None:
    v = judge(replace(GOOD, nn_share=share), PAPER)
    assert v.level == want
    if share < 0:
        assert "the network adds error: -1 % of u" in v.reason


def test_the_share_is_not_judged_without_a_network_or_without_much_u() -> None:
    bad = replace(GOOD, nn_share=-3.0)
    for controller in ("model", "model+bound", "raibert-craig"):
        assert level(bad, Scenario(controller=controller)) == "ok"
    assert level(replace(bad, u_rms=SHARE_MIN_U * 0.99)) == "ok"
    assert level(replace(bad, u_rms=SHARE_MIN_U)) == "failed"
    assert level(replace(GOOD, nn_share=math.nan)) == "ok"


@pytest.mark.parametrize(("chatter", "want"), [(0.29, "ok"), (0.31, "degraded"), (0.99, "degraded"),
                                               (1.01, "failed")])
def test_torque_chatter(chatter: float, want: str) -> None:
    v = judge(replace(GOOD, chatter_late=chatter, tau_peak=4253.0), PAPER)
    assert v.level == want
    if want != "ok":
        assert f"torque chatters: its step-to-step change is {100 * chatter:.3g} % of its RMS" in v.reason
        assert "(peak 4253 N m)" in v.reason


@pytest.mark.parametrize(("w_end", "want"), [(89.0, "ok"), (90.1, "degraded")])
def test_growth_of_the_weights(w_end: float, want: str) -> None:
    v = judge(replace(GOOD, w_norm_late_start=30.0, w_norm=w_end), PAPER)
    assert v.level == want
    if want == "degraded":
        assert "|W^| grew from 30 to 90.1 after t = 2 s" in v.reason
    assert level(replace(GOOD, w_norm_late_start=0.0, w_norm=1.0)) == "ok"  # an inert network


def test_the_worst_check_wins_and_every_poor_one_is_named() -> None:
    v = judge(replace(GOOD, force_rms_late=2.0, contact_losses_late=12, chatter_late=0.5), PAPER)
    assert v.level == "failed"
    assert len(v.reasons) == 3 and v.line().startswith("tracking failed: late force RMS 2 N is 10 %")


def test_diverged_error_and_short_episodes() -> None:
    for status in ("diverged", "error"):
        v = judge(replace(GOOD, status=status, reason="torque 2e5 N m"), PAPER)
        assert (v.level, v.reason) == ("failed", f"the episode {status}: torque 2e5 N m")
    short = replace(MetricsAccumulator().result("completed", "reached t = 1 s"), steps=1000, t_end=0.999)
    v = judge(short, PAPER)
    assert v.level == "unjudged" and "before the late window (t >= 2 s)" in v.reason
    assert level(replace(GOOD, status="interrupted")) == "ok"  # judged on what ran


def test_verdict_thresholds_must_be_ordered() -> None:
    from hfpc.errors import ConfigError

    with pytest.raises(ConfigError, match="verdict_force_failed must be >= verdict_force_degraded = 0.3"):
        Scenario(verdict_force_degraded=0.3)
    with pytest.raises(ConfigError, match="verdict_losses_failed must be >= verdict_losses_degraded = 20"):
        Scenario(verdict_losses_degraded=20)


# --- the metrics it reads, from hand-made steps ---------------------------------------------


def _step(t: float, tau: tuple[float, float], contact: bool = True, F_s: float = 20.0,
          w: float = 0.0) -> np.ndarray:
    return make_rows(1, t=t, x=(0.61, 0.0), force=F_s, force_des=F_s, contact=contact, tau=tau, w_norm=w)


def test_late_contact_losses_chatter_mean_force_and_weights() -> None:
    acc = MetricsAccumulator()
    dt = 0.001
    early = [_step(k * dt, (100.0, 0.0), contact=k % 2 == 0) for k in range(1990, 2000)]  # before 2 s
    # late: off the wall at steps 2, 5; torque alternating 100 +- 10 on joint 1
    late = [_step(2.0 + k * dt, (100.0 + (10.0 if k % 2 else -10.0), 0.0), contact=k not in (2, 5),
                  F_s=10.0 + k, w=5.0 + k) for k in range(8)]  # fmt: skip
    acc.add(np.concatenate(early))
    acc.add(np.concatenate(late[:3]))  # the batches' seam keeps the previous step
    acc.add(np.concatenate(late[3:]))
    m = acc.result("completed", "test")
    assert m.contact_losses_late == 2
    assert m.force_ref_late == pytest.approx(sum(10.0 + k for k in range(8)) / 8)
    assert m.w_norm_late_start == 5.0 and m.w_norm == 12.0
    # step changes: the first late step against the last early one (100 -> 90: 10), then 20 each
    taus = [100.0 + (10.0 if k % 2 else -10.0) for k in range(8)]
    want = math.sqrt((10.0**2 + 7 * 20.0**2) / sum(tau**2 for tau in taus))
    assert m.chatter_late == pytest.approx(want, rel=1e-12)


def test_a_second_of_chatter_is_noted_once() -> None:
    dt = 0.001
    acc = MetricsAccumulator()
    # a smooth torque for a second: nothing
    acc.add(np.concatenate([_step(k * dt, (100.0 + 0.01 * k, 0.0)) for k in range(1001)]))
    assert acc.pop_chatter_notes() == []
    # a torque flipping sign each step: its step change is twice its RMS; 0.9 s is not enough
    acc.add(np.concatenate([_step(1.001 + k * dt, (500.0 if k % 2 else -500.0, 0.0)) for k in range(900)]))
    assert acc.chatter_notes == []
    acc.add(np.concatenate([_step(1.901 + k * dt, (500.0 if k % 2 else -500.0, 0.0)) for k in range(1000)]))
    notes = acc.pop_chatter_notes()
    assert len(notes) == 1 and 2.0 <= notes[0][0] < 2.21
    assert notes[0][1].startswith("torque chatter: from t = 1.00")
    share = f"{100 * CHATTER_SHARE:g}"
    want = f"at least {share} % of its RMS in every 0.2 s (200 % in the last, RMS |tau| 500 N m"
    assert want in notes[0][1]
    # after a smooth spell, a new run of chatter is not noted again
    acc.add(np.concatenate([_step(2.901 + k * dt, (100.0, 0.0)) for k in range(500)]))
    acc.add(np.concatenate([_step(3.401 + k * dt, (500.0 if k % 2 else -500.0, 0.0)) for k in range(1300)]))
    assert acc.pop_chatter_notes() == []


def test_isolated_jumps_are_not_chatter() -> None:
    """A jump of the torque every 0.5 s (a force spike) makes single blocks chatter."""
    dt = 0.001
    acc = MetricsAccumulator()
    acc.add(np.concatenate([_step(k * dt, (100.0 + (5000.0 if k % 500 == 0 else 0.0), 0.0))
                            for k in range(5000)]))
    assert acc.chatter_notes == []


def test_chatter_needs_the_change_as_large_as_the_torque() -> None:
    dt = 0.001
    acc = MetricsAccumulator()
    # 0.9 x its RMS: a step change of 2 a on a torque of RMS sqrt(c^2 + a^2)
    a = 100.0
    c = math.sqrt((2 * a / 0.9) ** 2 - a * a)
    acc.add(np.concatenate([_step(k * dt, (c + (a if k % 2 else -a), 0.0)) for k in range(3000)]))
    assert acc.chatter_notes == []


# --- where it shows ---------------------------------------------------------------------------

SHORT = Scenario(plant="ideal", duration=2.5)
"""The literal paper for 2.5 s on the ideal plant: its force error is most of the force."""


def test_the_episode_result_the_events_and_the_log_record_carry_it(tmp_path: Path) -> None:
    result = run_episode(SHORT, log_path=tmp_path / "a.mcap", record=False)
    assert result.metrics.status == "completed"
    assert result.verdict.level == "failed"
    meta = read_metadata(tmp_path / "a.mcap")["result"]
    assert meta["tracking"] == "failed" and meta["tracking_reason"] == result.verdict.reason
    events = read_events(tmp_path / "a.mcap")
    lines = [e for e in events if e.message.startswith("tracking failed: late force RMS")]
    assert len(lines) == 1 and lines[0].level.lower() == "error"


def test_hfpc_run_prints_it_warns_and_strict_sets_the_exit_code(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    args = ["run", "paper", "--plant", "ideal", "--duration", "2.5", "--no-plot", "--out", str(tmp_path)]
    assert main([*args, "--name", "a"]) == 0
    out, err = capsys.readouterr()
    assert "tracking                        failed (late force RMS" in out
    assert err.strip().startswith("hfpc: warning: tracking failed: late force RMS")
    assert main([*args, "--name", "b", "--strict"]) == 1
    assert "hfpc: --strict failed: tracking failed, exit 1" in capsys.readouterr().err
    ok = ["run", "learning", "--plant", "ideal", "--duration", "2.5", "--no-plot", "--out", str(tmp_path)]
    assert main([*ok, "--name", "c", "--strict", "degraded"]) == 0
    out, err = capsys.readouterr()
    assert "tracking                        ok (late force RMS" in out and "tracking" not in err


def test_a_sweep_has_the_column_and_the_count(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = ["sweep", "--preset", "paper,learning", "--set", "plant=ideal", "--duration", "2.5", "--serial",
            "--quiet", "--out", str(tmp_path / "s")]
    assert main(args) == 0
    out, err = capsys.readouterr()
    assert "0 did not complete; 1 of 2 tracked poorly (0 degraded, 1 failed" in out
    assert "hfpc sweep: warning: 1 of 2 episodes tracked poorly" in err
    header = (tmp_path / "s" / "results.csv").read_text().splitlines()[0].split(",")
    assert header[:3] == ["preset", "controller", "tracking"] and header[-1] == "tracking_reason"
    assert main([*args[:-1], str(tmp_path / "t"), "--strict"]) == 1
