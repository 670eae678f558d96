"""The metrics table ``hfpc run`` prints (labels, units, number formats, the rows that say
there is no window instead of nan), and the accumulator at the edges of its windows."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from helpers import make_rows
from hfpc.sim.metrics import LATE_START, LEARNED_START, Metrics, MetricsAccumulator

FULL = Metrics(
    status="diverged", reason="torque 1.2e+05 N m beyond 100000 N m at t = 12.3450 s", steps=12345,
    t_end=12.3444, force_rms=1.234567, force_max=98.76543, force_rms_late=0.0123456, force_max_late=7.654321,
    x2_rms=0.000123456, x2_max=0.0456789, x2_rms_late=2.34567e-5, x2_max_late=0.00345678,
    contact_fraction=0.87654, tau_peak=921.987, beta_hat=12.3456, w_norm=0.00234567, zeta_max=1.23456e-130,
    u_rms=45.6789, nn_share=0.41234, coverage=0.25, zeta_peak=0.0345678,
)  # fmt: skip
"""An episode past 10 s: every row has its numbers, each field a different one."""


def test_table_of_a_long_episode() -> None:
    assert FULL.table().split("\n") == [
        "status                          diverged (torque 1.2e+05 N m beyond 100000 N m at t = 12.3450 s)",
        "steps / end time                12345 / 12.344 s",
        "force error RMS / max           1.235 / 98.77 N",
        "force error RMS / max, t>=2 s   0.01235 / 7.654 N",
        "x2 error RMS / max              0.0001235 / 0.04568 m",
        "x2 error RMS / max, t>=2 s      2.346e-05 / 0.003457 m",
        "time in contact                 87.7 %",
        "peak |tau|                      922 N m",
        "final beta_hat, |W|, max zeta   12.35 N m, 0.002346, 1.23e-130",
        "RBF coverage (max zeta > 0.01)  25.0 % of steps (largest activation 0.0346)",
        "network cancels of u, t>=10 s   41.2 % (RMS |u| = 45.68 N m)",
    ]


def test_table_of_a_short_episode_says_which_windows_it_lacks() -> None:
    """Before 2 s there is no late window, before 10 s no learning window: the rows say so
    with the end time instead of printing nan."""
    short = replace(FULL, status="completed", reason="reached t = 1.5 s", steps=1500, t_end=1.4994,
                    force_rms_late=math.nan, force_max_late=math.nan, x2_rms_late=math.nan,
                    x2_max_late=math.nan, u_rms=math.nan, nn_share=math.nan)
    assert short.table().split("\n") == [
        "status                          completed (reached t = 1.5 s)",
        "steps / end time                1500 / 1.499 s",
        "force error RMS / max           1.235 / 98.77 N",
        "force error RMS / max, t>=2 s   no late window (the episode ended at t = 1.499 s < 2 s)",
        "x2 error RMS / max              0.0001235 / 0.04568 m",
        "x2 error RMS / max, t>=2 s      no late window (the episode ended at t = 1.499 s < 2 s)",
        "time in contact                 87.7 %",
        "peak |tau|                      922 N m",
        "final beta_hat, |W|, max zeta   12.35 N m, 0.002346, 1.23e-130",
        "RBF coverage (max zeta > 0.01)  25.0 % of steps (largest activation 0.0346)",
        "network cancels of u, t>=10 s   no window (the episode ended at t = 1.499 s < 10 s)",
    ]


def test_table_between_2_and_10_s_and_without_contact() -> None:
    mid = replace(FULL, t_end=5.0, u_rms=math.nan, nn_share=math.nan, contact_fraction=0.0, coverage=1.0)
    lines = mid.table().split("\n")
    assert lines[3] == "force error RMS / max, t>=2 s   0.01235 / 7.654 N"
    assert lines[6:] == [
        "time in contact                 0.0 %",
        "peak |tau|                      922 N m",
        "final beta_hat, |W|, max zeta   12.35 N m, 0.002346, 1.23e-130",
        "RBF coverage (max zeta > 0.01)  100.0 % of steps (largest activation 0.0346)",
        "network cancels of u, t>=10 s   no window (the episode ended at t = 5.000 s < 10 s)",
    ]


def row(t: float, force: float = 20.0, u: tuple[float, float] = (0.0, 0.0),
        nn: tuple[float, float] = (0.0, 0.0), zeta: float = 0.0) -> np.ndarray:
    return make_rows(1, t=t, force=force, force_des=20.0, x=(0.61, 0.1), x_des=(0.61, 0.1), contact=True,
                     unknown_torque=u, nn_out=nn, zeta_max=zeta)


def batch(*rows: np.ndarray) -> np.ndarray:
    return np.concatenate(rows)


def test_windows_take_a_step_a_rounding_error_early() -> None:
    """Simulation time is a running sum of dt, so the step meant to be at 2 s (or 10 s) may
    come up to 1e-12 s early: it still belongs to the window."""
    acc = MetricsAccumulator()
    acc.add(batch(row(LATE_START - 2e-12, force=26.0), row(LATE_START - 1e-12, force=23.0)))
    m = acc.result("completed", "test")
    assert (m.force_rms_late, m.force_max_late) == (3.0, 3.0)
    acc = MetricsAccumulator()
    acc.add(batch(row(LEARNED_START - 2e-12, u=(9.0, 9.0)),
                  row(LEARNED_START - 1e-12, u=(3.0, 4.0), nn=(3.0, 4.0))))
    m = acc.result("completed", "test")
    assert m.u_rms == 5.0 and m.nn_share == 1.0


def test_a_small_unknown_torque_still_gives_a_share() -> None:
    """|u| well below 1 N m: the share is defined as long as u is not zero."""
    acc = MetricsAccumulator()
    acc.add(batch(row(10.0, u=(0.3, 0.4), nn=(0.15, 0.2)), row(10.001, u=(0.3, 0.4), nn=(0.15, 0.2))))
    m = acc.result("completed", "test")
    assert m.u_rms == pytest.approx(0.5) and m.nn_share == pytest.approx(0.5)
    acc = MetricsAccumulator()
    acc.add(row(10.0, nn=(1.0, 1.0)))
    m = acc.result("completed", "test")
    assert m.u_rms == 0.0 and math.isnan(m.nn_share)  # nothing to cancel


def test_one_step_and_empty_batches() -> None:
    acc = MetricsAccumulator()
    acc.add(make_rows(0))
    assert acc.result("error", "none").steps == 0
    acc.add(row(0.25, force=17.5, zeta=0.02))
    acc.add(make_rows(0))
    m = acc.result("completed", "one")
    assert (m.steps, m.t_end, m.force_rms, m.force_max) == (1, 0.25, 2.5, 2.5)
    assert (m.coverage, m.zeta_peak) == (1.0, 0.02)
    assert math.isnan(m.force_rms_late) and math.isnan(m.u_rms)


def test_table_of_an_episode_that_ran_no_step() -> None:
    """An error before the first step: nan where there is no sample at all, the windows
    say they are missing."""
    lines = MetricsAccumulator().result("error", "RuntimeError: boom").table().split("\n")
    assert lines[:4] == [
        "status                          error (RuntimeError: boom)",
        "steps / end time                0 / 0.000 s",
        "force error RMS / max           nan / nan N",
        "force error RMS / max, t>=2 s   no late window (the episode ended at t = 0.000 s < 2 s)",
    ]
    assert lines[6:] == [
        "time in contact                 0.0 %",
        "peak |tau|                      0 N m",
        "final beta_hat, |W|, max zeta   0 N m, 0, 0",
        "RBF coverage (max zeta > 0.01)  0.0 % of steps (largest activation 0)",
        "network cancels of u, t>=10 s   no window (the episode ended at t = 0.000 s < 10 s)",
    ]
