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
from hfpc.errors import HfpcError, StorageError

STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}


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
    from hfpc.cli.plot import add_plot_parser
    from hfpc.cli.run import add_run_parser
    from hfpc.cli.sweep import add_sweep_parser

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
    """Run one command; return its exit code (SystemExit from argparse for --help and usage errors).

    Ctrl-C and SIGTERM are held (blocked) from the first line until the handlers are in
    place: one that comes while the modules load (the first ~0.5 s) is taken then, and
    ends the command with its one line and code, not a traceback.
    """
    on_main = threading.current_thread() is threading.main_thread()
    held = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS) if on_main else None
    previous = None
    try:
        from hfpc.errors import raise_terminated

        parser = build_parser()
        if on_main:
            # SIGTERM (timeout, systemd, batch schedulers) is handled like Ctrl-C
            previous = signal.signal(signal.SIGTERM, raise_terminated)
        if held is not None:
            mask, held = held, None
            signal.pthread_sigmask(signal.SIG_SETMASK, mask)  # a signal held so far arrives here
        args = parser.parse_args(argv)
        check_values(parser, args)
        return int(args.func(args))
    except StorageError as exc:
        print(f"hfpc: error: {one_line(exc)}", file=sys.stderr)
        return 1
    except HfpcError as exc:
        print(f"hfpc: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # stdout closed early (hfpc ... | head): stop quietly
        quiet_stdout()
        return 1
    except OSError as exc:  # a write no other handler took: stdout refusing a line after the work
        what = f"'{exc.filename}'" if exc.filename else "the report to stdout"
        if not exc.filename:
            quiet_stdout()
        print(f"hfpc: error: cannot write {what}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt as exc:  # Terminated (SIGTERM) is one too
        if getattr(exc, "signum", signal.SIGINT) == signal.SIGTERM:
            print("hfpc: terminated (SIGTERM)", file=sys.stderr)
            return 128 + signal.SIGTERM
        print("hfpc: interrupted", file=sys.stderr)
        return 128 + signal.SIGINT
    finally:
        if held is not None:
            signal.pthread_sigmask(signal.SIG_SETMASK, held)
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def quiet_stdout() -> None:
    """Point stdout at /dev/null after it failed, so the flush at exit cannot fail again and
    print Python's "Exception ignored" lines."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # stdout is not a file (redirected in-process)
        pass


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
