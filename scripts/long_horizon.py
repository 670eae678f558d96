"""The horizon of every claim: force error RMS per time window over 60 s episodes.

    python scripts/long_horizon.py [--duration 60] [--out docs/figures]

Runs the literal ``paper`` law, its bound alone (``model+bound``) and the
``learning`` preset on both plants for ``--duration`` seconds, prints one
Markdown table (force error RMS over 0-2, 2-10, 10-20, 20-30, 30-45 and 45-60 s,
beta_hat at the end, peak |tau|, the share of u the network cancels over t >= 10 s)
and writes ``long_horizon.png``: |F - F_s| over time, log scale, one line each.
The ``learning`` preset's centres cover its first 15 s (``rbf_span``), so the
60 s run uses the same network as the 15 s one.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from hfpc.presets import preset
from hfpc.sim.episode import run_episode

WINDOWS = ((0.0, 2.0), (2.0, 10.0), (10.0, 20.0), (20.0, 30.0), (30.0, 45.0), (45.0, 60.0))
CASES = (
    ("paper", "paper", "ideal"),
    ("paper", "model+bound", "ideal"),
    ("learning", "paper", "ideal"),
    ("paper", "paper", "mujoco"),
    ("learning", "paper", "mujoco"),
)


def window_rms(t: np.ndarray, e: np.ndarray, a: float, b: float) -> float:
    k = (t >= a - 1e-9) & (t < b - 1e-9)
    return float(np.sqrt(np.mean(e[k] ** 2))) if k.any() else float("nan")


def table(duration: float) -> tuple[str, list[tuple[str, np.ndarray, np.ndarray]]]:
    """The Markdown table over ``duration`` s episodes, and each case's (label, t, F - F_s)."""
    wins = [w for w in WINDOWS if w[0] < duration]
    head = " | ".join(f"{a:g}-{b:g} s" for a, b in wins)
    lines = [f"| preset / controller / plant | {head} | final beta_hat [N m] | peak abs(tau) [N m] "
             "| nn cancels u, t>=10 s [%] | status |",
             "|---|" + "---|" * len(wins) + "---|---|---|---|"]
    curves = []
    for name, controller, plant in CASES:
        s = preset(name).with_overrides({"controller": controller, "plant": plant, "duration": duration})
        r = run_episode(s, record=True)
        t = r.series["t"]
        e = r.series["force"] - r.series["force_des"]
        m = r.metrics
        cells = " | ".join(f"{window_rms(t, e, a, b):.3g}" for a, b in wins)
        lines.append(f"| {name} / {controller} / {plant} | {cells} | {m.beta_hat:.4g} | {m.tau_peak:.4g} "
                     f"| {100 * m.nn_share:.1f} | {m.status} |")
        curves.append((f"{name} / {controller} / {plant}", t, e))
    return "\n".join(lines) + "\n", curves


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = ap.parse_args()
    print(f"force error RMS [N] per window, {args.duration:g} s episodes, T_d = 80 N m, friction on\n")
    text, curves = table(args.duration)
    print(text)
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for label, t, e in curves:
        # 0.5 s moving RMS keeps the curves readable
        n = 500
        rms = np.sqrt(np.convolve(e**2, np.ones(n) / n, mode="same"))
        ax.semilogy(t, np.maximum(rms, 1e-4), label=label, lw=1.0)
    ax.axvline(15.0, color="0.5", ls=":", lw=0.8)
    ax.text(15.2, 12.0, "15 s (the paper's horizon)", fontsize=7, color="0.4")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force error, 0.5 s moving RMS [N]")
    ax.set_title("Force error over a long horizon")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=7, loc="lower left")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "long_horizon.png"
    fig.savefig(path, dpi=110)
    print(f"\nfigure: {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
