"""hfpc command line: run the paper's scenario and its variants, plot a log, sweep a grid.

  hfpc run paper                         the paper scenario in MuJoCo, log + figures
  hfpc run paper --plant ideal           on the paper's own analytic plant
  hfpc run paper --wall-stiffness 2e4 --mass-scale 0.8
  hfpc plot runs/paper/NAME.mcap         Figures 1-6 from a log
  hfpc sweep --grid mass_scale=0.8,1,1.2 --controllers paper,raibert-craig
  hfpc params                            every scenario parameter, its unit and bounds
  hfpc info                              the compiled model

Exit codes: 0 the episode completed, 1 it diverged or failed (a failed write too),
2 bad input (nothing was run), 130 interrupted (Ctrl-C), 143 terminated (SIGTERM).
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from typing import NoReturn

import hfpc
from hfpc.cli.plot import add_plot_parser
from hfpc.cli.run import add_run_parser
from hfpc.cli.sweep import add_sweep_parser
from hfpc.errors import HfpcError, StorageError


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def cmd_params(_: argparse.Namespace) -> int:
    from hfpc.scenario import markdown_table

    print(markdown_table(), end="")
    return 0


def cmd_info(_: argparse.Namespace) -> int:
    from hfpc.model.plant import build_plant
    from hfpc.presets import preset

    s = preset("paper")
    plant = build_plant(s)
    m = plant.model
    print(f"model: {s.model}")
    print(f"nq={m.nq} nv={m.nv} nu={m.nu} bodies={m.nbody} dt={m.opt.timestep} s")
    print(f"link masses [kg]: {m.body_mass[1:].tolist()}, "
          f"joint damping [N m s/rad]: {m.dof_damping.tolist()}")
    print(f"wall stiffness {s.wall_stiffness:g} N/m, solref {m.pair_solref[0].tolist()}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="hfpc", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"hfpc {hfpc.__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    add_run_parser(sub)
    add_plot_parser(sub)
    add_sweep_parser(sub)
    params = sub.add_parser("params", help="print every scenario parameter (Markdown table)")
    params.set_defaults(func=cmd_params)
    info = sub.add_parser("info", help="print the compiled model's summary")
    info.set_defaults(func=cmd_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command; return its exit code (SystemExit from argparse for --help and usage errors)."""
    from hfpc.sim.episode import Terminated, raise_terminated

    parser = build_parser()
    args = parser.parse_args(argv)
    check_values(parser, args)
    previous = None
    if threading.current_thread() is threading.main_thread():
        # SIGTERM (timeout, systemd, batch schedulers) is handled like Ctrl-C
        previous = signal.signal(signal.SIGTERM, raise_terminated)
    try:
        return int(args.func(args))
    except StorageError as exc:
        print(f"hfpc: error: {one_line(exc)}", file=sys.stderr)
        return 1
    except HfpcError as exc:
        print(f"hfpc: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # stdout closed early (hfpc ... | head): stop quietly
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())  # the flush at exit must not fail again
            os.close(devnull)
        except (OSError, ValueError, AttributeError):  # stdout is not a file (redirected in-process)
            pass
        return 1
    except Terminated:
        print("hfpc: terminated (SIGTERM)", file=sys.stderr)
        return 128 + signal.SIGTERM
    except KeyboardInterrupt:
        print("hfpc: interrupted", file=sys.stderr)
        return 130
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


APPEND_FLAGS = ("grid", "set")
"""Destinations of repeatable flags (lists of strings); every other value is a string or a flag."""


def check_values(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Refuse what argparse lets through as a list: ``--out=--`` parses to [] (CPython's
    argparse), which no command expects."""
    for key, value in vars(args).items():
        if not isinstance(value, list):
            continue
        if key not in APPEND_FLAGS or any(not isinstance(v, str) for v in value):
            parser.error(f"--{key.removeprefix('sc_').replace('_', '-')} needs a value other than '--'")


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (its lines joined)."""
    return " ".join(str(exc).split())
