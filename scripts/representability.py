"""What the online network represents: a function of y, or a torque tracked in time?

    PYTHONPATH=src python scripts/representability.py [--plant mujoco|ideal]

On a `learning` run of 10 + 4 pi s: (a) W^ frozen at t = 10 s (the bound keeps
adapting): the force error and the share of u cancelled over 10-15 s, against
the online run; (b) the best FIXED W for the logged activations, fitted (ridge,
several strengths) on one period of the settled motion, [10, 10 + 2 pi) s (F_s
and u both have period 2 pi), and tested on the next period, per joint; (c) how
far apart y is at two instants mirrored about an extremum of F_s, where u2 =
80 sin 2t has opposite signs: a function of y must give nearly the same value there.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from hfpc.control.kernel import G_GW, G_WLEAK
from hfpc.control.law import make_law
from hfpc.control.rbf import activations
from hfpc.model.plant import build_plant
from hfpc.presets import preset
from hfpc.scenario import Scenario
from hfpc.sim import record
from hfpc.sim.build import make_sim, nominal


def run(s: Scenario, freeze_at: float | None = None) -> dict[str, np.ndarray]:
    """The episode's series; from ``freeze_at`` [s] on, W^ stays where it is (Gamma_W and
    its leakage 0; the bound keeps adapting)."""
    sim = make_sim(s)
    kept = []
    buf, flags = record.empty(s.n_steps), np.zeros(s.n_steps)
    first = s.n_steps if freeze_at is None else int(round(freeze_at / s.dt))
    with sim.running():
        n = sim.steps(buf, flags, first)
        kept.append(record.rows(buf[:n]).copy())
        if first < s.n_steps:
            sim.blob["g"][[G_GW, G_WLEAK]] = 0.0
            n = sim.steps(buf, flags, s.n_steps - first)
            kept.append(record.rows(buf[:n]).copy())
    return record.series(np.concatenate(kept))


def share(pred: np.ndarray, u: np.ndarray) -> float:
    return 1.0 - float(np.sqrt(np.mean((pred - u) ** 2)) / np.sqrt(np.mean(u**2)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", default="mujoco", choices=("mujoco", "ideal"))
    a = ap.parse_args()
    s = preset("learning").with_overrides({"plant": a.plant, "duration": 10 + 4 * math.pi + 0.01})
    for label, steps in (("online", run(s)), ("W^ frozen at 10 s", run(s, 10.0))):
        t = steps["t"]
        k = (t >= 10.0) & (t < 15.0)
        e = steps["force_error"][k]
        u = steps["unknown_torque"][k]
        nn = steps["nn_out"][k]
        print(f"(a) {label}: force error RMS over 10-15 s {np.sqrt(np.mean(e**2)):.3g} N; the network "
              f"cancels {100 * share(nn, u):.1f} % of u (joint 1 {100 * share(nn[:, 0], u[:, 0]):.1f} %, "
              f"joint 2 {100 * share(nn[:, 1], u[:, 1]):.1f} %)")
        if label == "online":
            online = steps
    t = online["t"]
    Y = np.hstack([online["r"], online["force_used"][:, None], online["q"], online["qd"]])
    Z = activations(Y, make_law(s, nominal(s, build_plant(s))).rbf)
    U = online["unknown_torque"]
    fit = (t >= 10.0) & (t < 10.0 + 2 * math.pi)
    test = (t >= 10.0 + 2 * math.pi) & (t < 10.0 + 4 * math.pi)
    for lam in (1e-8, 1e-4, 1e-2, 1.0):
        A = Z[fit]
        W = np.linalg.solve(A.T @ A + lam * np.eye(A.shape[1]), A.T @ U[fit])
        P = Z @ W
        cells = ", ".join(f"joint {j + 1}: fit {100 * share(P[fit, j], U[fit, j]):.1f} %, "
                          f"test {100 * share(P[test, j], U[test, j]):.1f} %" for j in (0, 1))
        print(f"(b) best fixed W, ridge {lam:g}: {cells}; |W| = {np.linalg.norm(W):.3g}")
    sv = np.linalg.svd(Z[fit], compute_uv=False)
    print(f"    activations over the fit period: singular values {sv[0]:.3g} ... {sv[-1]:.3g}, "
          f"{int(np.sum(sv > 1e-6 * sv[0]))} of {len(sv)} above 1e-6 of the largest")
    f_mean = s.force_mean
    Y[:, 2] /= f_mean
    t_ext = 3.5 * math.pi  # an extremum of F_s = 20 (1 - 0.5 sin t)
    i = int(np.argmin(abs(t - (t_ext - 0.7))))
    j = int(np.argmin(abs(t - (t_ext + 0.7))))
    print(f"(c) scaled y at t = {t[i]:.3f} s and at its mirror t = {t[j]:.3f} s: |y_a - y_b| = "
          f"{np.linalg.norm(Y[i] - Y[j]):.3g} (RBF width sqrt(sigma) = {math.sqrt(s.sigma):.3g}); "
          f"u1 = {U[i, 0]:.1f} / {U[j, 0]:.1f} N m, u2 = {U[i, 1]:.1f} / {U[j, 1]:.1f} N m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
