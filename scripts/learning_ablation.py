"""Sizing the paper's network: the changes that make it learn at all, one at a time, on one plant.

    python scripts/learning_ablation.py [--plant mujoco|ideal] [--workers 2]

The sized network is the paper's law with ``presets.SIZED`` and Gamma_W = 1e4 (what the
``learning`` preset was before its robust-adaptive modifications; ``--set`` gives it on any
preset). Three blocks in one Markdown table (15 s, T_d = 80 N m, friction, mass_scale 1):
paper + each change alone; the changes added one after another (the last row is the sized
network); the sized network without each change; then its network and its bound switched
off, and Raibert-Craig. Columns: late (t >= 2 s) force and x2
error RMS, contact, peak |tau|, the share of the unknown torque u the network
cancels over t >= 10 s, the RBF coverage (steps with an activation > 0.01) and
the final beta_hat. The MuJoCo table is the docs' (``scripts/tables.py``, table
``sizing``).
"""

from __future__ import annotations

import argparse

from hfpc.presets import SIZED, preset
from hfpc.scenario import Scenario
from hfpc.sim.sweep import EpisodeSpec, run_parallel
from tables import num

SIZED_LAW = {"gamma_w": 1.0e4, **SIZED}
"""The sized network: W^ fast enough to follow u (Gamma_W = 1e4) and the four changes of SIZED."""


def variants(plant: str) -> list[tuple[str, Scenario]]:
    paper = preset("paper").with_overrides({"plant": plant})
    sized = paper.with_overrides(SIZED_LAW)
    default = Scenario()
    rows = [("paper (literal)", paper)]
    rows += [(f"paper + {k} = {num(v)}", paper.with_overrides({k: v})) for k, v in SIZED_LAW.items()]
    s = paper
    for i, (k, v) in enumerate(SIZED_LAW.items()):
        s = s.with_overrides({k: v})
        last = " (= the **sized** network)" if i == len(SIZED_LAW) - 1 else ""
        rows.append((f"cumulative: + {k} = {num(v)}{last}", s))
    rows += [(f"sized without {k} (paper's {num(getattr(default, k))})",
              sized.with_overrides({k: getattr(default, k)})) for k in SIZED_LAW]
    rows += [
        ("sized, network off (`--controller model+bound`)",
         sized.with_overrides({"controller": "model+bound"})),
        ("sized, bound off (`--controller model+nn`)", sized.with_overrides({"controller": "model+nn"})),
        ("raibert-craig", paper.with_overrides({"controller": "raibert-craig"})),
    ]
    return rows


def table(plant: str, workers: int | None = None) -> str:
    """The Markdown table of every variant on ``plant``."""
    rows = variants(plant)
    eps = [EpisodeSpec(i, (), "-", s.controller, s) for i, (_, s) in enumerate(rows)]
    ms = run_parallel(eps, workers=workers, quiet=True)
    lines = ["| variant | late force RMS [N] | late x2 RMS [m] | contact [%] | peak abs(tau) [N m] "
             "| nn cancels u, t>=10 s [%] | coverage [%] | final beta_hat [N m] | status |",
             "|---|---|---|---|---|---|---|---|---|"]
    for (label, _), m in zip(rows, ms, strict=True):
        lines.append(f"| {label} | {m['force_rms_late']:.4g} | {m['x2_rms_late']:.3g} "
                     f"| {100 * m['contact_fraction']:.1f} "
                     f"| {m['tau_peak']:.4g} | {100 * m['nn_share']:.1f} | {100 * m['coverage']:.1f} "
                     f"| {m['beta_hat']:.4g} | {m['status']} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--plant", default="mujoco", choices=("mujoco", "ideal"))
    ap.add_argument("--workers", type=int, default=None)
    a = ap.parse_args()
    print(f"plant = {a.plant}, 15 s, T_d = 80 N m, friction on, mass_scale 1\n")
    print(table(a.plant, a.workers))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
