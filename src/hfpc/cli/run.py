"""``hfpc run PRESET``: one episode, logged to MCAP, its metrics printed, Figures 1-6 drawn."""

from __future__ import annotations

import argparse
import os
import sys
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from hfpc.cli.common import (
    add_scenario_flags,
    check_name,
    check_out_dir,
    check_path,
    made_dirs,
    say,
    scenario_from_args,
)
from hfpc.errors import ConfigError, HfpcError, StorageError, check_positive
from hfpc.presets import PRESETS
from hfpc.scenario import Scenario
from hfpc.view.layout import layout_path
from hfpc.view.live import DEFAULT_PORT, HOST, EpisodeOutputs, OutputOptions, check_port

if TYPE_CHECKING:
    from hfpc.sim.episode import EpisodeResult


def add_run_parser(sub: Any) -> None:
    run = sub.add_parser(
        "run",
        help="run an episode, log it to MCAP and plot it",
        description="Run one episode of a preset; write runs/<preset>/<name>.mcap "
        "and Figures 1-6 beside it; print the metrics.",
    )
    run.add_argument("preset", help=f"scenario preset: {' | '.join(sorted(PRESETS))}")
    run.add_argument("--out", default=None, metavar="DIR", help="output folder (default runs/<preset>)")
    run.add_argument("--name", default=None,
                     help="log name without .mcap (default: time-plant-controller-seed)")
    run.add_argument("--force", action="store_true", help="overwrite an existing log of that name")
    run.add_argument("--no-plot", action="store_true", help="skip the figures")
    add_strict_flag(run)
    add_scenario_flags(run)
    add_output_flags(run)
    run.set_defaults(func=cmd_run)


STRICT_LEVELS: Final = ("failed", "degraded")


def add_strict_flag(p: argparse.ArgumentParser) -> None:
    """--strict [LEVEL] on ``hfpc run`` and ``hfpc sweep``."""
    p.add_argument(
        "--strict", nargs="?", const="failed", default=None, choices=STRICT_LEVELS, metavar="LEVEL",
        help="exit 1 when the tracking verdict is failed (--strict) or degraded or worse "
        "(--strict degraded); without it a poor verdict is a warning and the exit code is 0",
    )


def strict_fails(strict: str | None, level: str) -> bool:
    """Whether a verdict ``level`` fails under --strict ``strict`` (None: never)."""
    return strict is not None and (level == "failed" or (strict == "degraded" and level == "degraded"))


def add_output_flags(p: argparse.ArgumentParser) -> None:
    """--live, --port, --rate, --viewer, --video, --video-fps, --mp4 on ``hfpc run``."""
    g = p.add_argument_group("live view and video")
    g.add_argument(
        "--live",
        action="store_true",
        help=f"stream the channels to Foxglove (WebSocket on {HOST}) while the log is written; "
        "paced at real time unless --rate",
    )
    g.add_argument("--port", default=None, metavar="P", help="--live port (default 8765; 0 = any free)")
    g.add_argument(
        "--rate",
        default=None,
        metavar="R",
        help="simulation seconds per wall second (default 1 with --live / --viewer, else unpaced)",
    )
    g.add_argument(
        "--viewer", action="store_true", help="show the episode in MuJoCo's passive viewer (needs a display)"
    )
    g.add_argument(
        "--video",
        action="store_true",
        help="log the 'side' camera as /camera/side (JPEG 640x480) at --video-fps of simulation time",
    )
    g.add_argument("--video-fps", default=None, metavar="FPS", help="frames per simulated second (30)")
    g.add_argument(
        "--mp4", default=None, metavar="PATH", help="with --video: also write an MP4 (extra 'video')"
    )



def options_from_args(args: argparse.Namespace) -> OutputOptions:
    """OutputOptions from parsed flags, each checked (one-line ConfigError)."""
    live = bool(getattr(args, "live", False))
    video = bool(getattr(args, "video", False))
    mp4 = getattr(args, "mp4", None)
    if mp4 is not None and not video:
        raise ConfigError(f"--mp4 needs --video, got --mp4 {mp4!r} without it")
    port = getattr(args, "port", None)
    if port is not None and not live:
        raise ConfigError(f"--port needs --live, got --port {port!r} without it")
    fps = getattr(args, "video_fps", None)
    if fps is not None and not video:
        raise ConfigError(f"--video-fps needs --video, got --video-fps {fps!r} without it")
    rate = getattr(args, "rate", None)
    return OutputOptions(
        live=live,
        port=check_port(port) if port is not None else DEFAULT_PORT,
        rate=check_rate(rate) if rate is not None else None,
        viewer=bool(getattr(args, "viewer", False)),
        video=video,
        video_fps=check_positive("--video-fps", fps, "1/s") if fps is not None else 30.0,
        mp4=check_path("--mp4", mp4) if mp4 is not None else None,
    )


