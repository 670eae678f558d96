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

from hfpc.control.law import adapt
from hfpc.presets import preset
from hfpc.scenario import Scenario
from hfpc.sim.build import make_sim
from hfpc.sim.step import Step


def run(s: Scenario, freeze_at: float | None = None) -> list[Step]:
    sim = make_sim(s)
    ctrl = sim.controller  # type: ignore[attr-defined]
    law, state = ctrl.law, ctrl.state
    frozen = law._replace(gains=law.gains._replace(use_network=False))  # adapt phi^ only
    out: list[Step] = []
    with sim.running():
        for _ in range(s.n_steps):
            st = sim.step()
            out.append(st)
            if freeze_at is not None and st.t >= freeze_at:
                ctrl.advance = lambda cmd, dt: adapt(frozen, state, cmd, dt)
                freeze_at = None
    return out


def share(pred: np.ndarray, u: np.ndarray) -> float:
    return 1.0 - float(np.sqrt(np.mean((pred - u) ** 2)) / np.sqrt(np.mean(u**2)))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--plant", default="mujoco", choices=("mujoco", "ideal"))
    a = ap.parse_args()
    s = preset("learning").with_overrides({"plant": a.plant, "duration": 10 + 4 * math.pi + 0.01})
    for label, steps in (("online", run(s)), ("W^ frozen at 10 s", run(s, 10.0))):
        t = np.array([st.t for st in steps])
        k = (t >= 10.0) & (t < 15.0)
        e = np.array([st.force - st.cmd.F_s for st in steps])[k]
        u = np.array([(st.u1, st.u2) for st in steps])[k]
        nn = np.array([(st.cmd.nn_out1, st.cmd.nn_out2) for st in steps])[k]
        print(f"(a) {label}: force error RMS over 10-15 s {np.sqrt(np.mean(e**2)):.3g} N; the network "
              f"cancels {100 * share(nn, u):.1f} % of u (joint 1 {100 * share(nn[:, 0], u[:, 0]):.1f} %, "
              f"joint 2 {100 * share(nn[:, 1], u[:, 1]):.1f} %)")
        if label == "online":
            online = steps
    t = np.array([st.t for st in online])
    Z = np.array([st.cmd.zeta for st in online])
    U = np.array([(st.u1, st.u2) for st in online])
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
    Y = np.array([(st.cmd.r1, st.cmd.r2, st.cmd.force_used / f_mean, st.q1, st.q2, st.dq1, st.dq2)
                  for st in online])
    t_ext = 3.5 * math.pi  # an extremum of F_s = 20 (1 - 0.5 sin t)
    i = int(np.argmin(abs(t - (t_ext - 0.7))))
    j = int(np.argmin(abs(t - (t_ext + 0.7))))
    print(f"(c) scaled y at t = {t[i]:.3f} s and at its mirror t = {t[j]:.3f} s: |y_a - y_b| = "
          f"{np.linalg.norm(Y[i] - Y[j]):.3g} (RBF width sqrt(sigma) = {math.sqrt(s.sigma):.3g}); "
          f"u1 = {U[i, 0]:.1f} / {U[j, 0]:.1f} N m, u2 = {U[i, 1]:.1f} / {U[j, 1]:.1f} N m")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
