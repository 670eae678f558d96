"""``hfpc sweep``: a grid of episodes, in parallel, to a CSV/Markdown table and heatmaps.

  hfpc sweep --grid wall_stiffness=5e3,1e4,2e4 --grid mass_scale=0.8,1.0,1.2 \\
             --preset paper,learning --controllers paper,raibert-craig --out runs/sweeps/demo

Exit codes: 0 every episode completed, 1 some did not (the table says why) or, with
--strict, some tracked poorly, 2 bad input (nothing was run), 130 interrupted (Ctrl-C),
143 terminated (SIGTERM); on either signal (to the sweep, to its workers or to its whole
group) or an error every worker process is stopped and reaped. A sweep owns its --out
while it runs: a second one into it is refused, and a finished sweep's results there are
replaced only with --force.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hfpc.cli.common import check_out_dir, check_path, made_dirs, say
from hfpc.cli.run import add_strict_flag, strict_fails
from hfpc.errors import ConfigError
from hfpc.presets import PRESETS
from hfpc.scenario import CONTROLLERS

if TYPE_CHECKING:
    from hfpc.sim.sweep import EpisodeSpec


def add_sweep_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Register ``sweep`` on the ``hfpc`` subparsers object."""
    p: argparse.ArgumentParser = subparsers.add_parser(
        "sweep",
        help="run a grid of scenario parameters x controllers; table + heatmaps",
        description=(__doc__ or "").split("\n\n")[0],
    )
    p.add_argument(
        "--grid", action="append", default=[], metavar="NAME=V1,V2,...",
        help="a scenario parameter and its values (repeatable; the first two make the heatmap axes)",
    )
    p.add_argument(
        "--controllers", default="paper", metavar="C1,C2,...",
        help=f"controllers to compare: {' | '.join(CONTROLLERS)} (default paper)",
    )
    p.add_argument("--preset", default="paper", metavar="P1,P2,...",
                   help=f"presets to compare: {' | '.join(sorted(PRESETS))} (default paper)")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override a base scenario parameter (repeatable)")
    p.add_argument("--duration", default=None, metavar="S", help="episode length [s] (default: the preset's)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default runs/sweeps/<time>)")
    p.add_argument("--workers", default=None, metavar="N", help="worker processes (default os.cpu_count())")
    p.add_argument("--serial", action="store_true", help="run in this process, one after another")
    p.add_argument("--mcap", action="store_true", help="write one MCAP log per episode to DIR/mcap/")
    p.add_argument("--dask", default=None, metavar="ADDRESS",
                   help="submit the episodes to a dask.distributed scheduler (e.g. tcp://127.0.0.1:8786)")
    p.add_argument("--force", action="store_true",
                   help="replace the results and logs a finished sweep left in --out")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    add_strict_flag(p)
    p.set_defaults(func=cmd_sweep)
    return p


def _workers(text: str | None) -> int | None:
    if text is None:
        return None
    try:
        n = int(text, 10)
    except ValueError:
        raise ConfigError(f"--workers must be an integer >= 1, got {text!r}") from None
    if n < 1:
        raise ConfigError(f"--workers must be an integer >= 1, got {text!r}")
    return n


def cmd_sweep(args: argparse.Namespace) -> int:
    from hfpc.sim.sweep import (
        check_dask_address,
        parse_controllers,
        parse_grid,
        parse_presets,
        parse_set,
        run_sweep,
    )

    presets = parse_presets(args.preset)
    overrides: dict[str, Any] = dict(parse_set(s) for s in args.set)
    if args.duration is not None:
        overrides["duration"] = args.duration
    grid = [parse_grid(g) for g in args.grid]
    controllers = parse_controllers(args.controllers)
    workers = _workers(args.workers)
    if args.serial and args.dask is not None:
        raise ConfigError("--serial and --dask exclude each other; give one")
    if args.dask is not None:
        check_dask_address(args.dask)
    if workers is not None and (args.serial or args.dask is not None):
        raise ConfigError("--workers is for the process pool; it does not go with --serial or --dask")
    cores = os.cpu_count() or 1
    if workers is not None and workers > cores:
        print(f"hfpc sweep: --workers {workers} is more than the {cores} cores; "
              f"at most {cores} processes run")
        workers = cores
    out = check_path("--out", args.out) if args.out else \
        Path("runs") / "sweeps" / f"{datetime.now():%Y%m%d-%H%M%S}"
    check_out_dir(out)

    def before_start(episodes: Sequence[EpisodeSpec], used: int) -> None:
        from hfpc.sim.estimate import long_work_note

        say(f"hfpc sweep: {len(episodes)} episodes {where(used)} -> {out}")
        note = long_work_note(f"{len(episodes)} episodes, {sum(e.scenario.n_steps for e in episodes):.3g} "
                              "steps in all", [e.scenario for e in episodes], max(used, 1), log=args.mcap)
        if note and args.dask is None:  # dask's workers are the scheduler's: their number is unknown here
            print(note, file=sys.stderr, flush=True)

    def where(used: int) -> str:
        procs = f"on {used} process{'es' if used > 1 else ''}"
        return "serially" if args.serial else (f"on dask {args.dask}" if args.dask else procs)

    with made_dirs(out):  # a refused, failed or stopped sweep leaves no empty folder
        result = run_sweep(
            overrides, grid, presets, controllers, out=out, workers=workers, serial=args.serial,
            dask_address=args.dask, mcap=args.mcap, quiet=args.quiet, force=args.force,
            before_start=before_start,
        )
    n, degraded, failed = len(result.table), result.n_tracking("degraded"), result.n_tracking("failed")
    print(f"hfpc sweep: {n} episodes {where(result.workers)}; {result.n_failed} did not complete; "
          f"{degraded + failed} of {n} tracked poorly ({degraded} degraded, {failed} failed: the tracking "
          "column says why)")
    for f in result.files:
        if f.suffix != ".mcap":
            print(f)
    n_logs = sum(1 for f in result.files if f.suffix == ".mcap")
    if n_logs:
        print(f"{n_logs} MCAP logs in {out / 'mcap'}/")
    if degraded + failed:
        print(f"hfpc sweep: warning: {degraded + failed} of {n} episodes tracked poorly "
              f"({degraded} degraded, "
              f"{failed} failed)", file=sys.stderr)
    if result.n_failed:
        return 1
    if any(strict_fails(args.strict, str(r["tracking"])) for r in result.table):
        print(f"hfpc sweep: --strict {args.strict}: some episodes tracked {args.strict}"
              f"{' or worse' if args.strict == 'degraded' else ''}, exit 1", file=sys.stderr)
        return 1
    return 0