MIN_RATE: Final = 0.01
"""Slowest --rate: 100 wall seconds per simulated second (a 15 s episode in 25 minutes)."""
MAX_RATE: Final = 1e6


def check_rate(text: object) -> float:
    """--rate as a float in [MIN_RATE, MAX_RATE], else a one-line ConfigError."""
    rate = check_positive("--rate", text)  # type: ignore[arg-type]
    if not MIN_RATE <= rate <= MAX_RATE:
        raise ConfigError(
            f"--rate must be a number in [{MIN_RATE:g}, {MAX_RATE:g}] simulated seconds per wall second, "
            f"got {text!r}"
        )
    return rate



def open_outputs(options: OutputOptions, scenario: Any, overwrite: bool, joints: int = 2) -> EpisodeOutputs:
    """EpisodeOutputs of ``hfpc run``'s flags, with a one-line note of each on stdout (with
    --live, the Foxglove layout of the arm's ``joints``)."""
    out = EpisodeOutputs.open(options, scenario, overwrite=overwrite)
    if out.server is not None:
        url = f"ws://{HOST}:{out.port}"
        print(f"live: {url} at {options.pace:g}x real time\n"
              f"  Foxglove or Lichtblick: Open connection -> Foxglove WebSocket -> {url}\n"
              f"  layout: {layout_path(joints)} (Layouts -> Import from file...)", flush=True)
    if out.video is not None:
        backend = out.video.renderer.backend
        mp4 = f", MP4 {options.mp4}" if options.mp4 is not None else ""
        print(f"video: /camera/side at {options.video_fps:g} fps of simulation time ({backend}{mp4})")
    return out




def check_outputs(log_path: Path, figures: Path | None, force: bool) -> None:
    """Refuse, before the episode, names its outputs cannot take: a running episode's log
    (whatever the flags), a folder (or a FIFO, a device) where the log or its ``.part`` goes
    (``--force`` replaces only a file), a log or ``.part`` that exists unless ``force``, and
    a link or a file where the figures' folder goes (hfpc does not write through links)."""
    from hfpc.log.lock import check_not_in_use
    from hfpc.log.writer import part_path
    from hfpc.safe_files import check_replaceable, kind_at, link_refused

    check_not_in_use(log_path)
    for p in (log_path, part_path(log_path)):
        check_replaceable("--name", p)
    kind = kind_at(figures) if figures is not None else None
    if figures is not None and kind == "link":
        raise link_refused("the figures folder", figures)
    if figures is not None and kind not in (None, "folder"):
        raise ConfigError(f"the figures folder must be a folder, got {str(figures)!r} (a file); "
                          "remove it, choose another --name or pass --no-plot")
    if os.path.lexists(log_path) and not force:
        raise ConfigError(f"log {log_path} already exists; pass --force to overwrite it")
    if os.path.lexists(part_path(log_path)) and not force:
        raise ConfigError(f"{part_path(log_path)} is left by an unfinished run (hfpc plot reads it); "
                          "pass --force to overwrite it")


def check_buildable(scenario: Scenario) -> int:
    """Build the scenario's simulation once, before any output: the model compiles and the
    controller builds, or a one-line ConfigError says why not. Returns the arm's joints."""
    from hfpc.sim.build import make_sim

    try:
        return make_sim(scenario).n
    except HfpcError:
        raise
    except Exception as exc:  # numbers the bounds let through but the controller cannot use
        first = (str(exc).strip().splitlines() or [""])[0]
        raise ConfigError(f"the scenario cannot be built: {type(exc).__name__}: {first}") from None


def keeps_rows(scenario: Scenario) -> bool:
    """Whether the episode keeps its rows for the figures: when they fit under the bound
    run_episode(record=True) holds to (MAX_RECORD_BYTES). Else the figures are drawn from
    the log, and one line on stderr says so."""
    from hfpc.sim.episode import MAX_RECORD_BYTES, check_record_memory

    try:
        check_record_memory(scenario)
    except ConfigError:
        print(f"hfpc: {scenario.n_steps} steps take more than {MAX_RECORD_BYTES / 1e9:.3g} GB in memory; "
              "the figures are drawn from the log", file=sys.stderr, flush=True)
        return False
    return True


