"""Benchmark of the episode loop against the performance targets, in one run.

Prints a Markdown table: per case the wall time, us per physics step, the
real-time factor (simulated / wall time) and the ratio to the bare mj_step
loop on the same compiled model (the floor); then the peak RSS of a short and
a 10x longer episode, each in a fresh subprocess.

    python scripts/bench.py [--quick] [--repeat 7] [--json FILE]

Imports are excluded from every timing (everything is imported, and one
short warm-up episode run, before the clock starts); episode times include
building the plant and the controller (``make_sim``), as a user sees them.
The single-process cases (a)-(d) take turns for ``--repeat`` rounds and each
keeps its best run, so a slow spell of a shared machine hits the floor and the
episodes alike; the 1- and 2-process sweeps take turns in the same way.
Targets (checked here, never by timed tests): the logged paper episode <= 3x the bare loop
(stretch 2x), unlogged <= 2x, the logged learning episode <= 4x, the logged redundant
(three-link) episode <= 2x the logged learning one; RSS(10x longer) <= 1.2
RSS(short); 2-process sweep >= 1.8x the 1-process throughput; ``hfpc run paper`` end to end
(process start to the last figure) <= 2.5 s warm, a cold start (empty compile cache) <= 15 s;
``hfpc plot`` of a 15 s log <= 1.5 s.

``--baseline OLD_SRC`` also times the logged and unlogged paper episodes of
another checkout (its ``src`` folder, e.g. a git worktree of the previous
main) in the same rounds, each in a fresh interpreter, so that a change's
cost is measured against its parent on the same machine at the same time.
Only ``hfpc.scenario.Scenario`` and ``hfpc.sim.episode.run_episode`` are
used there, which every version has.
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import json
import multiprocessing as mp
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from hfpc.model.plant import build_plant, no_control_callback
from hfpc.presets import preset
from hfpc.scenario import Scenario
from hfpc.sim.build import initial_q, make_sim
from hfpc.sim.episode import run_episode

SRC = Path(__file__).resolve().parents[1] / "src"


@dataclass
class Row:
    """One timed case: wall [s] for ``steps`` physics steps of ``dt`` [s] each."""

    case: str
    steps: int
    wall: float
    dt: float = 0.001
    note: str = ""

    @property
    def us_per_step(self) -> float:
        return 1e6 * self.wall / self.steps

    @property
    def rtf(self) -> float:
        """Real-time factor: simulated seconds per wall second."""
        return self.steps * self.dt / self.wall


BLOCKS_FLOOR = 8
"""Runs of the bare loop per timing of (a), BLOCKS_REPLAY of (a'): a timed block then lasts
about as long as an episode (~0.25 s), so that interference from a shared host, which
comes in spells, weighs on the floor as on the episodes (best-of over 30 ms blocks was
seen to give a floor ~4 % lower than over 0.25 s blocks)."""
BLOCKS_REPLAY = 4


def bare_loop(steps: int) -> Callable[[], Row]:
    """mj_step alone on the paper plant (no callback, zero torque, from the home pose):
    a function timing BLOCKS_FLOOR such runs of ``steps``, each from the home pose."""
    plant = build_plant(Scenario())
    m = plant.model
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "home")

    def home() -> mujoco.MjData:
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, key)
        mujoco.mj_forward(m, d)
        return d

    def run() -> Row:
        with no_control_callback():
            step = mujoco.mj_step
            data = [home() for _ in range(BLOCKS_FLOOR)]
            for d in data:
                step(m, d)
            t0 = time.perf_counter()
            for d in data:
                for _ in range(steps):
                    step(m, d)
            wall = time.perf_counter() - t0
        return Row("(a) bare mj_step loop (floor)", BLOCKS_FLOOR * steps, wall, float(m.opt.timestep),
                   f"{BLOCKS_FLOOR} x {steps} steps per timing")

    return run


def replay_loop(steps: int) -> Callable[[], Row]:
    """mj_step alone, replaying open loop the torques and T_d of a paper episode: the floor
    with the tip on the wall (contact detection and the constraint solver run). The
    episode is recorded once; the function returned times one replay."""
    s = Scenario(duration=steps / 1000.0)
    res = run_episode(s, record=True)
    tau, t = res.series["tau"], res.series["t"]
    td = -s.disturbance * np.stack([np.cos(s.disturbance_freq * t), np.sin(s.disturbance_freq * t)], axis=1)
    plant = build_plant(s)
    m, q0 = plant.model, initial_q(s, plant)

    def run() -> Row:
        step = mujoco.mj_step
        with no_control_callback():
            data = [mujoco.MjData(m) for _ in range(BLOCKS_REPLAY)]
            for d in data:
                d.qpos[:] = q0
                mujoco.mj_forward(m, d)
            t0 = time.perf_counter()
            for d in data:
                for c, f in zip(tau, td, strict=True):
                    d.ctrl[:] = c
                    d.qfrc_applied[:] = f
                    step(m, d)
            wall = time.perf_counter() - t0
        return Row("(a') mj_step, paper torques replayed (in contact)", BLOCKS_REPLAY * s.n_steps, wall,
                   s.dt, f"incl. 2 array writes per step; {BLOCKS_REPLAY} x {s.n_steps} steps per timing")

    return run


def interleaved(cases: list[Callable[[], Row]], rounds: int) -> list[Row]:
    """Each case's best of ``rounds`` runs, the cases taking turns within every round: a
    slow spell of a shared machine then hits all cases alike, so the ratios of one run
    compare like with like (the minimum is each case's least disturbed run)."""
    best: list[Row | None] = [None] * len(cases)
    for _ in range(rounds):
        for i, case in enumerate(cases):
            row = case()
            b = best[i]
            if b is None or row.wall < b.wall:
                best[i] = row
    out = [b for b in best if b is not None]
    for r in out:
        r.note = (r.note + " " if r.note else "") + f"(best of {rounds}, interleaved)"
    return out


def setup_time(s: Scenario, repeat: int = 3) -> float:
    """Best-of wall time of make_sim (plant compile + Pinocchio nominal) [s]."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        make_sim(s)
        best = min(best, time.perf_counter() - t0)
    return best


def episode(case: str, s: Scenario, log_dir: Path | None = None) -> Callable[[], Row]:
    """A function timing one run_episode of ``s`` (record=False), logged under log_dir if given."""

    def run() -> Row:
        log_path = None if log_dir is None else log_dir / f"{s.plant}-{s.seed}-{time.time_ns()}.mcap"
        t0 = time.perf_counter()
        res = run_episode(s, record=False, log_path=log_path)
        wall = time.perf_counter() - t0
        note = "" if res.ok else f"status {res.metrics.status}: {res.metrics.reason}"
        if log_path is not None and log_path.exists():
            note = (note + " " if note else "") + f"log {log_path.stat().st_size / 1e6:.2f} MB"
            log_path.unlink()
        return Row(case, s.n_steps, wall, s.dt, note)

    return run


_BASELINE_CHILD = """
import sys, tempfile, time, pathlib
sys.path.insert(0, sys.argv[1])
from hfpc.scenario import Scenario
from hfpc.sim.episode import run_episode
s = Scenario(duration=float(sys.argv[2]))
with tempfile.TemporaryDirectory() as tmp:
    log = pathlib.Path(tmp) / "b.mcap" if sys.argv[3] == "1" else None
    warm = None if log is None else log.with_name("w.mcap")
    run_episode(Scenario(duration=0.05), record=False, log_path=warm)
    t0 = time.perf_counter()
    res = run_episode(s, record=False, log_path=log)
    print(time.perf_counter() - t0, res.metrics.status)
"""


def baseline_episode(case: str, src: Path, s: Scenario, logged: bool) -> Callable[[], Row]:
    """A function timing one paper episode of the checkout whose package is in ``src``, in a
    fresh interpreter (imports and a warm-up episode excluded, as for the other cases)."""

    def run() -> Row:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        out = subprocess.run(
            [sys.executable, "-c", _BASELINE_CHILD, str(src), repr(s.duration), "1" if logged else "0"],
            check=True, capture_output=True, text=True, env=env,
        ).stdout.split()
        note = "" if out[1] == "completed" else f"status {out[1]}"
        return Row(case, s.n_steps, float(out[0]), s.dt, note)

    return run


def _warm_worker() -> int:
    """Runs in each pool worker before timing: imports and a tiny episode."""
    run_episode(Scenario(duration=0.01), record=False)
    time.sleep(0.2)  # keep this worker busy so the pool starts the others too
    return os.getpid()


def _sweep_one(s: Scenario) -> str:
    return run_episode(s, record=False).metrics.status


def _burn(n: int) -> float:
    """A pure-Python loop of n iterations (no memory traffic, no I/O): the machine's own
    per-core speed."""
    x = 0
    for i in range(n):
        x += i * i
    return float(x)


BURN_N = 5_000_000
"""Iterations of one calibration task (~0.2 s on this machine)."""


def sweeps(scenarios: list[Scenario], rounds: int) -> tuple[Row, Row, float]:
    """The scenarios on a 1-worker and on a 2-worker spawn-context process pool, the pools
    taking turns for ``rounds`` passes (best pass kept); pool start-up and worker imports
    excluded (both pools are warmed first). Also the machine's own 2-process scaling: one
    pure-Python task per worker, 1 worker against 2, best of the same rounds: on a shared
    host the second core may give less than a core, and no sweep can scale beyond that."""
    ctx = mp.get_context("spawn")
    walls = {1: float("inf"), 2: float("inf")}
    burns = {1: float("inf"), 2: float("inf")}
    statuses: list[str] = []
    pids: dict[int, set[int]] = {}
    with (cf.ProcessPoolExecutor(max_workers=1, mp_context=ctx) as p1,
          cf.ProcessPoolExecutor(max_workers=2, mp_context=ctx) as p2):
        pools = {1: p1, 2: p2}
        for w, pool in pools.items():
            pids[w] = set(pool.map(_warm_worker_arg, range(w)))
        for _ in range(rounds):
            for w, pool in pools.items():
                t0 = time.perf_counter()
                statuses += list(pool.map(_sweep_one, scenarios))
                walls[w] = min(walls[w], time.perf_counter() - t0)
                t0 = time.perf_counter()
                list(pool.map(_burn, [BURN_N] * w))
                burns[w] = min(burns[w], time.perf_counter() - t0)
    steps = sum(s.n_steps for s in scenarios)
    rows = []
    for w in (1, 2):
        note = f"{len(scenarios)} episodes, {len(pids[w])} worker(s), best of {rounds}, interleaved"
        rows.append(Row(f"(e) sweep of {len(scenarios)}, {w} process(es)", steps, walls[w],
                        scenarios[0].dt, note))
    if any(st != "completed" for st in statuses):
        rows[1].note += f", statuses {sorted(set(statuses))}"
    machine = 2.0 * burns[1] / burns[2]  # throughput of 2 workers over 1, same work per task
    return rows[0], rows[1], machine


def _warm_worker_arg(_: int) -> int:
    return _warm_worker()


_RSS_CHILD = """
import resource, sys, tempfile, pathlib
from hfpc.scenario import Scenario
from hfpc.sim.episode import run_episode
duration, logged = float(sys.argv[1]), sys.argv[2] == "1"
with tempfile.TemporaryDirectory() as tmp:
    path = pathlib.Path(tmp) / "rss.mcap" if logged else None
    res = run_episode(Scenario(duration=duration), record=False, log_path=path)
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, res.metrics.status)
"""


def peak_rss_kb(duration: float, logged: bool) -> tuple[int, str]:
    """Peak RSS [KiB] of a fresh interpreter running one episode of ``duration`` [s]."""
    env = dict(os.environ, PYTHONPATH=str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    out = subprocess.run(
        [sys.executable, "-c", _RSS_CHILD, repr(duration), "1" if logged else "0"],
        check=True, capture_output=True, text=True, env=env,
    ).stdout.split()
    return int(out[0]), out[1]


def video_cost(n_frames: int) -> dict[str, Any]:
    """Mean cost of one --video frame (render + JPEG) [ms], or {"error": why}."""
    try:
        from hfpc.view.video import RenderError, video_frame_cost
    except ImportError as exc:  # pragma: no cover - the module ships with hfpc
        return {"error": str(exc)}
    try:
        return dict(video_frame_cost(n_frames))
    except RenderError as exc:
        return {"error": str(exc)}


def table(rows: list[Row], floor: float) -> str:
    lines = [
        "| case | steps | wall [s] | us/step | x real time | / floor | note |",
        "|---|---:|---:|---:|---:|---:|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r.case} | {r.steps} | {r.wall:.3f} | {r.us_per_step:.1f} | {r.rtf:.1f} | "
            f"{r.us_per_step / floor:.1f} | {r.note} |"
        )
    return "\n".join(lines)


def targets(named: dict[str, Row], floor: float, rss: dict[str, Any], sweep_info: dict[str, float],
            starts: dict[str, float]) -> str:
    """The performance targets of the module docstring against this run, as a Markdown table."""
    b, c, g, h = named["(b)"], named["(c)"], named["(g)"], named["(h)"]
    rows = [
        ("logged paper episode <= 3x the bare loop (stretch 2x)", f"{c.us_per_step / floor:.2f}x",
         c.us_per_step / floor <= 3),
        ("unlogged paper episode <= 2x the bare loop", f"{b.us_per_step / floor:.2f}x",
         b.us_per_step / floor <= 2),
        ("logged learning episode <= 4x the bare loop",
         f"{g.us_per_step / floor:.2f}x ({g.rtf:.0f}x real time)", g.us_per_step / floor <= 4),
        ("logged redundant episode (three links) <= 2x the logged learning episode (two links)",
         f"{h.us_per_step / g.us_per_step:.2f}x ({h.us_per_step:.1f} against {g.us_per_step:.1f} us a step)",
         h.us_per_step / g.us_per_step <= 2),
    ]
    if rss:
        ratio = rss["full MCAP logging"]["ratio"]
        rows.append(("memory flat in episode length (10x longer <= 1.2x)", f"{ratio:.3f}x", ratio <= 1.2))
    if sweep_info:
        two, machine = sweep_info["throughput_2_over_1"], sweep_info["machine_2_over_1"]
        rows.append(("2 processes >= 1.8x the throughput of 1",
                     f"{two:.2f}x (the machine's own 2-process scaling: {machine:.2f}x)", two >= 1.8))
    for label, key, limit in (("hfpc run paper end to end, warm, <= 2.5 s", RUN_WARM, 2.5),
                              ("hfpc run paper, cold start (compiling), <= 15 s", RUN_COLD, 15.0),
                              ("hfpc plot of a 15 s log <= 1.5 s", PLOT, 1.5)):
        if key in starts:
            rows.append((label, f"{starts[key]:.2f} s", starts[key] <= limit))
    lines = ["| target | measured in this run | met? |", "|---|---|---|"]
    lines += [f"| {t} | {m} | {'yes' if ok else 'no'} |" for t, m, ok in rows]
    return "\n".join(lines)


RUN_WARM, RUN_COLD, PLOT = "hfpc run paper (warm)", "hfpc run paper (cold: empty compile cache)", \
    "hfpc plot, 15 s log"


def cli_times(repeat: int) -> dict[str, float]:
    """Whole-process wall times [s]: ``hfpc run paper`` (log and figures) warm, median of
    ``repeat``; once with an empty numba cache (NUMBA_CACHE_DIR a fresh folder: it compiles);
    ``hfpc plot`` of that 15 s log, median of ``repeat``."""
    import statistics

    env = dict(os.environ, PYTHONPATH=str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""))

    def timed(args: list[str], cwd: str, extra: dict[str, str] | None = None) -> float:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "hfpc", *args], cwd=cwd, env={**env, **(extra or {})},
                       check=True, capture_output=True)
        return time.perf_counter() - t0

    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        warm = [timed(["run", "paper", "--name", f"w{k}"], tmp) for k in range(repeat)]
        out[RUN_WARM] = statistics.median(warm)
        out[RUN_COLD] = timed(["run", "paper", "--name", "cold"], tmp, {"NUMBA_CACHE_DIR": f"{tmp}/numba"})
        log = str(Path(tmp) / "runs" / "paper" / "w0.mcap")
        plots = [timed(["plot", log, "--out", f"{tmp}/p{k}"], tmp) for k in range(repeat)]
        out[PLOT] = statistics.median(plots)
    return out


def report(repeat: int) -> str:
    """Everything ``main`` prints for ``--repeat repeat``: the docs' performance tables."""
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        main(["--repeat", str(repeat)])
    return buf.getvalue()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="3 s episodes (and 3 s vs 30 s for RSS)")
    ap.add_argument("--json", type=Path, default=None, help="also write the results here")
    ap.add_argument("--no-sweep", action="store_true", help="skip the process-pool sweep")
    ap.add_argument("--no-rss", action="store_true", help="skip the peak-RSS subprocesses")
    ap.add_argument("--repeat", type=int, default=3,
                    help="rounds: each single-process case is timed this often, taking turns; best kept")
    ap.add_argument("--no-video", action="store_true", help="skip the offscreen video frame cost")
    ap.add_argument("--no-cli", action="store_true", help="skip the hfpc run / hfpc plot processes")
    ap.add_argument("--baseline", type=Path, default=None, metavar="OLD_SRC",
                    help="also time the paper episode of another checkout's src/ in the same rounds")
    args = ap.parse_args(argv)
    duration = 3.0 if args.quick else 15.0
    paper = Scenario(duration=duration)
    run_episode(Scenario(duration=0.05), record=False)  # warm-up: lazy imports, caches
    with tempfile.TemporaryDirectory() as tmp:
        run_episode(Scenario(duration=0.05), record=False, log_path=Path(tmp) / "w.mcap")

    load_before = os.getloadavg()[0]
    rep = args.repeat
    setup = setup_time(paper)
    with tempfile.TemporaryDirectory() as tmp:
        cases = [
            bare_loop(paper.n_steps),
            replay_loop(paper.n_steps),
            episode("(b) paper episode, no logging", paper),
            episode("(c) paper episode, full MCAP logging", paper, Path(tmp)),
            episode("(d) ideal plant, no logging", replace(paper, plant="ideal")),
            episode("(f) raibert-craig episode, no logging", replace(paper, controller="raibert-craig")),
            episode("(g) learning episode, full MCAP logging", replace(preset("learning"), duration=duration),
                    Path(tmp)),
            episode("(h) redundant episode (three links), full MCAP logging",
                    replace(preset("redundant"), duration=duration), Path(tmp)),
        ]
        if args.baseline is not None:
            cases += [
                baseline_episode("(b0) baseline: paper episode, no logging", args.baseline, paper, False),
                baseline_episode("(c0) baseline: paper episode, full MCAP logging", args.baseline, paper,
                                 True),
            ]
        rows = interleaved(cases, rep)
    floor = rows[0].us_per_step
    sweep_info: dict[str, float] = {}
    if not args.no_sweep:
        scenarios = [replace(paper, seed=k) for k in range(8)]
        one, two, machine = sweeps(scenarios, rep)
        two.note += (f", throughput {one.wall / two.wall:.2f}x of 1 process (this machine's own "
                     f"2-process scaling at the time: {machine:.2f}x)")
        rows += [one, two]
        sweep_info = {"throughput_2_over_1": one.wall / two.wall, "machine_2_over_1": machine}

    print(f"hfpc benchmark ({duration:g} s episodes, {os.cpu_count()} CPUs, "
          f"Python {sys.version.split()[0]}, MuJoCo {mujoco.__version__}; "
          f"load average {load_before:.2f} at start, {os.getloadavg()[0]:.2f} at end)\n")
    print(table(rows, floor))
    named = {r.case.split(")")[0] + ")": r for r in rows}
    ratios: dict[str, float] = {"(f)/(b)": named["(f)"].wall / named["(b)"].wall}
    if "(b0)" in named:
        ratios["(b)/(b0)"] = named["(b)"].wall / named["(b0)"].wall
        ratios["(c)/(c0)"] = named["(c)"].wall / named["(c0)"].wall
    print()
    for key, value in ratios.items():
        print(f"- {key}: {value:.3f}")
    print(f"\nsetup (make_sim: plant compile + Pinocchio nominal), included in (b)-(f): "
          f"{1e3 * setup:.1f} ms per episode")

    by_case = {r.case[:3]: r.us_per_step for r in rows}
    parts: dict[str, float] = {}
    if "(c)" in by_case and "(b)" in by_case and "(a'" in by_case:
        b, c, mj = by_case["(b)"], by_case["(c)"], by_case["(a'"]
        parts = {
            "MuJoCo with the tip on the wall, (a')": mj,
            "the compiled controller, batches, metrics, setup: (b) - (a')": b - mj,
            "logging: (c) - (b)": c - b,
        }
        print(f"\n| where a logged step's {c:.1f} us go | us |\n|---|---:|")
        for label, us in parts.items():
            print(f"| {label} | {us:.2f} |")

    starts = {} if args.no_cli else cli_times(rep)
    if starts:
        print("\n| from the command line (whole process, median of "
              f"{rep}) | s |\n|---|---:|")
        for label, sec in starts.items():
            print(f"| {label} | {sec:.2f} |")

    rss: dict[str, Any] = {}
    if not args.no_rss:
        short, long_ = duration, 10 * duration
        print(f"\n| peak RSS, fresh process | {short:g} s episode [MiB] | {long_:g} s [MiB] | ratio |")
        print("|---|---:|---:|---:|")
        for label, with_log in (("record=False", False), ("full MCAP logging", True)):
            a, _ = peak_rss_kb(short, with_log)
            b, _ = peak_rss_kb(long_, with_log)
            rss[label] = {"short_kib": a, "long_kib": b, "ratio": b / a}
            print(f"| {label} | {a / 1024:.1f} | {b / 1024:.1f} | {b / a:.3f} |")

    video: dict[str, Any] = {}
    if not args.no_video:
        video = video_cost(100)
        if "error" in video:
            print(f"\nvideo frame cost: n/a ({video['error']})")
        else:
            per_sim_s = 30 * video["total_ms"]
            print(f"\n| --video frame ({video['width']}x{video['height']}, {video['backend']}) | ms |")
            print("|---|---:|")
            for key in ("render_ms", "encode_ms", "total_ms", "cpu_ms"):
                print(f"| {key[:-3]} | {video[key]:.2f} |")
            print(f"| at 30 fps: per simulated second | {per_sim_s:.0f} |")

    print("\n" + targets(named, floor, rss, sweep_info, starts))

    if args.json is not None:
        out = {
            "duration_s": duration,
            "floor_us_per_step": floor,
            "setup_s": setup,
            "rows": [
                {"case": r.case, "steps": r.steps, "wall_s": r.wall, "us_per_step": r.us_per_step,
                 "realtime_factor": r.rtf, "ratio_to_floor": r.us_per_step / floor, "note": r.note}
                for r in rows
            ],
            "peak_rss": rss,
            "command_line_s": starts,
            "breakdown_us": parts,
            "sweep": sweep_info,
            "ratios": ratios,
            "video_frame": video,
        }
        args.json.write_text(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
