"""The `improved` preset's deviations, each measured on its own (paper preset + that change),
all together, and the Raibert-Craig baseline; MuJoCo, full paper duration.

    python scripts/ablation.py [--duration 15] [--workers 2]

The 15 s table is in docs/learning.md (``scripts/tables.py``, table ``improved``).

Columns: late (t >= 2 s) RMS force error [N] and x2 error [m], contact fraction, peak |tau|
[N m], chatter = RMS of the per-step torque change |tau_k - tau_k-1| over t >= 2 s [N m],
final beta_hat [N m] and max zeta (is the RBF network active?).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from hfpc.presets import IMPROVED, PRESETS

VARIANTS: list[tuple[str, dict[str, Any]]] = [
    ("paper (literal)", {}),
    ("input_norm = true", {"input_norm": True}),
    ("sigma = 20", {"sigma": 20.0}),
    ("input_norm = true, sigma = 20", {"input_norm": True, "sigma": 20.0}),
    ("boundary_layer = 0.1 rad/s", {"boundary_layer": 0.1}),
    ("phi_leakage = 0.001", {"phi_leakage": 0.001}),
    ("gamma_phi = 50", {"gamma_phi": 50.0}),
    ("gamma_phi = 200", {"gamma_phi": 200.0}),
    ("lam = 200 1/s", {"lam": 200.0}),
    ("kd = 1000 N m s/rad", {"kd": 1000.0}),
    ("**improved** (" + ", ".join(f"{k} = {v:g}" for k, v in IMPROVED.items()) + ")", dict(IMPROVED)),
    ("improved + input_norm, sigma = 20", {**IMPROVED, "input_norm": True, "sigma": 20.0}),
    ("raibert-craig baseline", {"controller": "raibert-craig"}),
]


def measure(over: dict[str, Any], duration: float) -> dict[str, Any]:
    from hfpc.sim.episode import run_episode

    s = PRESETS["paper"].with_overrides({**over, "duration": duration})
    res = run_episode(s, record=True)
    m = res.metrics.to_dict()
    t, tau = res.series["t"], res.series["tau"]
    late = t >= 2.0
    dtau = np.diff(tau[late], axis=0)
    m["chatter"] = float(np.sqrt(np.mean(np.sum(dtau * dtau, axis=1)))) if len(dtau) else math.nan
    return m


def table(duration: float, workers: int | None = None) -> str:
    """The Markdown table of every variant over ``duration`` s episodes."""
    with ProcessPoolExecutor(workers or os.cpu_count() or 1, mp_context=mp.get_context("spawn")) as pool:
        # spawn: MuJoCo's control callback is process-global, so no worker is forked
        results = list(pool.map(measure, [o for _, o in VARIANTS], [duration] * len(VARIANTS)))
    head = ("| variant (paper preset + ...) | late force RMS [N] | late x2 RMS [m] | contact [%] "
            "| peak abs(tau) [N m] | chatter [N m] | final beta_hat [N m] | max zeta | status |")
    lines = [head, "|---|---|---|---|---|---|---|---|---|"]
    for (name, _), m in zip(VARIANTS, results, strict=True):
        lines.append(
            f"| {name} | {m['force_rms_late']:.3g} | {m['x2_rms_late']:.2e} "
            f"| {100 * m['contact_fraction']:.1f} "
            f"| {m['tau_peak']:.4g} | {m['chatter']:.3g} | {m['beta_hat']:.4g} | {m['zeta_max']:.2g} "
            f"| {m['status']} |"
        )
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=15.0)
    ap.add_argument("--workers", type=int, default=None)
    a = ap.parse_args()
    print(table(a.duration, a.workers))


if __name__ == "__main__":
    main()
