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


def share(m: Any) -> str:
    return f"{100 * m.nn_share:.1f} %" if hasattr(m, "nn_share") else f"{100 * m['nn_share']:.1f} %"


# --- static: the declarations ------------------------------------------------------------------


def params_table() -> str:
    from hfpc.scenario import markdown_table

    return markdown_table()


def state_fields_table() -> str:
    from hfpc.log.schema import STATE_FIELDS

    shapes = {"d": "", "2d": " (2)", "?": ""}
    rows = [[str(n), f"`{f.name}`{shapes[f.kind]}", f.unit, f.meaning.replace("|", "\\|")]
            for n, f in enumerate(STATE_FIELDS, start=1)]
    return md(["#", "field", "unit", "meaning"], rows)


def learning_deviations_table() -> str:
    from hfpc.presets import LEARNING
    from hfpc.scenario import PARAMS, Scenario

    paper = Scenario()
    rows = [[f"`{k}`", num(getattr(paper, k)), num(v), PARAMS[k].help] for k, v in LEARNING.items()]
    return md(["parameter", "`paper`", "`learning`", "meaning"], rows)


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
        changed = [f"{k} = {num(getattr(s, k))}" for k in type(s).__dataclass_fields__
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

TARGET_SWEEP = ("hfpc sweep --preset learning --controllers paper,model+bound "
                "--grid seed=0,1,2,3,4 --grid mass_scale=0.6,1.0")
GAIN_2E4 = ("hfpc run learning --gamma-w 2e4", "hfpc run learning --mass-scale 0.6 --gamma-w 2e4")
SHARE_RUNS = ("hfpc run learning", "hfpc run learning --mass-scale 0.6")
HEAVY_RUN = "hfpc run learning --mass-scale 1.2"


def targets_table() -> str:
    rows = sweep(TARGET_SWEEP)

    def law(mass: float, controller: str = "paper") -> list[dict[str, Any]]:
        return [r for r in rows if _same(r["mass_scale"], mass) and r["controller"] == controller]

    def seeds(mass: float) -> tuple[str, float]:
        vals = [r["force_rms_late"] for r in law(mass)]
        same = max(vals) == min(vals)
        return (f"{vals[0]:.4g} N, every seed" if same else f"{min(vals):.4g}-{max(vals):.4g} N"), max(vals)

    def yes(ok: bool) -> str:
        return "yes" if ok else "no"

    one, worst_one = seeds(1.0)
    six, worst_six = seeds(0.6)
    g1, g6 = (run(c).force_rms_late for c in GAIN_2E4)
    best1, best6 = law(1.0)[0]["force_rms_late"], law(0.6)[0]["force_rms_late"]
    tau1, tau6 = max(r["tau_peak"] for r in law(1.0)), max(r["tau_peak"] for r in law(0.6))
    heavy = run(HEAVY_RUN).tau_peak
    steps = [round(r["contact_fraction"] * r["steps"]) for r in law(1.0) + law(0.6)]
    n = law(1.0)[0]["steps"]
    bound1, bound6 = (law(mass, "model+bound")[0]["force_rms_late"] for mass in (1.0, 0.6))
    sh1, sh6 = (run(c).nn_share for c in SHARE_RUNS)
    body = [
        ["late force RMS <= 0.1 N at mass_scale 1.0, seeds 0-4", one, f"`{TARGET_SWEEP}`",
         yes(worst_one <= 0.1)],
        ["... at mass_scale 0.6, seeds 0-4", six, "(same sweep)", yes(worst_six <= 0.1)],
        ["stretch: <= 0.03 N", f"{best1:.3g} / {best6:.3g} N; {g1:.3g} / {g6:.3g} N with `--gamma-w 2e4` "
         "(not the preset, see the gain table)", "`hfpc run learning [--mass-scale 0.6] --gamma-w 2e4`",
         "preset " + yes(max(best1, best6) <= 0.03)],
        ["peak abs(tau) <= 1000 N m", f"{tau1:.1f} N m (1.0), {tau6:.1f} N m (0.6); at mass_scale 1.2 it is "
         f"{heavy:.0f} N m (the model term's first step)", f"(same sweep), `{HEAVY_RUN}`",
         f"{yes(max(tau1, tau6) <= 1000)} at 1.0 and 0.6"],
        ["tip on the wall for t >= 2 s", f"every step but the first (t = 0, touching at 0 N): contact "
         f"{min(steps)} of {n} steps" if min(steps) == n - 1 else f"contact {min(steps)} of {n} steps",
         "(same sweep)", yes(min(steps) >= n - 1)],
        ["`--controller model+bound` >= 10x worse", f"{bound1:.4g} N ({bound1 / best1:.0f}x) at 1.0, "
         f"{bound6:.4g} N ({bound6 / best6:.0f}x) at 0.6", "(same sweep)",
         yes(min(bound1 / best1, bound6 / best6) >= 10)],
        ["network cancels >= 80 % of u over t >= 10 s", f"{100 * sh1:.1f} % (1.0), {100 * sh6:.1f} % (0.6)",
         ", ".join(f"`{c}`" for c in SHARE_RUNS), yes(min(sh1, sh6) >= 0.8)],
    ]  # fmt: skip
    return md(["target", "measured", "command", "met?"], body)


RANDOM_SWEEP = ("hfpc sweep --preset learning --controllers paper --set rbf_centres=reference-random "
                "--grid seed=0,1,2,3,4 --grid mass_scale=0.6,1.0")


def reference_random_table() -> str:
    rows = sweep(RANDOM_SWEEP)
    body = [[f"{mass:.1f}"] + [f"{pick(rows, seed=seed, mass_scale=mass)['force_rms_late']:.3g}"
                               for seed in range(5)] for mass in (0.6, 1.0)]  # fmt: skip
    return md(["mass_scale", "seed 0", "1", "2", "3", "4"], body)


GAINS, MASSES = ("3e3", "1e4", "2e4", "3e4", "5e4"), ("0.6", "0.8", "1.0", "1.2")
GAIN_SWEEP = (f"hfpc sweep --preset learning --controllers paper --grid gamma_w={','.join(GAINS)} "
              f"--grid mass_scale={','.join(MASSES)}")


def is_learning(field: str, value: float) -> bool:
    """Whether ``value`` is the learning preset's ``field``: its row or cell is bold."""
    from hfpc.presets import PRESETS

    return _same(getattr(PRESETS["learning"], field), value)


def bold(text: str, on: bool) -> str:
    return f"**{text}**" if on else text


def gain_table() -> str:
    rows = sweep(GAIN_SWEEP)
    body = []
    for g in GAINS:
        cells = []
        for mass in MASSES:
            r = pick(rows, gamma_w=float(g), mass_scale=float(mass))
            cells.append(f"{r['force_rms_late']:.3g} / {r['tau_peak']:.0f} / {share(r)}")
        body.append([bold(g, is_learning("gamma_w", float(g))), *cells])
    return md(["gamma_w", *(f"mass {m}" for m in MASSES)], body)


SIGMAS, NS = ("0.05", "0.1", "0.2", "0.4", "0.8"), ("25", "50", "100")
WIDTH_SWEEP = (f"hfpc sweep --preset learning --controllers paper --set rbf_width=0 "
               f"--grid sigma={','.join(SIGMAS)} --grid n_centres={','.join(NS)} --grid mass_scale=0.6,1.0")


def width_table() -> str:
    rows = sweep(WIDTH_SWEEP)
    body = []
    for sg in SIGMAS:
        cells = []
        for n in NS:
            cell = [pick(rows, sigma=float(sg), n_centres=int(n), mass_scale=m) for m in (0.6, 1.0)]
            pair = " / ".join(f"{r['force_rms_late']:.3g}" for r in cell)
            cells.append(bold(pair, is_learning("sigma", float(sg)) and is_learning("n_centres", int(n))))
        body.append([bold(sg, is_learning("sigma", float(sg))), *cells])
    return md(["sigma", "N = 25 (0.6 / 1.0)", "N = 50", "N = 100"], body)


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


def learning_ablation_table() -> str:
    import learning_ablation

    return learning_ablation.table("mujoco")


def horizon_table() -> str:
    import long_horizon

    return long_horizon.table(60.0)[0]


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
    Table("state-fields", "static", ("src/hfpc/log/schema.py",), state_fields_table),
    Table("learning-deviations", "static", ("src/hfpc/presets.py",), learning_deviations_table),
    Table("paper", "cheap", PAPER_RUNS, paper_table),
    Table("presets", "cheap", preset_runs(), presets_table),
    Table("controllers", "cheap", (CONTROLLER_SWEEP, "hfpc run learning"), controllers_table),
    Table("faults", "cheap", tuple(f"hfpc run paper {f}".strip() for _, f in FAULTS), faults_table),
    Table("learning-ablation", "full", ("python scripts/learning_ablation.py --plant mujoco",),
          learning_ablation_table),
    Table("targets", "full", (TARGET_SWEEP, *GAIN_2E4, HEAVY_RUN, *SHARE_RUNS), targets_table),
    Table("reference-random", "full", (RANDOM_SWEEP,), reference_random_table),
    Table("gain", "full", (GAIN_SWEEP,), gain_table),
    Table("width", "full", (WIDTH_SWEEP,), width_table),
    Table("ablation-mujoco", "full", (ABLATION_SWEEP.format(plant="mujoco"),),
          functools.partial(ablation_table, "mujoco")),
    Table("ablation-ideal", "full", (ABLATION_SWEEP.format(plant="ideal"),),
          functools.partial(ablation_table, "ideal")),
    Table("horizon", "full", ("python scripts/long_horizon.py",), horizon_table),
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
