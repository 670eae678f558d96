"""Every table of README.md and docs/, each made by the runs it names: one registry.

    python scripts/tables.py --list                      # every table: cost, where it stands, its runs
    python scripts/tables.py --check [--cost C] [NAME]   # regenerate and compare; exit 1 on a difference
    python scripts/tables.py --write [--cost C] [NAME]   # regenerate in place

A table stands in the Markdown between ``<!-- table: NAME -->`` and ``<!-- /table -->``;
the generator writes everything in between: the table, then the line naming the command
that regenerates it and the runs its numbers come from. ``tests/test_tables.py`` keeps
every Markdown table of README.md and docs/ inside such a block.

Costs (``--cost`` selects one class and the classes below it; the default is ``full``):

- ``static``: read from declarations (the scenario's parameters, the log's fields, the
  presets), no episode; a test checks them.
- ``cheap``: a few 15 s episodes, seconds in all; CI checks them.
- ``full``: the sweeps and long runs behind the learning preset's evidence, minutes on
  2 cores; ``--check`` with no ``--cost`` runs these too.
- ``bench`` and ``mutmut`` are never compared: the benchmark's times depend on the machine
  and its neighbours, and the mutation scores need a ``mutmut run`` of an hour or more.
  ``--write bench`` runs ``scripts/bench.py``; ``--write mutation`` reads the ``mutmut
  results`` of the folder it runs in.

Every run goes through the CLI's own parser: a table's command line is what it runs.
"""

from __future__ import annotations

import argparse
import difflib
import functools
import math
import re
import shlex
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "scripts"))  # the sibling scripts that hold a table's own logic

COSTS = ("static", "cheap", "full", "bench", "mutmut")
"""Cost classes, cheapest first; ``bench`` and ``mutmut`` are never part of ``--check``."""
CHECKED = ("static", "cheap", "full")


@dataclass(frozen=True)
class Table:
    """One generated table: its name (the marker's), cost class, the runs a user can repeat
    to get its numbers, and the function that makes the Markdown table."""

    name: str
    cost: str
    runs: tuple[str, ...]
    make: Callable[[], str]

    def block(self) -> str:
        """What stands between the markers: the table and the command line under it."""
        runs = "; ".join(f"`{r}`" for r in self.runs)
        source = "from the declarations in" if self.cost == "static" else "from"
        return (f"{self.make()}\n<sub>Made by `python scripts/tables.py --write {self.name}` "
                f"({self.cost}) {source} {runs}.</sub>\n")


# --- runs, through the CLI's parser ----------------------------------------------------------


def _args(command: str) -> argparse.Namespace:
    from hfpc.cli import build_parser

    words = shlex.split(command)
    assert words[0] == "hfpc", command
    return build_parser().parse_args(words[1:])


@functools.cache
def run(command: str) -> Any:
    """The Metrics of ``hfpc run PRESET [FLAGS]`` (no log, no figures)."""
    from hfpc.cli.common import scenario_from_args
    from hfpc.sim.episode import run_episode

    args = _args(command)
    assert args.command == "run", command
    return run_episode(scenario_from_args(args, args.preset), record=False).metrics


@functools.cache
def sweep(command: str) -> tuple[dict[str, Any], ...]:
    """The rows of ``hfpc sweep ...`` (as its results.csv holds them; nothing is written)."""
    from hfpc.sim.sweep import parse_controllers, parse_grid, parse_presets, parse_set, run_sweep

    args = _args(command)
    assert args.command == "sweep", command
    overrides: dict[str, Any] = dict(parse_set(s) for s in args.set)
    if args.duration is not None:
        overrides["duration"] = args.duration
    result = run_sweep(overrides, [parse_grid(g) for g in args.grid], parse_presets(args.preset),
                       parse_controllers(args.controllers), quiet=True)
    return tuple(result.table)


def pick(rows: Sequence[dict[str, Any]], **where: Any) -> dict[str, Any]:
    """The one row whose fields equal ``where`` (grid values compared as numbers)."""
    found = [r for r in rows if all(_same(r[k], v) for k, v in where.items())]
    assert len(found) == 1, (where, len(found))
    return found[0]


def _same(a: Any, b: Any) -> bool:
    return math.isclose(a, b) if isinstance(a, float) and isinstance(b, (int, float)) else a == b