def write_figures(result: EpisodeResult, log: Path, folder: Path) -> None:
    """Figures 1-6 (and a redundant arm's, :func:`hfpc.view.plots.figures`) into ``folder``,
    then a line on stdout naming it: from the rows the episode kept when it kept them (its
    series has the step record's names, the log's), else from its log ``log``; either way the
    same figures."""
    from hfpc.sim import record
    from hfpc.view.plots import plot_paper_figures, plot_states

    try:
        if set(record.NAMES) <= result.series.keys():
            figs = plot_states(result.series, folder)
        else:
            figs = plot_paper_figures(log, folder)
    except OSError as exc:  # a full disk after the log was closed
        raise StorageError(f"cannot write the figures to {str(folder)!r}: {exc.strerror or exc}") from None
    print(f"figures: {folder}/ ({len(figs)} PNG)")


def _default_name(s: Scenario) -> str:
    return f"{datetime.now():%Y%m%d-%H%M%S}-{s.plant}-{s.controller.replace('+', '_')}-seed{s.seed}"


def cmd_run(args: argparse.Namespace) -> int:
    import signal

    from hfpc.presets import preset
    from hfpc.sim.episode import run_episode
    from hfpc.sim.estimate import long_work_note

    preset(args.preset)  # the preset's name first, then its overrides
    if args.scenario is not None:
        check_path("--scenario", str(args.scenario))
    scenario = scenario_from_args(args, args.preset)
    out = check_path("--out", args.out) if args.out is not None else Path("runs") / args.preset
    name = check_name(args.name) if args.name is not None else _default_name(scenario)
    log_path = out / f"{name}.mcap"
    check_out_dir(out)
    check_outputs(log_path, None if args.no_plot else out / name, args.force)
    joints = check_buildable(scenario)
    options = options_from_args(args)
    outputs = open_outputs(options, scenario, args.force, joints)  # --live / --viewer / --video: refused here
    try:
        say(f"hfpc: {scenario.name} on {scenario.plant}, controller {scenario.controller}, "
            f"{scenario.duration:g} s at dt = {scenario.dt:g} s -> {log_path}")
        note = long_work_note(f"{scenario.n_steps:.3g} steps ({scenario.duration:g} s at dt = "
                              f"{scenario.dt:g} s)", [scenario], 1, options.pace)
        if note:
            print(note, file=sys.stderr, flush=True)
        keep = not args.no_plot and keeps_rows(scenario)
        with made_dirs(out):  # a refused run leaves no empty folder
            kw = outputs.episode_kwargs()
            result = run_episode(scenario, log_path=log_path, overwrite=args.force, record=keep, **kw)
    finally:
        outputs.close()  # the live server stops when the episode ends, on error too
    verdict = result.verdict
    print(result.metrics.table([("tracking", f"{verdict.level} ({verdict.reason})")]))
    complete = result.log_path is not None and result.log_path.suffix == ".mcap"
    for w in result.warnings:  # with the report on stdout: stderr carries only the one-line errors
        print(f"warning: {w}")
    if verdict.poor and result.ok:  # a diverged episode's own line says why
        print(f"hfpc: warning: {verdict.line()}", file=sys.stderr)
    if result.log_path is not None:
        print(f"log: {result.log_path}" + ("" if complete else " (unfinished: the readable prefix)"))
    if result.stop_signal is not None and result.ok:  # the signal came in the last step or at the close
        print(f"hfpc: {signal.Signals(result.stop_signal).name} arrived as the episode completed; its "
              f"log is closed, the figures are not drawn (hfpc plot {result.log_path} draws them)",
              file=sys.stderr)
        return 128 + result.stop_signal  # the shell's code for a signal: 130 SIGINT, 143 SIGTERM
    if not args.no_plot and complete and result.log_path is not None:
        write_figures(result, result.log_path, out / name)
    if not result.ok:
        print(f"hfpc: episode {result.metrics.status}: {result.metrics.reason}", file=sys.stderr)
        if result.metrics.status == "interrupted":
            return 128 + (result.stop_signal or signal.SIGINT)
        return 1
    if strict_fails(args.strict, verdict.level):
        print(f"hfpc: --strict {args.strict}: tracking {verdict.level}, exit 1", file=sys.stderr)
        return 1
    return 0
