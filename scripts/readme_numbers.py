"""The README's result tables, regenerated from the runs they name.

    PYTHONPATH=src python scripts/readme_numbers.py [--section paper|controllers|faults|all]
                                                    [--check README.md]

Each table is printed as it appears in README.md; ``--check`` exits 1, naming
the tables, if any printed table is not in the file verbatim. The paper run on
both plants and the controller table are deterministic and cheap (15 s
episodes, well under a second each), so a test checks them against the README
on every CI run; the rest is for a person to re-run.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from hfpc.presets import preset
from hfpc.sim.episode import run_episode
from hfpc.sim.metrics import Metrics


def metrics(name: str, **over: object) -> Metrics:
    """The metrics of preset ``name`` with ``over`` (15 s unless overridden)."""
    return run_episode(preset(name).with_overrides(dict(over)), record=False).metrics


def paper_table() -> str:
    """The literal paper preset on MuJoCo and on the ideal plant (`hfpc run paper [--plant ideal]`)."""
    mj, ideal = metrics("paper"), metrics("paper", plant="ideal")
    rows = [
        ("force error RMS, whole run / t >= 2 s", lambda m: f"{m.force_rms:.2f} / {m.force_rms_late:.2f} N"),
        ("force error max, t >= 2 s", lambda m: f"{m.force_max_late:.2f} N"),
        ("x2 error RMS, t >= 2 s", lambda m: f"{1e3 * m.x2_rms_late:.2f} mm"),
        ("x2 error max, t >= 2 s", lambda m: f"{1e3 * m.x2_max_late:.2f} mm"),
        ("time in contact", lambda m: f"{100 * m.contact_fraction:.1f} %"),
        ("peak torque", lambda m: f"{m.tau_peak:.1f} N m"),
        ("final beta^ / \\|W^\\| / max zeta_i",
         lambda m: f"{m.beta_hat:.2f} N m / {m.w_norm:.0e} / {m.zeta_max:.0e}"),
    ]  # fmt: skip
    return _table(["metric (15 s)", "MuJoCo", "ideal plant"], [[k, f(mj), f(ideal)] for k, f in rows])


CONTROLLERS = ("paper", "model", "model+nn", "model+bound", "raibert-craig")


def controller_table() -> str:
    """Every controller on the paper preset, and the learning preset, MuJoCo, 15 s
    (`hfpc sweep --controllers paper,model,model+nn,model+bound,raibert-craig` and
    `hfpc run learning`)."""
    rows = [(c, metrics("paper", controller=c)) for c in CONTROLLERS]
    rows.append(("learning (preset)", metrics("learning")))
    body = []
    for label, m in rows:
        beta = "-" if label == "raibert-craig" else f"{m.beta_hat:.1f}"
        body.append([
            label, f"{m.force_rms_late:.3g} / {m.force_max_late:.3g}", f"{m.x2_rms_late:.2e}",
            f"{100 * m.contact_fraction:.1f} %", f"{m.tau_peak:.1f}", beta,
        ])  # fmt: skip
    head = ["controller", "late force RMS / max [N]", "late x2 RMS [m]", "contact", "peak \\|tau\\| [N m]",
            "final beta^ [N m]"]  # fmt: skip
    return _table(head, body)


FAULTS: tuple[tuple[str, dict[str, float]], ...] = (
    ("none", {}),
    ("dropout (`--dropout-start 5 --dropout-end 7`)", {"dropout_start": 5.0, "dropout_end": 7.0}),
    ("spikes (`--spike-amplitude 200 --spike-period 1`)", {"spike_amplitude": 200.0, "spike_period": 1.0}),
    ("contact loss (`--retract-distance 0.05 --retract-start 5 --retract-end 7`)",
     {"retract_distance": 0.05, "retract_start": 5.0, "retract_end": 7.0}),
    ("saturation (`--tau-limit 300`)", {"tau_limit": 300.0}),
    ("stiffness step (`--stiffness-step 3e4 --stiffness-step-time 5`)",
     {"stiffness_step": 3e4, "stiffness_step_time": 5.0}),
)  # fmt: skip


def faults_table() -> str:
    """The paper preset plus one fault each, MuJoCo, 15 s (`hfpc run paper FLAGS`)."""
    body = []
    for label, over in FAULTS:
        m = metrics("paper", **over)
        body.append([label, f"{m.force_rms_late:.2f} / {m.force_max_late:.1f}", f"{m.x2_rms_late:.2e}",
                     f"{100 * m.contact_fraction:.1f} %", f"{m.tau_peak:.1f}", m.status])  # fmt: skip
    head = ["fault (flags)", "late F RMS / max [N]", "late x2 RMS [m]", "contact", "peak \\|tau\\| [N m]",
            "status"]  # fmt: skip
    return _table(head, body)


def _table(head: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


SECTIONS: dict[str, Callable[[], str]] = {
    "paper": paper_table,
    "controllers": controller_table,
    "faults": faults_table,
}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--section", choices=[*SECTIONS, "all"], default="all")
    ap.add_argument("--check", type=Path, default=None, metavar="README.md",
                    help="exit 1 unless every printed table is in this file verbatim")
    args = ap.parse_args(argv)
    names = list(SECTIONS) if args.section == "all" else [args.section]
    text = args.check.read_text() if args.check is not None else ""
    missing = []
    for name in names:
        table = SECTIONS[name]()
        print(f"## {name}\n\n{table}")
        if args.check is not None and table not in text:
            missing.append(name)
    if missing:
        print(f"not in {args.check} verbatim: {', '.join(missing)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
