"""Metrics from hand-made rows around the late window's start, the batch accumulator against
the row-by-row oracle, and every divergence limit."""

from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from helpers import make_rows
from hfpc.sim.episode import DIVERGED_FORCE, DIVERGED_POSITION, DIVERGED_TORQUE, divergence
from hfpc.sim.metrics import CHATTER_BLOCK, LATE_START, Metrics, MetricsAccumulator
from oracle.metrics import MetricsOracle

RELIABILITY = Path(__file__).resolve().parents[1] / "docs" / "reliability.md"


def row(t: float, force: float = 20.0, F_s: float = 20.0, x2: float = 0.1, x_s2: float = 0.1,
        tau: tuple[float, float] = (0.0, 0.0), contact: bool = True, beta: float = 0.0) -> np.ndarray:
    return make_rows(1, t=t, force=force, force_des=F_s, x=(0.61, x2), x_des=(0.61, x_s2), tau=tau,
                     contact=contact, beta_hat=beta, w_norm=2 * beta, zeta_max=3 * beta)


def batch(*rows: np.ndarray) -> np.ndarray:
    return np.concatenate(rows)


def test_late_window_starts_at_2_s() -> None:
    assert LATE_START == 2.0
    # errors of 1 N / 1 mm before 2 s, 3 N / 2 mm from 2 s on (t = 2 s included)
    acc = MetricsAccumulator()
    acc.add(batch(*(row(t, force=21.0, x2=0.101) for t in (1.998, 1.999)),
                  *(row(t, force=17.0, x2=0.098) for t in (2.0, 2.001, 2.002))))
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
    steps = batch(
        row(1.0, force=25.0, F_s=20.0, x2=0.3, x_s2=0.1, tau=(-7.0, 3.0), contact=False, beta=1.0),
        row(2.5, force=19.0, F_s=20.0, x2=0.1, x_s2=0.11, tau=(2.0, -5.0), contact=True, beta=4.0),
        row(3.0, force=16.0, F_s=20.0, x2=0.1, x_s2=0.125, tau=(1.0, 1.0), contact=True, beta=6.0),
    )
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
    acc.add(row(0.5, force=21.0))
    m = acc.result("completed", "short")
    assert m.force_rms == 1.0 and math.isnan(m.force_rms_late) and math.isnan(m.force_max_late)
    assert math.isnan(m.x2_rms_late) and math.isnan(m.x2_max_late)


@pytest.mark.parametrize("limit, make, word", [
    (DIVERGED_TORQUE, lambda v: row(1.0, tau=(0.0, v)), "torque"),
    (DIVERGED_TORQUE, lambda v: row(1.0, tau=(-v, 0.0)), "torque"),
    (DIVERGED_FORCE, lambda v: row(1.0, force=v, F_s=v), "contact force"),
    (DIVERGED_FORCE, lambda v: row(1.0, force=-v, F_s=-v), "contact force"),
    (DIVERGED_POSITION, lambda v: row(1.0, x2=0.1 + v, x_s2=0.1), "x2 error"),
    (DIVERGED_POSITION, lambda v: row(1.0, x2=0.1 - v, x_s2=0.1), "x2 error"),
])  # fmt: skip
def test_each_divergence_limit(limit: float, make, word: str) -> None:  # type: ignore[no-untyped-def]
    assert divergence(make(limit * 0.999)) is None
    found = divergence(batch(row(0.999), make(limit * 1.001), make(limit * 2.0)))
    assert found is not None and found[0] == 1  # the first row beyond the limit
    assert found[1].startswith(word) and "t = 1.0000 s" in found[1]


def test_limits_are_the_ones_the_docs_state() -> None:
    text = RELIABILITY.read_text()
    assert f"|tau_i| > {DIVERGED_TORQUE:.0e} N m".replace("e+0", "e") in text
    assert f"|F| > {DIVERGED_FORCE:.0e} N".replace("e+0", "e") in text
    assert f"|x2 - x2s| > {DIVERGED_POSITION:g} m" in text


def test_non_finite_torque_and_force_diverge() -> None:
    assert divergence(row(1.0, tau=(math.nan, 0.0))) == (0, "non-finite tau at t = 1.0000 s")
    assert divergence(row(1.0, tau=(0.0, math.inf))) == (0, "non-finite tau at t = 1.0000 s")
    found = divergence(row(1.0, force=math.nan))
    assert found is not None and found[1].startswith("contact force nan")
    assert divergence(row(1.0, x2=math.nan)) is None  # a NaN position error is not beyond the limit


def test_late_window_boundary_and_a_single_late_step() -> None:
    """A step a rounding error before 2 s is late (simulation time accumulates dt); one
    1e-9 s before is not; one late step is enough for the late metrics."""
    acc = MetricsAccumulator()
    acc.add(batch(row(2.0 - 1e-9, force=30.0), row(2.0 - 1e-13, force=23.0)))
    m = acc.result("completed", "test")
    assert m.force_rms_late == 3.0 and m.force_max_late == 3.0
    assert m.force_max == 10.0


