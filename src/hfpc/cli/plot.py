"""``hfpc plot LOG.mcap``: the paper's Figures 1-5 from a log alone."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hfpc.errors import ConfigError


def add_plot_parser(sub: Any) -> None:
    plot = sub.add_parser("plot", help="regenerate the paper's Figures 1-5 from a log")
    plot.add_argument("log", metavar="LOG.mcap")
    plot.add_argument("--out", default=None, metavar="DIR",
                      help="folder for the PNGs (default: LOG without .mcap)")
    plot.set_defaults(func=cmd_plot)


def cmd_plot(args: argparse.Namespace) -> int:
    from hfpc.view.plots import plot_paper_figures

    log = Path(args.log)
    if not log.is_file():
        raise ConfigError(f"LOG must be an existing .mcap file, got {str(log)!r}")
    out = Path(args.out) if args.out else log.with_suffix("")
    for f in plot_paper_figures(log, out):
        print(f)
    return 0
