"""The horizon of every claim: the force error per 30 s window over 300 s episodes.

    python scripts/long_horizon.py [--duration 300] [--out docs/figures] [--workers 2]

MuJoCo, T_d = 80 N m at 2 rad/s, friction on. Runs the ``learning`` preset (noise-free and
with 0.2 N of sensor noise), ``learning`` without its W^ leakage, without the robust term's
slope limit (both with 0.2 N of noise) and with the centres spread over the whole episode
(``--rbf-span 0``), the sized network alone (the former learning preset), the literal
``paper`` law and Raibert-Craig. Prints one Markdown table: the force error RMS of each
window (the first from t = 2 s, after the approach), the late (t >= 2 s) RMS and max / RMS,
|W^| at 30 s, at its largest and at the end, the status and the tracking verdict; writes
``long_horizon.png``: the 1 s moving RMS of F - F_s over time, one line each.
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

WINDOW = 30.0
"""Length of each window [s]."""
DURATION = 300.0
"""Length of each episode [s]."""

CASES: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("learning", "learning", {}),
    ("learning, 0.2 N noise", "learning", {"sensor_noise": 0.2}),
    ("learning, 0.2 N noise, no W^ leakage", "learning", {"sensor_noise": 0.2, "w_leakage": 0.0}),
    ("learning, 0.2 N noise, no slope limit", "learning", {"sensor_noise": 0.2, "robust_gain": 0.0}),
    ("learning, centres over the whole run", "learning", {"rbf_span": 0.0}),
    ("the sized network alone", "paper", {"gamma_w": 1.0e4, "rbf_centres": "reference",
                                          "rbf_scale_force": 0.0, "n_centres": 50, "rbf_span": 15.0}),
    ("paper (literal)", "paper", {}),
    ("raibert-craig", "paper", {"controller": "raibert-craig"}),
)
"""(label, preset, overrides)."""


def run_case(case: tuple[str, str, dict[str, Any]], duration: float) -> dict[str, Any]:
    """One case's episode: its time, force error and |W^| per step, metrics and verdict."""
    from hfpc.presets import preset
    from hfpc.sim.episode import run_episode

    label, name, over = case
    t: list[np.ndarray] = []
    e: list[np.ndarray] = []
    w: list[np.ndarray] = []

    def keep(rows: np.ndarray) -> None:
        t.append(rows["t"].copy())
        e.append(rows["force_error"].copy())
        w.append(rows["w_norm"].copy())

    r = run_episode(preset(name).with_overrides({**over, "duration": duration}), record=False, on_batch=keep)
    return {"label": label, "t": np.concatenate(t), "e": np.concatenate(e), "w": np.concatenate(w),
            "metrics": r.metrics,
            "verdict": r.verdict}


def runs(duration: float, workers: int | None = None) -> list[dict[str, Any]]:
    with ProcessPoolExecutor(max_workers=workers or 2) as pool:
        return list(pool.map(run_case, CASES, [duration] * len(CASES)))


def windows(duration: float) -> list[tuple[float, float]]:
    """The windows [s]: every WINDOW from 0, the first one starting at the late window's
    start (the approach, t < 2 s, is no part of any claim)."""
    from hfpc.sim.metrics import LATE_START

    edges = np.arange(0.0, duration, WINDOW)
    return [(max(float(a), LATE_START), float(a) + WINDOW) for a in edges]


def window_rms(t: np.ndarray, e: np.ndarray, duration: float) -> list[float]:
    """RMS of e [N] in each of windows(duration); nan where a window holds no step."""
    out = []
    for a, b in windows(duration):
        k = (t >= a - 1e-9) & (t < b - 1e-9)
        out.append(float(np.sqrt(np.mean(e[k] ** 2))) if k.any() else float("nan"))
    return out


def table(results: list[dict[str, Any]], duration: float) -> str:
    head = [f"{a:g}-{b:g} s" for a, b in windows(duration)]
    lines = ["| case | " + " | ".join(head) + " | late RMS [N] | late max / RMS "
             "| \\|W^\\| at 30 s / max / end | status | tracking |", "|---|" + "---|" * (len(head) + 5)]
    for r in results:
        t, e, w, m = r["t"], r["e"], r["w"], r["metrics"]
        cells = [f"{v:.3g}" if v == v else "-" for v in window_rms(t, e, duration)]
        i30 = int(np.searchsorted(t, WINDOW))
        weights = f"{w[min(i30, len(w) - 1)]:.3g} / {w.max():.3g} / {w[-1]:.3g}" if w.max() > 1e-6 else "-"
        ratio = m.force_max_late / m.force_rms_late if m.force_rms_late > 0 else float("nan")
        lines.append(f"| {r['label']} | " + " | ".join(cells) + f" | {m.force_rms_late:.3g} | {ratio:.3g} | "
                     f"{weights} | {m.status} | {r['verdict'].level} |")
    return "\n".join(lines) + "\n"


def figure(results: list[dict[str, Any]], path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.5, 4.8), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for r in results:
        n = 1000  # a 1 s moving RMS keeps the curves readable
        rms = np.sqrt(np.convolve(r["e"] ** 2, np.ones(n) / n, mode="same"))
        ax.semilogy(r["t"][::50], np.maximum(rms, 1e-4)[::50], label=r["label"], lw=1.0)
    ax.axvline(15.0, color="0.5", ls=":", lw=0.8)
    ax.text(16.0, 30.0, "15 s (the paper's horizon)", fontsize=7, color="0.4")
    ax.axhline(0.1, color="0.3", ls="--", lw=0.6)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("force error, 1 s moving RMS [N]")
    ax.set_title("Force error over 300 s (MuJoCo, T_d = 80 N m, friction)")
    ax.grid(True, alpha=0.3, which="both")
    ax.legend(fontsize=6.5, loc="upper right", ncol=2)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--duration", type=float, default=DURATION)
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    results = runs(args.duration, args.workers)
    print(f"force error RMS [N] per {WINDOW:g} s window, {args.duration:g} s episodes, MuJoCo\n")
    print(table(results, args.duration))
    figure(results, args.out / "long_horizon.png")
    print(f"figure: {args.out / 'long_horizon.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
