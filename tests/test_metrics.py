"""Metrics from hand-made steps around the late window's start, and every divergence limit."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from helpers import make_command
from hfpc.sim.episode import DIVERGED_FORCE, DIVERGED_POSITION, DIVERGED_TORQUE, divergence
from hfpc.sim.metrics import LATE_START, MetricsAccumulator
from hfpc.sim.step import Step

RELIABILITY = Path(__file__).resolve().parents[1] / "docs" / "reliability.md"


def step(t: float, force: float = 20.0, F_s: float = 20.0, x2: float = 0.1, x_s2: float = 0.1,
         tau: tuple[float, float] = (0.0, 0.0), contact: bool = True, beta: float = 0.0) -> Step:
    cmd = make_command(F_s=F_s, x_s2=x_s2, beta_hat=beta, w_norm=2 * beta, zeta_max=3 * beta)
    return Step(t, 0.0, 0.0, 0.0, 0.0, 0.61, x2, force, force, contact, tau[0], tau[1], cmd)


def test_late_window_starts_at_2_s() -> None:
    assert LATE_START == 2.0
    # errors of 1 N / 1 mm before 2 s, 3 N / 2 mm from 2 s on (t = 2 s included)
    steps = [step(t, force=21.0, x2=0.101) for t in (1.998, 1.999)]
    steps += [step(t, force=17.0, x2=0.098) for t in (2.0, 2.001, 2.002)]
    acc = MetricsAccumulator()
    acc.add(steps)
    m = acc.result("completed", "test")
    assert m.steps == 5 and m.t_end == 2.002
    assert m.force_rms_late == pytest.approx(3.0, abs=1e-12)
    assert m.force_max_late == pytest.approx(3.0, abs=1e-12)
    assert m.x2_rms_late == pytest.approx(0.002, abs=1e-12)
    assert m.x2_max_late == pytest.approx(0.002, abs=1e-12)
    assert m.force_rms == pytest.approx(math.sqrt((2 * 1 + 3 * 9) / 5), abs=1e-12)
    assert m.force_max == pytest.approx(3.0, abs=1e-12)
    assert m.x2_rms == pytest.approx(math.sqrt((2 * 1e-6 + 3 * 4e-6) / 5), abs=1e-12)
    assert m.x2_max == pytest.approx(0.002, abs=1e-12)


def test_each_field_reads_its_own_quantity() -> None:
    """Different numbers in every input, so a field reading the wrong one is caught."""
    steps = [
        step(1.0, force=25.0, F_s=20.0, x2=0.3, x_s2=0.1, tau=(-7.0, 3.0), contact=False, beta=1.0),
        step(2.5, force=19.0, F_s=20.0, x2=0.1, x_s2=0.11, tau=(2.0, -5.0), contact=True, beta=4.0),
        step(3.0, force=16.0, F_s=20.0, x2=0.1, x_s2=0.125, tau=(1.0, 1.0), contact=True, beta=6.0),
    ]
    acc = MetricsAccumulator()
    acc.add(steps[:1])
    acc.add(steps[1:])  # batches add up like one
    m = acc.result("diverged", "why")
    assert (m.status, m.reason) == ("diverged", "why")
    assert m.force_max == 5.0 and m.force_max_late == 4.0
    assert m.x2_max == pytest.approx(0.2) and m.x2_max_late == pytest.approx(0.025)
    assert m.force_rms_late == pytest.approx(math.sqrt((1 + 16) / 2))
    assert m.x2_rms_late == pytest.approx(math.sqrt((0.01**2 + 0.025**2) / 2))
    assert m.contact_fraction == pytest.approx(2 / 3)
    assert m.tau_peak == 7.0
    assert (m.beta_hat, m.w_norm, m.zeta_max) == (6.0, 12.0, 18.0)  # the last step's


def test_no_steps_and_no_late_window_give_nan() -> None:
    m = MetricsAccumulator().result("error", "nothing ran")
    assert m.steps == 0 and math.isnan(m.force_rms) and math.isnan(m.force_max)
    assert m.contact_fraction == 0.0
    acc = MetricsAccumulator()
    acc.add([step(0.5, force=21.0)])
    m = acc.result("completed", "short")
    assert m.force_rms == 1.0 and math.isnan(m.force_rms_late) and math.isnan(m.force_max_late)
    assert math.isnan(m.x2_rms_late) and math.isnan(m.x2_max_late)


@pytest.mark.parametrize("limit, make, word", [
    (DIVERGED_TORQUE, lambda v: step(1.0, tau=(0.0, v)), "torque"),
    (DIVERGED_TORQUE, lambda v: step(1.0, tau=(-v, 0.0)), "torque"),
    (DIVERGED_FORCE, lambda v: step(1.0, force=v, F_s=v), "contact force"),
    (DIVERGED_FORCE, lambda v: step(1.0, force=-v, F_s=-v), "contact force"),
    (DIVERGED_POSITION, lambda v: step(1.0, x2=0.1 + v, x_s2=0.1), "x2 error"),
    (DIVERGED_POSITION, lambda v: step(1.0, x2=0.1 - v, x_s2=0.1), "x2 error"),
])  # fmt: skip
def test_each_divergence_limit(limit: float, make, word: str) -> None:  # type: ignore[no-untyped-def]
    assert divergence(make(limit * 0.999)) is None
    why = divergence(make(limit * 1.001))
    assert why is not None and why.startswith(word) and "t = 1.0000 s" in why


def test_limits_are_the_ones_the_docs_state() -> None:
    text = RELIABILITY.read_text()
    assert f"|tau_i| > {DIVERGED_TORQUE:.0e} N m".replace("e+0", "e") in text
    assert f"|F| > {DIVERGED_FORCE:.0e} N".replace("e+0", "e") in text
    assert f"|x2 - x2s| > {DIVERGED_POSITION:g} m" in text


def test_non_finite_torque_and_force_diverge() -> None:
    assert divergence(step(1.0, tau=(math.nan, 0.0))) == "non-finite tau at t = 1.0000 s"
    assert divergence(step(1.0, tau=(0.0, math.inf))) == "non-finite tau at t = 1.0000 s"
    why = divergence(step(1.0, force=math.nan))
    assert why is not None and why.startswith("contact force nan")


def test_late_window_boundary_and_a_single_late_step() -> None:
    """A step a rounding error before 2 s is late (simulation time accumulates dt); one
    1e-9 s before is not; one late step is enough for the late metrics."""
    acc = MetricsAccumulator()
    acc.add([step(2.0 - 1e-9, force=30.0), step(2.0 - 1e-13, force=23.0)])
    m = acc.result("completed", "test")
    assert m.force_rms_late == 3.0 and m.force_max_late == 3.0
    assert m.force_max == 10.0


def test_empty_accumulator_and_small_torques() -> None:
    m = MetricsAccumulator().result("error", "nothing ran")
    assert m.t_end == 0.0 and (m.beta_hat, m.w_norm, m.zeta_max) == (0.0, 0.0, 0.0)
    assert math.isnan(m.x2_max) and math.isnan(m.x2_rms) and m.tau_peak == 0.0
    acc = MetricsAccumulator()
    acc.add([step(0.1, tau=(0.25, -0.5)), step(0.2, tau=(0.1, 0.75))])
    assert acc.result("completed", "t").tau_peak == 0.75  # set by joint 2, below 1 N m


def test_limits_themselves_are_not_divergence() -> None:
    """|tau_i| > limit, |F| > limit and |x2 - x2s| > limit diverge; the limits themselves do not."""
    assert divergence(step(1.0, tau=(DIVERGED_TORQUE, -DIVERGED_TORQUE))) is None
    assert divergence(step(1.0, force=DIVERGED_FORCE, F_s=DIVERGED_FORCE)) is None
    assert divergence(step(1.0, x2=DIVERGED_POSITION, x_s2=0.0)) is None


def test_network_metrics_from_hand_made_steps() -> None:
    """u_rms and nn_share over t >= 10 s (a rounding error before counts), coverage (share
    of steps with an activation > 0.01) and the largest activation, over every step."""
    from hfpc.sim.metrics import ACTIVE_ZETA, LEARNED_START

    assert (LEARNED_START, ACTIVE_ZETA) == (10.0, 0.01)

    def s(t: float, u: tuple[float, float], nn: tuple[float, float], z: float) -> Step:
        cmd = make_command(F_s=20.0, nn_out1=nn[0], nn_out2=nn[1], zeta_max=z)
        return Step(t, 0.0, 0.0, 0.0, 0.0, 0.61, 0.0, 20.0, 20.0, True, 0.0, 0.0, cmd, *u)

    acc = MetricsAccumulator()
    acc.add([s(9.0, (50.0, 50.0), (0.0, 0.0), 0.5), s(10.0 - 1e-9, (7.0, 7.0), (0.0, 0.0), 0.01),
             s(10.0 - 1e-13, (3.0, 4.0), (1.0, 2.0), 0.02), s(12.0, (0.0, 5.0), (0.0, 3.0), 0.004)])
    m = acc.result("completed", "test")
    su = 3.0**2 + 4.0**2 + 0.0 + 5.0**2
    sdu = (1.0 - 3.0) ** 2 + (2.0 - 4.0) ** 2 + 0.0 + (3.0 - 5.0) ** 2
    assert m.u_rms == pytest.approx(math.sqrt(su / 2))
    assert m.nn_share == pytest.approx(1.0 - math.sqrt(sdu / su))
    assert m.coverage == 2 / 4  # 0.5 and 0.02 are above 0.01; 0.01 itself is not
    assert m.zeta_peak == 0.5
    empty = MetricsAccumulator().result("error", "none")
    assert math.isnan(empty.u_rms) and math.isnan(empty.nn_share) and empty.coverage == 0.0
    assert empty.zeta_peak == 0.0
