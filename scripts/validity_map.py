"""Where each law's claim holds: validity maps of `learning`, `raibert-craig` and the literal
`paper` law over the box the learning preset's targets name.

    PYTHONPATH=src python scripts/validity_map.py [--map NAME ...] [--out docs/figures] [--workers 2]

Maps (MuJoCo, 15 s, T_d = 80 N m at 2 rad/s, friction on, late = t >= 2 s):

- ``wall``: the true wall stiffness x the controller's nominal stiffness, 1e3 to 2e5 N/m;
- ``noise``: force-sensor noise (Gaussian std, 0 to 2 N) x seed 0-4 (the error is against
  the true force);
- ``disturbance``: the amplitude (0 to 160 N m) x the frequency (0.5 to 5 rad/s) of T_d.

Each map runs one ``hfpc sweep`` per law (the commands are printed), writes the sweep's
heatmap to ``<out>/map_<name>.png`` (one panel per law; ``!`` marks a cell whose tracking
verdict is degraded or failed, ``x`` one that did not complete) and prints a Markdown table:
per law, the largest late force RMS over the map, how many cells meet the learning
preset's target there, and how many the verdict calls ok / degraded / failed. The 300 s
horizon is ``scripts/long_horizon.py``'s.
"""

from __future__ import annotations

import argparse
import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

WALLS = (1e3, 3e3, 1e4, 3e4, 1e5, 2e5)
NOISES = (0.0, 0.2, 0.5, 1.0, 2.0)
NOISE_TARGET = {0.0: 0.05, 0.2: 0.1, 0.5: 0.2, 1.0: 0.4, 2.0: 0.8}
"""The learning preset's late force RMS target [N] at each noise level [N]."""

LAWS = (("learning", "paper"), ("paper", "raibert-craig"), ("paper", "paper"))
"""(preset, controller) of each law mapped: learning, the classical baseline, the literal paper."""


@dataclass(frozen=True)
class Map:
    name: str
    title: str
    grid: tuple[tuple[str, tuple[Any, ...]], ...]
    target: Callable[[dict[str, Any]], float]
    """The learning preset's target [N] at a row's grid point."""
    box: str


MAPS = (
    Map("wall", "wall stiffness x the controller's nominal stiffness",
        (("wall_stiffness", WALLS), ("nominal_stiffness", WALLS)), lambda row: 0.1,
        "walls 1e3-2e5 N/m x nominal 1e3-2e5 N/m, no noise, 15 s: late force RMS <= 0.1 N"),
    Map("noise", "force-sensor noise x seed",
        (("sensor_noise", NOISES), ("seed", (0, 1, 2, 3, 4))),
        lambda row: NOISE_TARGET[float(row["sensor_noise"])],
        "noise 0-2 N x seeds 0-4, the 1e4 N/m wall, 15 s: late force RMS <= 0.05 / 0.1 / 0.2 / 0.4 / "
        "0.8 N at 0 / 0.2 / 0.5 / 1 / 2 N"),
    Map("disturbance", "T_d amplitude x frequency",
        (("disturbance", (0.0, 40.0, 80.0, 120.0, 160.0)), ("disturbance_freq", (0.5, 1.0, 2.0, 3.0, 5.0))),
        lambda row: 0.1,
        "T_d 0-160 N m x 0.5-5 rad/s, the 1e4 N/m wall, 15 s: late force RMS <= 0.1 N"),
)


def command(m: Map, preset: str, controller: str, out: Path) -> str:
    grid = " ".join(f"--grid {k}={','.join(f'{v:g}' for v in vals)}" for k, vals in m.grid)
    return f"hfpc sweep --preset {preset} --controllers {controller} {grid} --out {out}"


def run_map(m: Map, out: Path, workers: int | None) -> list[dict[str, Any]]:
    """The map's sweeps (one per law), their rows, and the heatmap of all of them."""
    from hfpc.sim.sweep import build_episodes, heatmaps, make_axes, rows, run_parallel
    from hfpc.presets import preset

    axes = make_axes(preset("paper"), [(k, list(v)) for k, v in m.grid])
    table: list[dict[str, Any]] = []
    for p, c in LAWS:
        print(f"  {command(m, p, c, out / 'runs' / m.name / f'{p}-{c}')}", flush=True)
        eps = build_episodes({}, axes, (p,), (c,))
        table += rows(axes, eps, run_parallel(eps, workers, quiet=True))
    out.mkdir(parents=True, exist_ok=True)
    png = heatmaps(out / f"map_{m.name}.png", axes, [f"{p}/{c}" for p, c in LAWS], table)
    assert png is not None
    return table


def summary(m: Map, table: Sequence[dict[str, Any]]) -> str:
    """One Markdown row per law: the largest late force RMS, cells within the learning
    preset's target, and the verdicts."""
    lines = ["| law | largest late force RMS [N] (where) | cells within the target | "
             "verdict ok / degraded / failed |", "|---|---|---|---|"]
    for p, c in LAWS:
        mine = [r for r in table if r["preset"] == p and r["controller"] == c]
        worst = max(mine, key=lambda r: float(r["force_rms_late"]) if r["status"] == "completed" else 1e300)
        where = ", ".join(f"{k} = {worst[k]:g}" for k, _v in m.grid)
        value = f"{float(worst['force_rms_late']):.3g}" if worst["status"] == "completed" else worst["status"]
        within = sum(1 for r in mine if r["status"] == "completed" and float(r["force_rms_late"]) <= m.target(r))
        verdicts = " / ".join(str(sum(1 for r in mine if r["tracking"] == v)) for v in ("ok", "degraded", "failed"))
        lines.append(f"| {p} / {c} | {value} ({where}) | {within} of {len(mine)} | {verdicts} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--map", action="append", choices=[m.name for m in MAPS], default=None)
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args()
    for m in MAPS:
        if args.map is not None and m.name not in args.map:
            continue
        print(f"\n### {m.title}\n\nthe box: {m.box}\n", flush=True)
        table = run_map(m, args.out, args.workers)
        print()
        print(summary(m, table))
        print(f"figure: {args.out / f'map_{m.name}.png'}")
    runs = args.out / "runs"
    if runs.exists():
        shutil.rmtree(runs)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
