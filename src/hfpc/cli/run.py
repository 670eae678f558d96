"""``hfpc run PRESET``: one episode, logged to MCAP, its metrics printed, Figures 1-6 drawn."""

from __future__ import annotations

import argparse
import sys
from datetime import datetime
from pathlib import Path
from typing import Any

from hfpc.cli.common import add_scenario_flags, check_out_dir, scenario_from_args
from hfpc.errors import ConfigError, check_positive
from hfpc.presets import PRESETS
from hfpc.scenario import Scenario
from hfpc.view import LAYOUT
from hfpc.view.live import DEFAULT_PORT, HOST, EpisodeOutputs, OutputOptions, check_port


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
    add_scenario_flags(run)
    add_output_flags(run)
    run.set_defaults(func=cmd_run)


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
        rate=check_positive("--rate", rate) if rate is not None else None,
        viewer=bool(getattr(args, "viewer", False)),
        video=video,
        video_fps=check_positive("--video-fps", fps, "1/s") if fps is not None else 30.0,
        mp4=Path(mp4) if mp4 is not None else None,
    )



def open_outputs(args: argparse.Namespace, scenario: Any) -> EpisodeOutputs:
    """EpisodeOutputs of ``hfpc run``'s flags, with a one-line note of each on stdout."""
    options = options_from_args(args)
    out = EpisodeOutputs.open(options, scenario, overwrite=bool(getattr(args, "force", False)))
    if out.server is not None:
        url = f"ws://{HOST}:{out.port}"
        print(f"live: {url} at {options.pace:g}x real time (Foxglove: Open connection -> {url}; "
              f"layout: {LAYOUT})")
    if out.video is not None:
        backend = out.video.renderer.backend
        mp4 = f", MP4 {options.mp4}" if options.mp4 is not None else ""
        print(f"video: /camera/side at {options.video_fps:g} fps of simulation time ({backend}{mp4})")
    return out




def _default_name(s: Scenario) -> str:
    return f"{datetime.now():%Y%m%d-%H%M%S}-{s.plant}-{s.controller.replace('+', '_')}-seed{s.seed}"


def cmd_run(args: argparse.Namespace) -> int:
    from hfpc.presets import preset
    from hfpc.sim.build import make_sim
    from hfpc.sim.episode import run_episode

    preset(args.preset)  # the preset's name first, then its overrides
    scenario = scenario_from_args(args, args.preset)
    out = Path(args.out) if args.out is not None else Path("runs") / args.preset
    name = args.name or _default_name(scenario)
    if "/" in name or name in ("", ".", ".."):
        raise ConfigError(f"--name must be a plain file name, got {name!r}")
    log_path = out / f"{name}.mcap"
    check_out_dir(out)
    if log_path.exists() and not args.force:
        raise ConfigError(f"log {log_path} already exists; pass --force to overwrite it")
    make_sim(scenario)  # the model compiles and the controller builds, before any output
    outputs = open_outputs(args, scenario)  # --live / --viewer / --video: refused here, before any output
    try:
        out.mkdir(parents=True, exist_ok=True)
        print(
            f"hfpc: {scenario.name} on {scenario.plant}, controller {scenario.controller}, "
            f"{scenario.duration:g} s at dt = {scenario.dt:g} s -> {log_path}"
        )
        kw = outputs.episode_kwargs()
        result = run_episode(scenario, log_path=log_path, overwrite=args.force, record=False, **kw)
    finally:
        outputs.close()  # the live server stops when the episode ends, on error too
    print(result.metrics.table())
    for w in result.warnings:  # with the report on stdout: stderr carries only the one-line errors
        print(f"warning: {w}")
    if result.log_path is not None:
        print(f"log: {result.log_path}")
    if not args.no_plot and result.log_path is not None:
        from hfpc.view.plots import plot_paper_figures

        figs = plot_paper_figures(result.log_path, out / name)
        print(f"figures: {out / name}/ ({len(figs)} PNG)")
    if not result.ok:
        print(f"hfpc: episode {result.metrics.status}: {result.metrics.reason}", file=sys.stderr)
        return 130 if result.metrics.status == "interrupted" else 1
    return 0
