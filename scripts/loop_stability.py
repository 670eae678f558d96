"""The sampled loop, linearised: why the learning law's gains are fractions of limits set by dt,
and why the network sized for the 1e4 N/m wall broke on stiffer ones.

    PYTHONPATH=src python scripts/loop_stability.py

The network's update dW = -Gamma_W zeta r^T moves its torque W^T zeta by -g r dt a step,
g = Gamma_W sum zeta_i^2: near the reference path it is an integral action on r. With that
integrator in the network's place, no bound, T_d = 0 and constant references (F_s = 20 N,
x2s = 0.5 m), the law on the paper's arm (the ideal plant: RK4, the command held over the
step, the force read now or one step old as in MuJoCo) has a fixed point. One sampled step
is linearised about it by central differences and its spectral radius rho says whether
small errors grow (rho > 1). g_max is the largest g with rho <= 1, found by bisection.

Tables (Markdown): (1) g_max against the wall's stiffness over the law's, at the gains of the
network sized for 1e4 N/m (lambda = 100, K_d = 200, Gamma_W = 1e4, sum zeta^2 ~ 14: g dt / K_d
= 0.7), at dt = 1 and 0.5 ms, against episodes of that law without its bound; (2) the limits
of K_d and lambda_F alone; (3) rho of the learning preset's own loops on walls 1e3-2e5 N/m.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from hfpc.control.controller import Controller
from hfpc.control.law import make_law
from hfpc.model.plant import build_plant
from hfpc.presets import SIZED, preset
from hfpc.scenario import Scenario
from hfpc.sim.build import make_sim, nominal, true_arm
from hfpc.sim.episode import run_episode
from hfpc.sim.stepper import py_rk4, work_size

T_FIXED = 60.0
"""The references' time [s]: x2s = 0.5 (1 - e^-60) m is constant to double precision."""


def step_map(s: Scenario, g: float, delay: bool) -> tuple[Callable[[np.ndarray], np.ndarray], np.ndarray]:
    """(one sampled step of x = (q, dq, n, F read), its start point near the fixed point)."""
    s = s.with_overrides({"plant": "ideal", "controller": "model", "disturbance": 0.0, "force_amp": 0.0})
    plant = build_plant(s)
    law = Controller(s, nominal(s, plant))
    blob = make_sim(s).blob  # the ideal plant's arrays: its arm, wall and friction
    work = np.zeros(work_size(2))
    dt = s.dt

    def f(x: np.ndarray) -> np.ndarray:
        q1, q2, v1, v2, n1, n2, read = x.tolist()
        nxt = np.array([q1, q2, v1, v2])
        force = py_rk4(blob.data, blob.layout, T_FIXED, nxt.copy(), np.zeros(2), work)  # F at x
        c = law.command(T_FIXED, np.array([q1, q2]), np.array([v1, v2]), read if delay else force)
        tau = c["tau"] + (n1, n2)
        py_rk4(blob.data, blob.layout, T_FIXED, nxt, tau, work)
        r1, r2 = c["r"]
        return np.array([*nxt, n1 - g * dt * r1, n2 - g * dt * r2, force])

    q = true_arm(plant).inverse_kinematics(s.wall_x + s.force_mean / s.wall_stiffness, s.x2_final)
    return f, np.array([q[0], q[1], 0.0, 0.0, 0.0, 0.0, s.force_mean])


def rho(s: Scenario, g: float, delay: bool = True) -> float:
    """The spectral radius of the linearised step about its fixed point."""
    f, x = step_map(s, g, delay)
    keep = list(range(6)) + ([6] if delay else [])
    if g == 0.0:
        keep = [k for k in keep if k not in (4, 5)]
    for _ in range(20):  # Newton on f(x) = x
        J = jacobian(f, x)
        r = f(x) - x
        x = x - np.linalg.lstsq(J - np.eye(len(x)), r, rcond=None)[0]
        if np.abs(r).max() < 1e-12:
            break
    J = jacobian(f, x)[np.ix_(keep, keep)]
    return float(np.max(np.abs(np.linalg.eigvals(J))))


def jacobian(f: Callable[[np.ndarray], np.ndarray], x: np.ndarray) -> np.ndarray:
    J = np.empty((len(x), len(x)))
    for i in range(len(x)):
        h = 1e-7 * max(1.0, abs(x[i]))
        d = np.zeros(len(x))
        d[i] = h
        J[:, i] = (f(x + d) - f(x - d)) / (2.0 * h)
    return J


