"""Where each law's claim holds: validity maps of `learning`, `raibert-craig` and the literal
`paper` law over the box the learning preset's targets name.

    python scripts/validity_map.py [--map NAME ...] [--out docs/figures]

Maps (MuJoCo, 15 s, T_d = 80 N m at 2 rad/s, friction on, late = t >= 2 s):

- ``wall``: the true wall stiffness x the controller's nominal stiffness, 1e3 to 2e5 N/m;
- ``noise``: force-sensor noise (Gaussian std, 0 to 2 N) x seed 0-4 (the error is against
  the true force);
- ``disturbance``: the amplitude (0 to 160 N m) x the frequency (0.5 to 5 rad/s) of T_d.

Each map is one ``hfpc sweep`` per law (:func:`commands`); the sweeps' rows make the
figure ``<out>/map_<name>.png`` (one panel per law; ``!`` marks a cell whose tracking
verdict is degraded or failed, ``x`` one that did not complete) and a Markdown table: per
law, the largest late force RMS over the map, the cells within the learning preset's
target there, and the verdicts. The docs' tables (``scripts/tables.py``, ``map-*``) are
these; the 300 s horizon is ``scripts/long_horizon.py``'s.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

WALLS = (1e3, 3e3, 1e4, 3e4, 1e5, 2e5)
NOISE_TARGET = {0.0: 0.05, 0.2: 0.1, 0.5: 0.2, 1.0: 0.4, 2.0: 0.8}
"""The learning preset's late force RMS target [N] at each noise level [N]."""

LAWS = (("learning", "paper"), ("paper", "raibert-craig"), ("paper", "paper"))
"""(preset, controller) of each law mapped: learning, the classical baseline, the literal paper."""

Rows = Sequence[dict[str, Any]]


@dataclass(frozen=True)
class Map:
    name: str
    grid: tuple[tuple[str, tuple[float, ...]], ...]
    target: Callable[[dict[str, Any]], float]
    """The learning preset's target [N] at a row's grid point."""
    box: str


MAPS = {m.name: m for m in (
    Map("wall", (("wall_stiffness", WALLS), ("nominal_stiffness", WALLS)), lambda row: 0.1,
        "walls 1e3-2e5 N/m x nominal 1e3-2e5 N/m; target: late force RMS <= 0.1 N (stretch 0.05 N)"),
    Map("noise", (("sensor_noise", tuple(NOISE_TARGET)), ("seed", (0, 1, 2, 3, 4))),
        lambda row: NOISE_TARGET[float(row["sensor_noise"])],
        "noise 0-2 N x seeds 0-4 on the 1e4 N/m wall; target: late force RMS <= 0.05 / 0.1 / 0.2 / 0.4 / "
        "0.8 N at 0 / 0.2 / 0.5 / 1 / 2 N, and below Raibert-Craig"),
    Map("disturbance", (("disturbance", (0.0, 40.0, 80.0, 120.0, 160.0)),
                        ("disturbance_freq", (0.5, 1.0, 2.0, 3.0, 5.0))), lambda row: 0.1,
        "T_d 0-160 N m x 0.5-5 rad/s on the 1e4 N/m wall; target: late force RMS <= 0.1 N"),
)}  # fmt: skip


def _values(vals: tuple[float, ...]) -> str:
    return ",".join(f"{v:g}" for v in vals)


def commands(m: Map) -> tuple[str, ...]:
    """The map's ``hfpc sweep`` command per law, in LAWS order."""
    grid = " ".join(f"--grid {k}={_values(vals)}" for k, vals in m.grid)
    return tuple(f"hfpc sweep --preset {p} --controllers {c} {grid}" for p, c in LAWS)


def rows_of(m: Map, sweep: Callable[[str], Rows]) -> list[dict[str, Any]]:
    """Every law's rows of map ``m``, run by ``sweep`` (a command -> its rows)."""
    return [r for cmd in commands(m) for r in sweep(cmd)]


def figure(m: Map, rows: Rows, path: Path) -> Path:
    from hfpc.presets import preset
    from hfpc.sim.sweep import heatmaps, make_axes

    axes = make_axes(preset("paper"), [(k, list(v)) for k, v in m.grid])
    path.parent.mkdir(parents=True, exist_ok=True)
    png = heatmaps(path, axes, [f"{p}/{c}" for p, c in LAWS], [{**r} for r in rows])
    assert png is not None
    return png


def summary(m: Map, rows: Rows) -> str:
    """One Markdown row per law: the largest late force RMS, the cells within the learning
    preset's target, and the verdicts (ok / degraded / failed)."""
    lines = ["| law | largest late force RMS [N] (at) | cells within the target "
             "| verdict ok / degraded / failed |", "|---|---|---|---|"]
    for p, c in LAWS:
        mine = [r for r in rows if r["preset"] == p and r["controller"] == c]
        done = [r for r in mine if r["status"] == "completed"]
        worst = max(done, key=lambda r: float(r["force_rms_late"])) if done else None
        where = ", ".join(f"{k} = {worst[k]:g}" for k, _v in m.grid) if worst else "-"
        value = f"{float(worst['force_rms_late']):.3g}" if worst else "-"
        failed = len(mine) - len(done)
        value += f" ({where})" + (f"; {failed} did not complete" if failed else "")
        within = sum(1 for r in done if float(r["force_rms_late"]) <= m.target(r))
        verdicts = " / ".join(str(sum(1 for r in mine if r["tracking"] == v))
                              for v in ("ok", "degraded", "failed"))
        lines.append(f"| {p} / {c} | {value} | {within} of {len(mine)} | {verdicts} |")
    return "\n".join(lines) + "\n"


def below_baseline(m: Map, rows: Rows) -> tuple[int, int]:
    """(cells where learning's late force RMS is below Raibert-Craig's at the same grid point, cells)."""
    keys = [k for k, _v in m.grid]

    def by(p: str, c: str) -> dict[tuple[Any, ...], float]:
        return {tuple(r[k] for k in keys): float(r["force_rms_late"]) for r in rows
                if r["preset"] == p and r["controller"] == c}

    mine, base = by(*LAWS[0]), by(*LAWS[1])
    return sum(1 for k, v in mine.items() if v < base[k]), len(mine)


def main() -> int:
    from tables import sweep

    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--map", action="append", choices=list(MAPS), default=None)
    ap.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = ap.parse_args()
    for name in args.map or list(MAPS):
        m = MAPS[name]
        print(f"\n### {name}: {m.box}\n")
        for cmd in commands(m):
            print(f"    {cmd}")
        rows = rows_of(m, sweep)
        print("\n" + summary(m, rows))
        print(f"figure: {figure(m, rows, args.out / f'map_{name}.png')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
