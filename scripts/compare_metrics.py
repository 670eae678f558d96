"""The metrics of this checkout against another's, episode by episode: what a change to the
per-step path moved, and by how much.

    python scripts/compare_metrics.py --baseline OLD/src [--json FILE]

Runs 48 episodes of 15 s (both presets, both plants, every controller, every fault of the
README's table, sensor noise 0.5 N, the RK4 and implicitfast integrators) here and, in a
fresh interpreter, with the package in OLD/src (a worktree of another commit), then
prints per episode the largest relative difference over every metric (and which metric),
largest first. Only ``hfpc.presets.preset`` and ``hfpc.sim.episode.run_episode`` are used,
which every version has.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

FAULTS: dict[str, dict[str, float]] = {
    "dropout": dict(dropout_start=5.0, dropout_end=7.0),
    "spikes": dict(spike_amplitude=200.0, spike_period=1.0),
    "contact loss": dict(retract_distance=0.05, retract_start=5.0, retract_end=7.0),
    "saturation": dict(tau_limit=300.0),
    "stiffness step": dict(stiffness_step=3e4, stiffness_step_time=5.0),
    "noise": dict(sensor_noise=0.5),
}
CONTROLLERS = ("paper", "model", "model+nn", "model+bound", "raibert-craig")


def cases() -> dict[str, tuple[str, dict[str, Any]]]:
    """name -> (preset, overrides)."""
    out: dict[str, tuple[str, dict[str, Any]]] = {}
    for p in ("paper", "learning"):
        for plant in ("mujoco", "ideal"):
            for c in CONTROLLERS:
                out[f"{p}/{plant}/{c}"] = (p, {"plant": plant, "controller": c})
            for f, over in FAULTS.items():
                out[f"{p}/{plant}/fault:{f}"] = (p, {"plant": plant, **over})
        for integrator in ("RK4", "implicitfast"):
            out[f"{p}/mujoco/{integrator}"] = (p, {"integrator": integrator})
    return out


def measure(out: Path) -> None:
    """Every case's metrics (NaN as the string "nan") into ``out`` as JSON."""
    from hfpc.presets import preset
    from hfpc.sim.episode import run_episode

    result = {}
    for name, (p, over) in cases().items():
        m = run_episode(preset(p).with_overrides(over), record=False).metrics.to_dict()
        result[name] = {k: "nan" if isinstance(v, float) and math.isnan(v) else v for k, v in m.items()}
    out.write_text(json.dumps(result))


def difference(a: dict[str, Any], b: dict[str, Any]) -> tuple[float, str]:
    """(largest relative difference, its metric) between two metrics records."""
    worst, which = 0.0, ""
    for k, va in a.items():
        vb = b[k]
        if k == "reason" or va == vb:
            continue
        if isinstance(va, str) or isinstance(vb, str):
            return math.inf, f"{k}: {va} / {vb}"
        d = abs(va - vb) / max(abs(va), 1e-300)
        if d > worst:
            worst, which = d, k
    return worst, which


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", type=Path, required=True, metavar="OLD_SRC")
    ap.add_argument("--json", type=Path, default=None, help="also write both sets of metrics here")
    ap.add_argument("--measure", type=Path, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.measure is not None:
        measure(args.measure)
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        here, there = Path(tmp) / "here.json", Path(tmp) / "there.json"
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        child = [sys.executable, __file__, "--baseline", str(args.baseline), "--measure"]
        subprocess.run([*child, str(there)], check=True, env={**env, "PYTHONPATH": str(args.baseline)})
        subprocess.run([*child, str(here)], check=True)
        old, new = json.loads(there.read_text()), json.loads(here.read_text())
    rows = sorted(((*difference(old[c], new[c]), c) for c in old), reverse=True)
    print("| episode | largest relative difference | in | late F RMS, baseline / here [N] |")
    print("|---|---:|---|---|")
    for d, which, c in rows:
        print(f"| {c} | {d:.3g} | {which} | {old[c]['force_rms_late']} / {new[c]['force_rms_late']} |")
    within = sum(d <= 1e-9 for d, _w, _c in rows)
    print(f"\n{within} of {len(rows)} episodes agree to 1e-9 relative in every metric")
    if args.json is not None:
        args.json.write_text(json.dumps({"baseline": old, "here": new}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
