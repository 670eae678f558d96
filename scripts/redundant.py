"""The paper's theorem on the redundant three-link arm: its three claims measured, and the
redundancy references compared.

    python scripts/redundant.py [--claims] [--references]

The theorem of the paper says three errors converge under its law: the force error F - F_s,
the position error along the wall P- x~ (here x2 - x2s), and the redundant velocity error
H- (dq - dq_s). On a square arm H- = 0 and the third claim says nothing; on the three-link
arm (models/arm3.xml) it is a claim about the self-motion. ``--claims`` measures the three
over t >= 2 s on both plants, over 15 s and 150 s, with the paper's literal gains, the
``learning`` preset's as they are and as the ``redundant`` preset adapts them, with the
paper's T_d (80 N m at 2 rad/s) and without it, dq_s = 0;
each claim is said to hold when its RMS is within the ``redundant`` preset's targets
(CLAIM_LIMITS). ``--references`` compares dq_s = 0 (hold) with the two secondary measures
the law can descend (centre, orient) on the ``redundant`` preset, MuJoCo, 15 s.

Both print Markdown tables (``scripts/tables.py`` puts them in docs/redundant.md and
README.md).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Any

CLAIM_LIMITS = (("force", 0.1, "N"), ("x2", 1e-4, "m"), ("null", 1e-3, "rad/s"))
"""(claim, the RMS over t >= 2 s within which it is said to hold, unit): the targets the
``redundant`` preset is built to (0.5 % of the mean force, 0.1 mm, 1 mrad/s)."""

SCENE3 = "models/scene3.xml"
"""The three-link scene, as a user in the repository names it."""

CLAIM_RUNS: tuple[tuple[str, str], ...] = tuple(
    (label, f"hfpc run {preset}{model} --plant {plant}{td}{horizon}")
    for plant in ("mujoco", "ideal")
    for preset, model, label in (("paper", f" --model {SCENE3}", "paper (literal)"),
                                 ("learning", f" --model {SCENE3}", "learning (two-link settings)"),
                                 ("redundant", "", "redundant"))
    for td in ("", " --disturbance 0")
    for horizon in ("", " --duration 150")
)
"""(gains label, command) of each claims row."""

REFERENCE_RUNS: tuple[tuple[str, str], ...] = (
    ("hold (dq_s = 0)", "hfpc run redundant"),
    ("centre, k_c = 1 1/s", "hfpc run redundant --redundancy centre"),
    ("orient, k_c = 1 1/s", "hfpc run redundant --redundancy orient"),
    ("orient, k_c = 10 1/s", "hfpc run redundant --redundancy orient --centring-gain 10"),
)
"""(dq_s, command) of each row of the references' comparison."""


def metrics(command: str) -> Any:
    """The Metrics of ``hfpc run ...`` through the CLI's parser (no log, no figures)."""
    import shlex

    from hfpc.cli import build_parser
    from hfpc.cli.common import scenario_from_args
    from hfpc.sim.episode import run_episode

    args = build_parser().parse_args(shlex.split(command)[1:])
    return run_episode(scenario_from_args(args, args.preset), record=False).metrics


def claim_marks(m: Any) -> list[str]:
    """Each claim's late RMS and whether it holds, in words (a diverged run holds none)."""
    values = (m.force_rms_late, m.x2_rms_late, m.null_rms_late)
    out = []
    for (_name, limit, unit), v in zip(CLAIM_LIMITS, values, strict=True):
        held = m.status == "completed" and v <= limit
        out.append(f"{v:.3g} {unit}: {'holds' if held else '**fails**'}")
    return out


def md(head: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    return "\n".join(lines + ["| " + " | ".join(r) + " |" for r in rows]) + "\n"


def claims_table() -> str:
    """The three claims, one row per plant, gains, T_d and horizon."""
    rows = []
    for label, command in CLAIM_RUNS:
        m = metrics(command)
        plant = "MuJoCo" if "mujoco" in command else "ideal"
        td = "off" if "--disturbance 0" in command else "on"
        horizon = "150 s" if "--duration 150" in command else "15 s"
        rows.append([plant, label, td, horizon, *claim_marks(m), m.status])
    limits = ", ".join(f"{limit:g} {unit}" for _n, limit, unit in CLAIM_LIMITS)
    return md(["plant", "gains", "T_d", "horizon", "F - F_s RMS", "P- x~ (x2) RMS",
               "\\|H- (dq - dq_s)\\| RMS", "status"], rows) + (
        f"\nRMS over t >= 2 s; a claim holds within {limits} (the `redundant` preset's targets).\n")


def references_table() -> str:
    """hold, centre and orient on the redundant preset: the secondary measures and the claims."""
    rows = []
    base = None
    for label, command in REFERENCE_RUNS:
        m = metrics(command)
        base = base or m
        tool, centring = m.tool_angle_rms_late, m.centring_late
        rows.append([label, f"{tool:.3g} rad ({tool / base.tool_angle_rms_late:.2g}x)",
                     f"{centring:.4g} rad^2 ({centring / base.centring_late:.3g}x)",
                     f"{m.force_rms_late:.3g} N", f"{1e3 * m.x2_rms_late:.3g} mm",
                     f"{m.null_rms_late:.3g} rad/s", f"`{command}`"])
    return md(["dq_s", "tool angle RMS (against hold)", "mean \\|q - q_c\\|^2 / 2 (against hold)",
               "F - F_s RMS", "x2 RMS", "\\|H- (dq - dq_s)\\| RMS", "command"], rows) + (
        "\nMuJoCo, 15 s, T_d on, over t >= 2 s.\n")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--claims", action="store_true", help="the theorem's three claims")
    parser.add_argument("--references", action="store_true", help="hold, centre and orient compared")
    args = parser.parse_args(argv)
    if args.claims or not args.references:
        print(claims_table())
    if args.references or not args.claims:
        print(references_table())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