def md(head: Sequence[str], rows: Sequence[Sequence[str]], align: str = "---") -> str:
    lines = ["| " + " | ".join(head) + " |", "|" + f"{align}|" * len(head)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def num(v: Any) -> str:
    """A parameter value as the docs write it: 1e4 for 10000.0, 15 for 15.0."""
    if isinstance(v, float) and v != 0 and abs(v) >= 1e4 and f"{v:.0e}" == f"{v:.1e}".replace(".0", ""):
        return f"{v:.0e}".replace("e+0", "e")
    return f"{v:g}" if isinstance(v, float) else str(v)


def shown(key: str, v: Any) -> str:
    """A preset's value as the docs write it: a model file as the repository names it."""
    if key == "model":
        from hfpc.model.files import MODELS

        return f"models/{Path(v).relative_to(MODELS)}"
    return num(v)


def share(m: Any) -> str:
    return f"{100 * m.nn_share:.1f} %" if hasattr(m, "nn_share") else f"{100 * m['nn_share']:.1f} %"


# --- static: the declarations ------------------------------------------------------------------


def params_table() -> str:
    from hfpc.scenario import markdown_table

    return markdown_table()


def state_fields_table() -> str:
    from hfpc.sim.record import FIELDS

    rows = [[str(f.number), f"`{f.name}`" + (" (n)" if f.per_joint else f" ({f.size})" if f.size > 1 else ""),
             f.unit, f.meaning.replace("|", "\\|")] for f in FIELDS]
    return md(["#", "field", "unit", "meaning"], rows)


def learning_deviations_table() -> str:
    from hfpc.presets import LEARNING, REASONS
    from hfpc.scenario import Scenario

    paper = Scenario()
    rows = [[f"`{k}`", num(getattr(paper, k)), num(v), REASONS[k].replace("|", "\\|")]
            for k, v in LEARNING.items()]
    return md(["parameter", "`paper`", "`learning`", "why"], rows)


def redundant_deviations_table() -> str:
    from hfpc.presets import LEARNING, REDUNDANT, REDUNDANT_REASONS
    from hfpc.scenario import Scenario

    learning = Scenario(**LEARNING)
    rows = [[f"`{k}`", shown(k, getattr(learning, k)), shown(k, v), REDUNDANT_REASONS[k].replace("|", "\\|")]
            for k, v in REDUNDANT.items()]
    return md(["parameter", "`learning`", "`redundant`", "why"], rows)


def redundant_claims_table() -> str:
    import redundant

    return redundant.claims_table()


def redundant_references_table() -> str:
    import redundant

    return redundant.references_table()


def verdict_thresholds_table() -> str:
    from hfpc.scenario import PARAMS, Scenario

    default = Scenario()
    rows = [[f"`{k}`", num(getattr(default, k)), f"[{num(p.lo)}, {num(p.hi)}]",
             p.help.removeprefix("verdict: ").replace("|", "\\|")] for k, p in PARAMS.items()
            if k.startswith("verdict_")]
    return md(["parameter", "default", "allowed", "meaning"], rows)


# --- cheap: a few 15 s episodes ----------------------------------------------------------------

PAPER_RUNS = ("hfpc run paper", "hfpc run paper --plant ideal")


def paper_table() -> str:
    mj, ideal = (run(c) for c in PAPER_RUNS)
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
    return md(["metric (15 s)", "MuJoCo", "ideal plant"], [[k, f(mj), f(ideal)] for k, f in rows])


def preset_runs() -> tuple[str, ...]:
    from hfpc.presets import PRESETS

    return tuple(f"hfpc run {name}" for name in PRESETS)


def presets_table() -> str:
    from hfpc.presets import PRESETS

    paper = PRESETS["paper"]
    rows = []
    for name, s in PRESETS.items():
        changed = [f"{k} = {shown(k, getattr(s, k))}" for k in type(s).__dataclass_fields__
                   if k != "name" and getattr(s, k) != getattr(paper, k)]
        rows.append([f"`{name}`", ", ".join(changed) or "none: Section 5 literally",
                     f"{run(f'hfpc run {name}').force_rms_late:.4g}", f"`hfpc run {name}`"])
    return md(["preset", "deviations from `paper`", "late force RMS, MuJoCo, 15 s [N]", "command"], rows)


CONTROLLERS = ("paper", "model", "model+nn", "model+bound", "raibert-craig")
CONTROLLER_SWEEP = f"hfpc sweep --controllers {','.join(CONTROLLERS)}"


def controllers_table() -> str:
    by = {r["controller"]: r for r in sweep(CONTROLLER_SWEEP)}
    learning = run("hfpc run learning").to_dict()
    rows = [(c, by[c]) for c in CONTROLLERS] + [("learning (preset)", learning)]
    body = []
    for label, m in rows:
        beta = "-" if label == "raibert-craig" else f"{m['beta_hat']:.1f}"
        body.append([
            label, f"{m['force_rms_late']:.3g} / {m['force_max_late']:.3g}", f"{m['x2_rms_late']:.2e}",
            f"{100 * m['contact_fraction']:.1f} %", f"{m['tau_peak']:.1f}", beta,
        ])  # fmt: skip
    head = ["controller", "late force RMS / max [N]", "late x2 RMS [m]", "contact", "peak \\|tau\\| [N m]",
            "final beta^ [N m]"]  # fmt: skip
    return md(head, body)


FAULTS = (
    ("none", ""),
    ("dropout", "--dropout-start 5 --dropout-end 7"),
    ("spikes", "--spike-amplitude 200 --spike-period 1"),
    ("contact loss", "--retract-distance 0.05 --retract-start 5 --retract-end 7"),
    ("saturation", "--tau-limit 300"),
    ("stiffness step", "--stiffness-step 3e4 --stiffness-step-time 5"),
)


def faults_table() -> str:
    body = []
    for label, flags in FAULTS:
        m = run(f"hfpc run paper {flags}".strip())
        label = f"{label} (`{flags}`)" if flags else label
        body.append([label, f"{m.force_rms_late:.2f} / {m.force_max_late:.1f}",
                     f"{m.x2_rms_late:.2e}", f"{100 * m.contact_fraction:.1f} %", f"{m.tau_peak:.1f}",
                     m.status])  # fmt: skip
    head = ["fault (flags)", "late F RMS / max [N]", "late x2 RMS [m]", "contact", "peak \\|tau\\| [N m]",
            "status"]  # fmt: skip
    return md(head, body)


# --- full: the learning preset's evidence ------------------------------------------------------


def is_learning(field: str, value: float) -> bool:
    """Whether ``value`` is the learning preset's ``field``: its row or cell is bold."""
    from hfpc.presets import PRESETS

    return _same(getattr(PRESETS["learning"], field), value)


def bold(text: str, on: bool) -> str:
    return f"**{text}**" if on else text


def poorly(r: dict[str, Any]) -> str:
    """A sweep row's late force RMS, marked ! when it tracked poorly and x when it did not complete."""
    if r["status"] != "completed":
        return f"x {r['status']}"
    return ("! " if r["tracking"] in ("degraded", "failed") else "") + f"{r['force_rms_late']:.3g}"


def map_table(name: str) -> str:
    import validity_map

    m = validity_map.MAPS[name]
    rows = validity_map.rows_of(m, sweep)
    validity_map.figure(m, rows, ROOT / "docs" / "figures" / f"map_{name}.png")
    return validity_map.summary(m, rows)


def map_runs(name: str) -> tuple[str, ...]:
    import validity_map

    return validity_map.commands(validity_map.MAPS[name])


@functools.cache
def horizon_results() -> Any:
    import long_horizon

    results = long_horizon.runs(long_horizon.DURATION)
    long_horizon.figure(results, ROOT / "docs" / "figures" / "long_horizon.png")
    return results


def horizon_table() -> str:
    import long_horizon

    return long_horizon.table(horizon_results(), long_horizon.DURATION)


HOLDS = (
    "hfpc run learning",
    "hfpc run learning --plant ideal",
    "hfpc sweep --preset learning --grid mass_scale=0.3,0.5,0.8,1.2,1.5,2",
    "hfpc sweep --preset learning --grid payload=1,5",
    "hfpc sweep --preset learning --grid dt=0.0005,0.002",
    "hfpc sweep --preset learning --grid integrator=RK4,implicit,implicitfast",
    "hfpc sweep --preset learning --grid force_freq=0.5,2 --grid force_amp=0.2,0.8",
    "hfpc sweep --preset learning --grid force_mean=5,50",
)
"""What held before the robust-adaptive modifications and must still hold: <= 0.05 N at the
paper point on both plants, <= 0.1 N elsewhere."""


def targets_table() -> str:
    import long_horizon
    import validity_map as vm

    def mine(name: str) -> list[dict[str, Any]]:
        return [r for r in vm.rows_of(vm.MAPS[name], sweep) if (r["preset"], r["controller"]) == vm.LAWS[0]]

    def yes(ok: bool) -> str:
        return "yes" if ok else "**no**"

    def worst(rows: Sequence[dict[str, Any]]) -> float:
        return max(r["force_rms_late"] if r["status"] == "completed" else math.inf for r in rows)

    body = []
    walls = mine("wall")
    told = [r for r in walls if _same(r["wall_stiffness"], r["nominal_stiffness"])]
    untold = [r for r in walls if _same(r["nominal_stiffness"], 1e4)]
    for label, rows in (("told (nominal = wall)", told), ("not told (nominal 1e4)", untold),
                        ("any nominal 1e3-2e5", walls)):
        w = worst(rows)
        body.append([f"walls 1e3-2e5 N/m, {label}: <= 0.1 N (stretch 0.05 N)", f"largest {w:.3g} N",
                     "`map-wall`", f"{yes(w <= 0.1)} (stretch {yes(w <= 0.05)})"])
    noise = mine("noise")
    rc_rows = [r for r in vm.rows_of(vm.MAPS["noise"], sweep) if (r["preset"], r["controller"]) == vm.LAWS[1]]
    for level, target in vm.NOISE_TARGET.items():
        if level == 0.0:
            continue
        here = [r for r in noise if _same(r["sensor_noise"], level)]
        rc = min(r["force_rms_late"] for r in rc_rows if _same(r["sensor_noise"], level))
        w = worst(here)
        body.append([f"sensor noise {level:g} N, seeds 0-4: <= {target:g} N, below Raibert-Craig",
                     f"largest {w:.3g} N; Raibert-Craig's smallest {rc:.3g} N", "`map-noise`",
                     yes(w <= target and w < rc)])
    td = worst(mine("disturbance"))
    body.append(["T_d up to 160 N m and 5 rad/s: <= 0.1 N", f"largest {td:.3g} N", "`map-disturbance`",
                 yes(td <= 0.1)])
    for r in horizon_results()[:2]:
        t, e, wn, m = r["t"], r["e"], r["w"], r["metrics"]
        windows = long_horizon.window_rms(t, e, long_horizon.DURATION)
        ratio = m.force_max_late / m.force_rms_late
        i30 = int(np.searchsorted(t, long_horizon.WINDOW))
        body.append([f"{long_horizon.DURATION:g} s, {r['label']}: every 30 s window <= 0.1 N, late max "
                     "<= 10x late RMS, \\|W^\\| bounded",
                     f"windows from 2 s {min(windows):.3g}-{max(windows):.3g} N; max / RMS {ratio:.3g}; "
                     f"\\|W^\\| {wn[i30]:.3g} at 30 s, {wn[i30:].max():.3g} at most after", "`horizon`",
                     yes(max(windows) <= 0.1 and ratio <= 10 and wn[i30:].max() <= 3 * wn[i30])])
    paper_point = run("hfpc run learning").force_rms_late
    ideal = run("hfpc run learning --plant ideal").force_rms_late
    body.append(["the paper point: <= 0.05 N", f"{paper_point:.3g} N (MuJoCo), {ideal:.3g} N (ideal plant)",
                 "`hfpc run learning [--plant ideal]`", yes(max(paper_point, ideal) <= 0.05)])
    for cmd in HOLDS[2:]:
        rows = sweep(cmd)
        w = worst(rows)
        axis = cmd.split("--grid ", 1)[1]
        body.append([f"{axis}: <= 0.1 N", f"largest {w:.3g} N", f"`{cmd}`", yes(w <= 0.1)])
    judged = [r for name in vm.MAPS for r in vm.rows_of(vm.MAPS[name], sweep)]
    wrong_ok = [r for r in judged if r["tracking"] == "ok" and r["status"] == "completed"
                and r["force_rms_late"] > 0.1 * r["force_ref_late"]]
    false_alarm = [r for r in judged if (r["preset"], r["controller"]) == vm.LAWS[0]
                   and r["tracking"] != "ok" and r["force_rms_late"] <= 0.1]
    body.append(["the verdict: no `ok` above 10 % of the mean force; no alarm on a learning run within its "
                 "target", f"{len(wrong_ok)} such `ok` and {len(false_alarm)} such alarms in the "
                 f"{len(judged)} episodes of the three maps", "the maps",
                 yes(not wrong_ok and not false_alarm)])
    peak = max(r["tau_peak"] for name in vm.MAPS for r in mine(name))
    body.append(["(kept from before) peak abs(tau) <= 1000 N m", f"{peak:.0f} N m at most over the maps: the "
                 "first steps, where F_s(0) = 20 N meets F = 0 and K_d is 3.4x the paper's", "the maps",
                 yes(peak <= 1000)])
    return md(["target (MuJoCo, 15 s unless stated, T_d 80 N m at 2 rad/s, friction)", "measured", "from",
               "met?"], body)


def target_runs() -> tuple[str, ...]:
    maps = (c for n in ("wall", "noise", "disturbance") for c in map_runs(n))
    return (*maps, "python scripts/long_horizon.py", *HOLDS)


RANDOM_SWEEP = ("hfpc sweep --preset learning --controllers paper --set rbf_centres=reference-random "
                "--grid seed=0,1,2,3,4 --grid mass_scale=0.6,1.0")


def reference_random_table() -> str:
    rows = sweep(RANDOM_SWEEP)
    body = [[f"{mass:.1f}"] + [f"{pick(rows, seed=seed, mass_scale=mass)['force_rms_late']:.3g}"
                               for seed in range(5)] for mass in (0.6, 1.0)]  # fmt: skip
    return md(["mass_scale", "seed 0", "1", "2", "3", "4"], body)


GAINS, MASSES = ("0.3", "0.5", "0.7", "0.9", "1.1"), ("0.3", "0.6", "1.0", "2.0")
GAIN_SWEEP = (f"hfpc sweep --preset learning --controllers paper --grid gamma_w_dt={','.join(GAINS)} "
              f"--grid mass_scale={','.join(MASSES)}")
KDS = ("0.2", "0.3", "0.45", "0.6", "0.8")
KD_SWEEP = (f"hfpc sweep --preset learning --controllers paper --grid kd_dt={','.join(KDS)} "
            f"--grid mass_scale={','.join(MASSES)}")


def gain_table() -> str:
    rows = sweep(GAIN_SWEEP)
    body = [[bold(g, is_learning("gamma_w_dt", float(g)))]
            + [poorly(pick(rows, gamma_w_dt=float(g), mass_scale=float(m))) for m in MASSES] for g in GAINS]
    return md(["gamma_w_dt", *(f"mass {m}" for m in MASSES)], body)


def kd_table() -> str:
    rows = sweep(KD_SWEEP)
    body = [[bold(k, is_learning("kd_dt", float(k)))]
            + [poorly(pick(rows, kd_dt=float(k), mass_scale=float(m))) for m in MASSES] for k in KDS]
    return md(["kd_dt", *(f"mass {m}" for m in MASSES)], body)


SIGMAS, WIDTH_WALLS = ("0.2", "0.4", "0.8", "1.6", "3.2"), ("1e4", "2e5")
WIDTH_SWEEP = (f"hfpc sweep --preset learning --controllers paper --grid sigma={','.join(SIGMAS)} "
               f"--grid wall_stiffness={','.join(WIDTH_WALLS)} --grid mass_scale=0.3,1.0")


def width_table() -> str:
    rows = sweep(WIDTH_SWEEP)
    body = [[bold(sg, is_learning("sigma", float(sg)))]
            + [poorly(pick(rows, sigma=float(sg), wall_stiffness=float(w), mass_scale=m))
               for w in WIDTH_WALLS for m in (0.3, 1.0)] for sg in SIGMAS]  # fmt: skip
    return md(["sigma", "1e4 N/m, mass 0.3", "1e4 N/m, mass 1", "2e5 N/m, mass 0.3", "2e5 N/m, mass 1"], body)


ABLATION_CONTROLLERS = ("paper", "model", "model+nn", "model+bound", "raibert-craig")
ABLATION_SWEEP = ("hfpc sweep --preset learning --controllers " + ",".join(ABLATION_CONTROLLERS)
                  + " --grid mass_scale=0.6,0.8,1.0,1.2 --grid disturbance=0,80 --set plant={plant}")
SHARE_MIN_U = 1.0
"""Below this RMS of u [N m] (friction alone) the share of u cancelled is not shown."""


def ablation_table(plant: str) -> str:
    rows = sweep(ABLATION_SWEEP.format(plant=plant))
    body = []
    for td in (0.0, 80.0):
        for mass in (0.6, 0.8, 1.0, 1.2):
            cells = []
            for c in ABLATION_CONTROLLERS:
                r = pick(rows, mass_scale=mass, disturbance=td, controller=c)
                extra = ""
                if c in ("paper", "model+nn"):
                    extra = f"; {100 * r['nn_share']:.0f} %" if r["u_rms"] >= SHARE_MIN_U else "; -"
                cells.append(f"{r['force_rms_late']:.3g} ({r['tau_peak']:.0f}{extra})")
            body.append([f"{mass:.1f}", f"{td:g}", *cells])
    head = ["mass_scale", "T_d [N m]", "full law", "model", "model+nn", "model+bound", "raibert-craig"]
    return md(head, body)


def sizing_table() -> str:
    import learning_ablation

    return learning_ablation.table("mujoco")


def learning_effect_table() -> str:
    import learning_effect

    return learning_effect.table()


def loop_table(which: str) -> str:
    import loop_stability

    return {"sized": loop_stability.sized_table, "limits": loop_stability.limits_table,
            "learning": loop_stability.learning_table}[which]()


def improved_table() -> str:
    import ablation

    return ablation.table(15.0)


# --- never compared ----------------------------------------------------------------------------


def bench_table() -> str:
    import bench

    return bench.report(repeat=7)


def mutation_table() -> str:
    import mutation_scores

    return mutation_scores.table(mutation_scores.results(mutation_scores.MUTMUT)) + "\n"


TABLES: tuple[Table, ...] = (
    Table("params", "static", ("hfpc params",), params_table),
    Table("state-fields", "static", ("src/hfpc/sim/record.py",), state_fields_table),
    Table("learning-deviations", "static", ("src/hfpc/presets.py",), learning_deviations_table),
    Table("verdict-thresholds", "static", ("src/hfpc/scenario.py",), verdict_thresholds_table),
    Table("redundant-deviations", "static", ("src/hfpc/presets.py",), redundant_deviations_table),
    Table("paper", "cheap", PAPER_RUNS, paper_table),
    Table("presets", "cheap", preset_runs(), presets_table),
    Table("controllers", "cheap", (CONTROLLER_SWEEP, "hfpc run learning"), controllers_table),
    Table("faults", "cheap", tuple(f"hfpc run paper {f}".strip() for _, f in FAULTS), faults_table),
    Table("sizing", "full", ("python scripts/learning_ablation.py --plant mujoco",), sizing_table),
    Table("learning-effect", "full", ("python scripts/learning_effect.py",), learning_effect_table),
    Table("loop-sized", "full", ("python scripts/loop_stability.py",),
          functools.partial(loop_table, "sized")),
    Table("loop-limits", "full", ("python scripts/loop_stability.py",),
          functools.partial(loop_table, "limits")),
    Table("loop-learning", "full", ("python scripts/loop_stability.py",),
          functools.partial(loop_table, "learning")),
    *(Table(f"map-{n}", "full", map_runs(n), functools.partial(map_table, n))
      for n in ("wall", "noise", "disturbance")),
    Table("horizon", "full", ("python scripts/long_horizon.py",), horizon_table),
    Table("redundant-claims", "full", ("python scripts/redundant.py --claims",), redundant_claims_table),
    Table("redundant-references", "cheap", ("python scripts/redundant.py --references",),
          redundant_references_table),
    Table("targets", "full", target_runs(), targets_table),
    Table("reference-random", "full", (RANDOM_SWEEP,), reference_random_table),
    Table("gain", "full", (GAIN_SWEEP,), gain_table),
    Table("kd", "full", (KD_SWEEP,), kd_table),
    Table("width", "full", (WIDTH_SWEEP,), width_table),
    Table("ablation-mujoco", "full", (ABLATION_SWEEP.format(plant="mujoco"),),
          functools.partial(ablation_table, "mujoco")),
    Table("ablation-ideal", "full", (ABLATION_SWEEP.format(plant="ideal"),),
          functools.partial(ablation_table, "ideal")),
    Table("improved", "full", ("python scripts/ablation.py",), improved_table),
    Table("bench", "bench", ("python scripts/bench.py --repeat 7",), bench_table),
    Table("mutation", "mutmut", ("mutmut run --max-children 2", "python scripts/mutation_scores.py"),
          mutation_table),
)  # fmt: skip
BY_NAME = {t.name: t for t in TABLES}

# --- the Markdown blocks -----------------------------------------------------------------------

BLOCK = re.compile(r"(<!-- table: (?P<name>[a-z0-9-]+) -->\n)(?P<body>.*?)(<!-- /table -->)", re.S)


def markdown_files() -> list[Path]:
    """README.md and every page of docs/."""
    return [ROOT / "README.md", *sorted((ROOT / "docs").rglob("*.md"))]


def blocks(text: str) -> list[tuple[str, str]]:
    """(name, body) of each generated block in a Markdown text, in order."""
    return [(m["name"], m["body"]) for m in BLOCK.finditer(text)]


def replace(text: str, name: str, body: str) -> str:
    """``text`` with the body of every block named ``name`` set to ``body``."""
    return BLOCK.sub(lambda m: m[1] + body + m[4] if m["name"] == name else m[0], text)


def where() -> dict[str, list[Path]]:
    """The files each table stands in."""
    out: dict[str, list[Path]] = {t.name: [] for t in TABLES}
    for path in markdown_files():
        for name, _ in blocks(path.read_text()):
            if name not in out:
                raise SystemExit(f"tables: {path.relative_to(ROOT)} has a block of unknown table {name!r}")
            out[name].append(path)
    return out


def selected(names: Sequence[str], cost: str | None, checking: bool) -> list[Table]:
    unknown = [n for n in names if n not in BY_NAME]
    if unknown:
        raise SystemExit(f"tables: unknown table {', '.join(unknown)}; --list names them")
    never = [n for n in names if checking and BY_NAME[n].cost not in CHECKED]
    if never:
        raise SystemExit(f"tables: {', '.join(never)} is never compared (it depends on the machine or on "
                         "a mutmut run); --write regenerates it")
    if names:
        return [BY_NAME[n] for n in names]
    classes = CHECKED[: CHECKED.index(cost) + 1] if cost in CHECKED else ((cost,) if cost else CHECKED)
    return [t for t in TABLES if t.cost in classes and (not checking or t.cost in CHECKED)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    mode = ap.add_mutually_exclusive_group(required=True)
    mode.add_argument("--list", action="store_true", help="list the tables")
    mode.add_argument("--check", action="store_true", help="regenerate and compare; exit 1 on a difference")
    mode.add_argument("--write", action="store_true", help="regenerate in place")
    ap.add_argument("--cost", choices=COSTS, default=None,
                    help="static, cheap or full: that class and the cheaper ones (default full); "
                    "bench or mutmut: that class alone")
    ap.add_argument("names", nargs="*", metavar="NAME", help="only these tables")
    a = ap.parse_args(argv)
    places = where()
    if a.list:
        for t in TABLES:
            files = ", ".join(str(p.relative_to(ROOT)) for p in places[t.name]) or "(nowhere)"
            print(f"{t.name:20} {t.cost:7} {files}\n{'':29}{'; '.join(t.runs)}")
        return 0
    tables = selected(a.names, a.cost, a.check)
    differ = []
    for t in tables:
        if not places[t.name]:
            print(f"tables: {t.name} stands in no file", file=sys.stderr)
            differ.append(t.name)
            continue
        t0 = time.perf_counter()
        body = t.block()
        took = time.perf_counter() - t0
        for path in places[t.name]:
            text = path.read_text()
            old = [b for n, b in blocks(text) if n == t.name]
            rel = path.relative_to(ROOT)
            if a.write:
                path.write_text(replace(text, t.name, body))
                state = "unchanged" if all(b == body for b in old) else "written"
            else:
                state = "same" if all(b == body for b in old) else "DIFFERS"
                if state == "DIFFERS":
                    differ.append(t.name)
                    for b in old:
                        sys.stdout.writelines(difflib.unified_diff(
                            b.splitlines(keepends=True), body.splitlines(keepends=True), f"{rel} (now)",
                            f"{t.name} (generated)"))  # fmt: skip
            print(f"{t.name:20} {t.cost:7} {took:6.1f} s  {rel}: {state}", flush=True)
    if differ:
        print(f"tables: {', '.join(sorted(set(differ)))} differ from what the runs give; "
              f"`python scripts/tables.py --write NAME` regenerates one", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
