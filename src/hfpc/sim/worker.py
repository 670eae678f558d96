"""A sweep's worker process: runs the episodes its sweep sends, one at a time (see
:mod:`hfpc.sim.pool` for the protocol and the signal rules).

Started by :class:`hfpc.sim.pool.Worker` with SIGINT and SIGTERM blocked; stdin and stdout
are the pipes to its sweep, and are moved aside at once (stdout then goes to stderr, so a
stray print cannot corrupt the pipe). Exit codes: 0 when its sweep said there is no more
work (or went away), 128 + the signal when a signal stopped it.
"""

from __future__ import annotations

import os
import signal
import sys
from multiprocessing.connection import Connection
from typing import Final, NoReturn

STOP_SIGNALS: Final = frozenset({signal.SIGINT, signal.SIGTERM})
PR_SET_PDEATHSIG: Final = 1
"""Linux's prctl option: the signal this process gets when the thread that started it exits."""


def _quit(signum: int, frame: object) -> NoReturn:
    """Start-up's handler: nothing is open yet, so a stop is an immediate, quiet exit."""
    os._exit(128 + signum)


def _die_with(parent: int) -> None:
    """SIGTERM when the sweep process dies, however it dies (Linux), so that an orphaned
    worker ends its episode with its log closed; exit now if it has already gone."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
        except (AttributeError, OSError):  # a libc without prctl: the sweep's reaping still holds
            pass
    if os.getppid() != parent:
        os._exit(128 + signal.SIGTERM)


def _pipes() -> tuple[Connection, Connection]:
    """The pipes to the sweep, moved off fds 0 and 1 (stdin then reads /dev/null, stdout
    writes to stderr)."""
    inbox = Connection(os.dup(0), writable=False)
    outbox = Connection(os.dup(1), readable=False)
    devnull = os.open(os.devnull, os.O_RDONLY)
    os.dup2(devnull, 0)
    os.close(devnull)
    os.dup2(2, 1)
    return inbox, outbox


def main(parent: int) -> NoReturn:
    """Serve episodes until the sweep says there are no more, or a signal stops this process."""
    keep_sigint = signal.getsignal(signal.SIGINT) is not signal.SIG_IGN  # a sweep started with it ignored
    for sig in STOP_SIGNALS:
        if sig != signal.SIGINT or keep_sigint:
            signal.signal(sig, _quit)
    _die_with(parent)
    inbox, outbox = _pipes()
    signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)  # a signal of the start-up ends it here

    from hfpc.errors import raise_terminated
    from hfpc.sim.sweep import EpisodeSpec, run_spec

    # from here a signal between episodes raises (KeyboardInterrupt, Terminated) and ends
    # this process below; within an episode the episode's own stop flag takes it
    signal.signal(signal.SIGTERM, raise_terminated)
    if keep_sigint:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        outbox.send(("ready",))
        while True:
            try:
                task = inbox.recv()
            except EOFError:  # no more work, or the sweep has gone
                os._exit(0)
            if not isinstance(task, EpisodeSpec):
                raise TypeError(f"a sweep worker takes EpisodeSpec, got {type(task).__name__}")
            index, metrics, stopped = run_spec(task)
            signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)  # the answer goes out whole
            try:
                outbox.send(("done", index, metrics, stopped))
            except BrokenPipeError:  # the sweep stopped and no longer reads
                pass
            if stopped is not None:
                os._exit(128 + stopped)
            signal.pthread_sigmask(signal.SIG_UNBLOCK, STOP_SIGNALS)
    except KeyboardInterrupt as exc:  # Terminated (SIGTERM) is one too
        os._exit(128 + int(getattr(exc, "signum", signal.SIGINT)))
    except (BrokenPipeError, EOFError):
        os._exit(0)