def test_empty_accumulator_and_small_torques() -> None:
    m = MetricsAccumulator().result("error", "nothing ran")
    assert m.t_end == 0.0 and (m.beta_hat, m.w_norm, m.zeta_max) == (0.0, 0.0, 0.0)
    assert math.isnan(m.x2_max) and math.isnan(m.x2_rms) and m.tau_peak == 0.0
    acc = MetricsAccumulator()
    acc.add(batch(row(0.1, tau=(0.25, -0.5)), row(0.2, tau=(0.1, 0.75))))
    assert acc.result("completed", "t").tau_peak == 0.75  # set by joint 2, below 1 N m


def test_limits_themselves_are_not_divergence() -> None:
    """|tau_i| > limit, |F| > limit and |x2 - x2s| > limit diverge; the limits themselves do not."""
    assert divergence(row(1.0, tau=(DIVERGED_TORQUE, -DIVERGED_TORQUE))) is None
    assert divergence(row(1.0, force=DIVERGED_FORCE, F_s=DIVERGED_FORCE)) is None
    assert divergence(row(1.0, x2=DIVERGED_POSITION, x_s2=0.0)) is None
    assert divergence(make_rows(0)) is None


def test_network_metrics_from_hand_made_steps() -> None:
    """u_rms and nn_share over t >= 10 s (a rounding error before counts), coverage (share
    of steps with an activation > 0.01) and the largest activation, over every step."""
    from hfpc.sim.metrics import ACTIVE_ZETA, LEARNED_START

    assert (LEARNED_START, ACTIVE_ZETA) == (10.0, 0.01)

    acc = MetricsAccumulator()
    acc.add(make_rows(4, t=[9.0, 10.0 - 1e-9, 10.0 - 1e-13, 12.0], force=20.0, force_des=20.0,
                      contact=True, zeta_max=[0.5, 0.01, 0.02, 0.004],
                      unknown_torque=[(50.0, 50.0), (7.0, 7.0), (3.0, 4.0), (0.0, 5.0)],
                      nn_out=[(0.0, 0.0), (0.0, 0.0), (1.0, 2.0), (0.0, 3.0)]))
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



def test_the_first_row_follows_itself() -> None:
    """The episode's first row neither changes its torque nor leaves the wall; a batch's
    first row follows the last row of the batch before."""
    acc = MetricsAccumulator()
    acc.add(row(2.0, tau=(100.0, 0.0), contact=False))
    acc.add(row(2.001, tau=(100.0, 30.0), contact=True))
    acc.add(row(2.002, tau=(100.0, 30.0), contact=False))
    m = acc.result("completed", "test")
    assert m.chatter_late == pytest.approx(30.0 / math.sqrt(3 * 100.0**2 + 2 * 30.0**2), rel=1e-15)
    assert m.contact_losses_late == 1

# --- the batch accumulator against the row-by-row oracle ---------------------------------------


def sim_time(t0: float, dt: float, n: int) -> np.ndarray:
    """n times from t0 [s] as the simulation sums them, dt after dt (rounding errors included)."""
    return np.cumsum(np.r_[t0, np.full(n - 1, dt)])


def random_rows(seed: int, nan: bool) -> np.ndarray:
    """5500 rows from 0 to 11 s, 2 ms apart (at 2 s a chatter block ends a row later than
    w0 + 0.2 s rounded says): random errors, the contact flickering, a torque smooth but for
    its noise and flipping sign every row from 3 s to 4.6 s (the one chattering run), random
    activations around ACTIVE_ZETA; with ``nan``, NaN here and there, and NaN and inf in the
    torque after the chattering run."""
    rng = np.random.default_rng(seed)
    n = 5500
    t = sim_time(0.0, 0.002, n)
    tau = 50.0 * np.c_[np.sin(t), np.cos(t)] + rng.standard_normal((n, 2))
    flips = (t >= 3.0) & (t < 4.6)
    tau[flips] += np.where(np.arange(n)[flips] % 2, 400.0, -400.0)[:, None]
    r = make_rows(n, t=t, force=20.0 + rng.standard_normal(n), force_des=20.0 + rng.standard_normal(n),
                  x=rng.standard_normal((n, 2)), x_des=rng.standard_normal((n, 2)), tau=tau,
                  contact=rng.random(n) > 0.1, beta_hat=rng.random(n), w_norm=rng.random(n),
                  zeta_max=0.02 * rng.random(n), nn_out=rng.standard_normal((n, 2)),
                  unknown_torque=rng.standard_normal((n, 2)))  # fmt: skip
    if nan:
        for name in ("force", "force_des", "x", "zeta_max", "unknown_torque", "nn_out", "w_norm"):
            r[name][rng.integers(0, n, 8)] = np.nan
        r["tau"][rng.integers(2500, n, 2), 0] = [np.nan, np.inf]
    return r