def largest_stable(test: Callable[[float], float], lo: float, hi: float) -> float:
    """The largest value in [lo, hi] whose rho is <= 1 (rho(lo) <= 1 assumed), to 1 %."""
    if test(hi) <= 1.0 + 1e-9:
        return hi
    while hi / lo > 1.01:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if test(mid) <= 1.0 + 1e-9 else (lo, mid)
    return lo


def sized(**over: float) -> Scenario:
    """The network sized for 1e4 N/m (the former learning preset's deviations) on the paper."""
    return preset("paper").with_overrides({**SIZED, "gamma_w": 1.0e4, **over})


def sized_table() -> str:
    """g_max dt / K_d against the wall over the law's stiffness, and episodes of that law."""
    lines = ["| wall / law's kappa | g_max dt / K_d, 1 ms | g_max dt / K_d, 0.5 ms | episode, 1 ms [N] "
             "| episode, 0.5 ms [N] |", "|---|---|---|---|---|"]
    for ratio in (0.1, 1.0, 3.0, 5.0, 7.0, 10.0, 20.0):
        cells = []
        for dt in (0.001, 0.0005):
            s = sized(wall_stiffness=1e4 * ratio, dt=dt)
            g = largest_stable(lambda g, s=s: rho(s, g), 1e2, 1e7)
            cells.append(f"{g * dt / s.kd:.3g}")
        for dt in (0.001, 0.0005):
            episode = sized(wall_stiffness=1e4 * ratio, dt=dt).with_overrides({"controller": "model+nn"})
            m = run_episode(episode, record=False).metrics
            cells.append(f"{m.force_rms_late:.3g}" + ("" if m.status == "completed" else f" ({m.status})"))
        lines.append(f"| {ratio:g} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def limits_table() -> str:
    """The largest stable K_d and lambda alone (no network), 1e4 N/m wall, told."""
    base = sized(gamma_w=10.0)
    light = lightest(base)
    kd = largest_stable(lambda k: rho(base.with_overrides({"kd": k}), 0.0), 50.0, 2e4)
    lam = largest_stable(lambda v: rho(base.with_overrides({"lam": v}), 0.0), 10.0, 1e5)
    return ("| gain | largest stable value | in units of dt |\n|---|---|---|\n"
            f"| K_d [N m s/rad] | {kd:.4g} | K_d dt / (2 lambda_min(M^)) = "
            f"{kd * base.dt / (2 * light):.3g} |\n"
            f"| lambda [1/s] | {lam:.4g} | lambda dt = {lam * base.dt:.3g} |\n")


def lightest(s: Scenario) -> float:
    from hfpc.control.gains import lightest_inertia, reference_path

    arm = nominal(s, build_plant(s))
    return lightest_inertia(reference_path(s, arm)[1], arm)


def learning_table() -> str:
    """rho and g_max of the learning preset's loops on told walls (no observer, estimate or leak)."""
    learn = preset("learning")
    law = make_law(learn, nominal(learn, build_plant(learn)))
    S = learn.gamma_w_dt * law.gains.kd / (learn.dt * law.gains.gamma_w)  # gamma_w_dt's definition
    g = law.gains.gamma_w * S
    plain = learn.with_overrides({"w_leakage": 0.0, "force_filter": 0.0, "stiffness_estimate": 0.0})
    lines = [f"| wall = law's kappa [N/m] | rho at g = Gamma_W S = {g:.3g} N m s/rad | g_max dt / K_d |",
             "|---|---|---|"]
    for k in (1e3, 1e4, 1e5, 2e5):
        s = plain.with_overrides({"wall_stiffness": k, "nominal_stiffness": k})
        gm = largest_stable(lambda gg, s=s: rho(s, gg), 1e2, 1e8)
        lines.append(f"| {k:g} | {rho(s, g):.4f} | {gm * s.dt / law.gains.kd:.3g} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    print("g_max dt / K_d of the sized network (lambda = 100, K_d = 200; it runs at 0.7), and its "
          "episodes without the bound (MuJoCo, 15 s, late force RMS):\n")
    print(sized_table())
    print("each loop's own limit (no network):\n")
    print(limits_table())
    print("the learning preset's loops:\n")
    print(learning_table())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
