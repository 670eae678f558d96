"""``hfpc plot LOG.mcap``: the paper's Figures 1-5 and Fig. 6 from a log alone.

Anything but a complete hfpc log is refused in one line with exit code 2 (a missing
file, a directory, an empty file, a file that is not MCAP, an MCAP file without hfpc's
/hfpc/state channel); a ``.part`` or a truncated log is drawn from its readable prefix,
with a line that says how much was read.
"""

from __future__ import annotations

import argparse
import stat
from pathlib import Path
from typing import Any

from hfpc.cli.common import check_out_dir, check_path
from hfpc.errors import ConfigError, HfpcError, StorageError

MCAP_MAGIC = b"\x89MCAP0\r\n"


def add_plot_parser(sub: Any) -> None:
    plot = sub.add_parser("plot", help="regenerate the paper's Figures 1-5 and Fig. 6 from a log")
    plot.add_argument("log", metavar="LOG.mcap")
    plot.add_argument("--out", default=None, metavar="DIR",
                      help="folder for the PNGs (default: LOG without .mcap)")
    plot.set_defaults(func=cmd_plot)


def check_log_file(log: Path) -> None:
    """ConfigError unless ``log`` is a regular file that starts with the MCAP magic."""
    try:
        st = log.stat()
        if not stat.S_ISREG(st.st_mode):
            kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
            raise ConfigError(f"LOG must be an .mcap file, got {str(log)!r} ({kind})")
        if st.st_size == 0:
            raise ConfigError(f"LOG {str(log)!r} is empty (0 bytes): not an MCAP log")
        with open(log, "rb") as f:
            head = f.read(len(MCAP_MAGIC))
    except FileNotFoundError:
        raise ConfigError(f"LOG must be an existing .mcap file, got {str(log)!r} (not found)") from None
    except OSError as exc:
        raise ConfigError(f"LOG {str(log)!r} cannot be read ({exc.strerror})") from None
    if head != MCAP_MAGIC:
        raise ConfigError(f"LOG {str(log)!r} is not an MCAP file (it does not start with the MCAP magic)")


def cmd_plot(args: argparse.Namespace) -> int:
    from hfpc.log.reader import read_metadata, read_states
    from hfpc.log.writer import PART_SUFFIX
    from hfpc.view.plots import plot_states

    log = check_path("LOG", args.log)
    check_log_file(log)
    if args.out:
        out = check_path("--out", args.out)
    else:
        out = Path(str(log).removesuffix(PART_SUFFIX)).with_suffix("")
        if out == log:
            out = log.with_name(log.name + "-figures")
    check_out_dir(out)
    unfinished = log.name.endswith(PART_SUFFIX)
    try:
        try:
            states = read_states(log, recover=unfinished)
        except HfpcError:
            raise
        except Exception:
            if unfinished:
                raise
            unfinished = True  # a truncated log: no summary or footer, read its prefix
            states = read_states(log, recover=True)
        meta = read_metadata(log, recover=True) if unfinished else {}
    except HfpcError as exc:
        raise ConfigError(f"LOG {str(log)!r} cannot be read as an hfpc log: {exc}") from None
    except Exception as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ConfigError(f"LOG {str(log)!r} cannot be read as an hfpc log ({type(exc).__name__}: {first})") \
            from None
    n = len(states["t"])
    if n == 0:
        what = "its readable prefix has" if unfinished else "it has"
        raise ConfigError(f"LOG {str(log)!r}: {what} no /hfpc/state messages (not an hfpc episode log?)")
    if unfinished:
        duration = meta.get("scenario", {}).get("duration")
        of = f" of the episode's {float(duration):g} s" if duration else ""
        print(f"hfpc plot: {log} is unfinished; read its readable prefix: {n} states, "
              f"t = {states['t'][0]:g} to {states['t'][-1]:.3f} s{of}")
    try:
        figures = plot_states(states, out, follow_link=bool(args.out))  # a named --out may be a link
    except OSError as exc:
        raise StorageError(f"cannot write the figures to {str(out)!r}: {exc.strerror or exc}") from None
    for f in figures:
        print(f)
    return 0