def realistic_rows() -> np.ndarray:
    """15 s of 1 ms rows shaped like an episode: a force settling on 20 N with noise, the tip
    tracking its reference to a fraction of a mm, smooth torques, the tip off the wall for
    a few short spells, a torque oscillating at the sampled loop's limit from 6 s to 7.5 s,
    the network's output approaching the unknown torque, and W^ growing."""
    rng = np.random.default_rng(7)
    n = 15000
    t = sim_time(0.0, 0.001, n)
    tau = np.c_[120.0 + 10.0 * np.sin(t), 40.0 * np.cos(0.5 * t)] + 0.5 * rng.standard_normal((n, 2))
    oscillating = (t >= 6.0) & (t < 7.5)
    tau[oscillating, 0] += 250.0 * np.cos(np.pi * np.arange(n)[oscillating])
    off = ((t > 0.05) & (t < 0.08)) | ((t > 4.0) & (t < 4.01)) | ((t > 11.0) & (t < 11.003))
    force = 20.0 + 5.0 * np.exp(-3.0 * t) * np.sin(20.0 * t) + 0.05 * rng.standard_normal(n)
    x1, x2_des = np.full(n, 0.61), 0.1 + 0.05 * np.sin(0.4 * t)
    u = np.c_[30.0 * np.sin(0.7 * t), 10.0 * np.cos(0.3 * t)]
    return make_rows(n, t=t, force=np.where(off, 0.0, force), force_des=20.0,
                     x=np.c_[x1, x2_des + 1e-4 * np.sin(9 * t)], x_des=np.c_[x1, x2_des], tau=tau,
                     contact=~off, beta_hat=0.1 * t,
                     w_norm=3.0 * (1.0 - np.exp(-t)), zeta_max=np.exp(-((t % 3.0) - 1.5) ** 2),
                     unknown_torque=u, nn_out=u * (1.0 - np.exp(-0.3 * t))[:, None])  # fmt: skip


def feed(acc: MetricsAccumulator, rows: np.ndarray, sizes: list[int]) -> list[tuple[int, float, str]]:
    """Adds the rows in consecutive batches of the sizes (the last one repeated); returns the
    chatter notes with the batch that raised each."""
    notes, i, k = [], 0, 0
    while i < len(rows):
        size = sizes[min(k, len(sizes) - 1)]
        acc.add(rows[i:i + size])
        notes += [(k, float(t), note) for t, note in acc.pop_chatter_notes()]
        i, k = i + size, k + 1
    return notes


def assert_same(new: Metrics, old: Metrics) -> None:
    """Counts and texts equal, every other number to 1e-12 relative (NaN where NaN)."""
    for f in fields(Metrics):
        a, b = getattr(new, f.name), getattr(old, f.name)
        if isinstance(b, float):
            assert a == pytest.approx(b, rel=1e-12, abs=0.0, nan_ok=True), f.name
        else:
            assert (type(a), a) == (type(b), b), f.name


BATCHES = {"1": [1], "7": [7], "200": [200], "whole": [20000],
           "uneven": [1, 3, 199, 200, 201, 1, 997, 2, 5000, 13]}  # fmt: skip


@pytest.mark.parametrize("sizes", BATCHES.values(), ids=BATCHES.keys())
@pytest.mark.parametrize("seed, nan", [(0, False), (1, True), (2, True)])
def test_batches_give_the_oracles_metrics(seed: int, nan: bool, sizes: list[int]) -> None:
    rows = random_rows(seed, nan)
    new, old = MetricsAccumulator(), MetricsOracle()
    notes = feed(new, rows, sizes)
    assert notes == feed(old, rows, sizes)
    assert_same(new.result("completed", "test"), old.result("completed", "test"))
    assert len(notes) == 1


@pytest.mark.parametrize("sizes", [[7], [200], [20000]], ids=["7", "200", "whole"])
def test_an_episodes_rows_give_the_oracles_metrics(sizes: list[int]) -> None:
    rows = realistic_rows()
    new, old = MetricsAccumulator(), MetricsOracle()
    notes = feed(new, rows, sizes)
    assert notes == feed(old, rows, sizes) and len(notes) == 1
    m = new.result("completed", "test")
    assert_same(m, old.result("completed", "test"))
    assert m.contact_losses_late == 2 and 0.0 < m.nn_share < 1.0 and m.chatter_late > 0.1


def test_a_block_ends_where_t_minus_its_start_reaches_its_length() -> None:
    """Here w0 + 0.2 s rounds above the row with t - w0 >= 0.2 s (on the random rows' grid,
    at 2 s, below the row before it): the block ends at that row, as the oracle's did."""
    w0, t1 = 9.31322616248842e-10, 0.2000000009313226
    assert t1 - w0 >= CHATTER_BLOCK and t1 < w0 + CHATTER_BLOCK
    t = np.r_[w0, sim_time(t1, 0.001, 1300)]
    rows = make_rows(len(t), t=t, tau=np.c_[np.where(np.arange(len(t)) % 2, 50.0, -50.0), np.zeros(len(t))])
    notes = feed(MetricsAccumulator(), rows, [300])
    assert notes == feed(MetricsOracle(), rows, [300]) and len(notes) == 1
