"""Each of the learning preset's deviations, measured one change at a time where it matters.

    python scripts/learning_effect.py [--workers 2]

One Markdown table (MuJoCo, 15 s, T_d = 80 N m at 2 rad/s, friction; late = t >= 2 s): the
``learning`` preset, then ``learning`` with one deviation set back to the paper's value, for
each deviation, then the sized network alone (the deviations of ``presets.SIZED`` and
Gamma_W = 1e4, none of the robust-adaptive ones) and Raibert-Craig. Each column is one
condition of the learning preset's box; each cell is the late force RMS [N], marked ``!``
where the episode's tracking verdict is degraded or failed and ``x`` where it did not
complete. The ``learning`` row is within every column's target (the header's).
"""

from __future__ import annotations

import argparse
from typing import Any

from hfpc.presets import LEARNING, preset
from hfpc.scenario import Scenario
from hfpc.sim.sweep import EpisodeSpec, run_parallel
from learning_ablation import SIZED_LAW
from tables import num

CONDITIONS: tuple[tuple[str, dict[str, Any], float], ...] = (
    ("paper point", {}, 0.05),
    ("wall 2e5, told", {"wall_stiffness": 2e5, "nominal_stiffness": 2e5}, 0.1),
    ("wall 2e5, not told", {"wall_stiffness": 2e5}, 0.1),
    ("wall 1e3, not told", {"wall_stiffness": 1e3}, 0.1),
    ("noise 1 N", {"sensor_noise": 1.0}, 0.4),
    ("T_d 160 N m, 5 rad/s", {"disturbance": 160.0, "disturbance_freq": 5.0}, 0.1),
    ("mass_scale 0.3", {"mass_scale": 0.3}, 0.1),
    ("mass_scale 2", {"mass_scale": 2.0}, 0.1),
    ("dt 2 ms", {"dt": 0.002}, 0.1),
)
"""(label, overrides, the learning preset's target there [N])."""


def laws() -> list[tuple[str, Scenario]]:
    from hfpc.sim.build import paper_law

    learning = preset("learning")
    paper = Scenario()
    derived = paper_law(learning).gains.gamma_w
    rows = [("**learning**", learning)]
    for k in LEARNING:
        back: dict[str, Any] = {k: getattr(paper, k)}
        note = ""
        if k == "gamma_w_dt":  # Gamma_W back to the paper's fixed value
            back["gamma_w"] = paper.gamma_w
        if k == "rbf_centres":  # random centres give no path activations to derive Gamma_W from
            back.update(gamma_w_dt=0.0, gamma_w=derived)
            note = f", Gamma_W kept at {derived:.3g}"
        rows.append((f"without `{k}` ({num(LEARNING[k])} -> {num(getattr(paper, k))}{note})",
                     learning.with_overrides(back)))
    rows.append(("the sized network alone", paper.with_overrides(SIZED_LAW)))
    rows.append(("raibert-craig", paper.with_overrides({"controller": "raibert-craig"})))
    return rows


def cell(m: dict[str, Any]) -> str:
    if m["status"] != "completed":
        return f"x {m['status']}"
    mark = "! " if m["tracking"] in ("degraded", "failed") else ""
    return f"{mark}{m['force_rms_late']:.3g}"


def table(workers: int | None = None) -> str:
    rows = laws()
    specs = []
    for i, (_label, s) in enumerate(rows):
        for j, (_c, over, _t) in enumerate(CONDITIONS):
            specs.append(EpisodeSpec(i * len(CONDITIONS) + j, (), "-", s.controller, s.with_overrides(over)))
    ms = run_parallel(specs, workers=workers, quiet=True)
    head = ["law"] + [f"{c} (<= {t:g})" for c, _o, t in CONDITIONS]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for i, (label, _s) in enumerate(rows):
        cells = [cell(ms[i * len(CONDITIONS) + j]) for j in range(len(CONDITIONS))]
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--workers", type=int, default=None)
    a = ap.parse_args()
    print("late force RMS [N], MuJoCo, 15 s, T_d = 80 N m at 2 rad/s, friction; ! = tracked poorly\n")
    print(table(a.workers))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
