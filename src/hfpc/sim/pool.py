"""The worker processes of a parallel sweep: started, fed one episode at a time, and
stopped and reaped however the sweep ends.

Each worker is this interpreter running :mod:`hfpc.sim.worker` with this process's
``sys.path``; it talks over its stdin and stdout pipes (:mod:`multiprocessing.connection`
framing): this process sends an :class:`~hfpc.sim.sweep.EpisodeSpec`, the worker answers
``("done", index, metrics, stop_signal)`` and waits for the next. Nothing else is started
(no forkserver, no resource tracker), and the queue stays here, so its length changes
nothing about stopping. Workers stay in this process's group: a terminal's Ctrl-C or
Ctrl-Z and a scheduler's signal to the group reach them as they reach any command.

Signals, whichever processes get them, however often, at any moment:

- a worker starts with SIGINT and SIGTERM blocked (they are blocked here while it is
  started, and a new process inherits the mask); one that came during its start-up is
  taken once its handlers are set, and ends it at once, quietly;
- in an episode, the episode's stop flag ends it at its next step with its log closed (a
  repeated SIGTERM is ignored there); the worker reports it and exits with 128 + the
  signal; between episodes a signal ends the worker the same way;
- a worker that exits so, with or without a report, stops the sweep: a signal to any
  process of a sweep stops all of it;
- when this process stops (its own SIGINT or SIGTERM, a stopped worker, an error) it holds
  both signals, sends SIGTERM once to each worker still running, waits up to REAP_GRACE_S
  for them to close their logs, SIGKILLs any left, reaps every one, then raises; a signal
  that came meanwhile is the same request and is dropped when the stop was a signal;
- a worker whose sweep process dies, even by SIGKILL, gets SIGTERM from the kernel
  (Linux's PR_SET_PDEATHSIG, :mod:`hfpc.sim.worker`).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from multiprocessing.connection import Connection, wait
from typing import Any, Final, Protocol

from hfpc.errors import HfpcError


class Task(Protocol):
    """What the pool sends a worker (a sweep's EpisodeSpec): picklable, with its index in
    the results."""

    @property
    def index(self) -> int: ...


LostRow = Callable[[str], dict[str, Any]]
"""The result row of an episode whose worker ended without answering, from the reason."""

STOP_SIGNALS: Final = frozenset({signal.SIGINT, signal.SIGTERM})
REAP_GRACE_S: Final = 30.0
"""How long stopped workers get to end their episode and close its log before SIGKILL [s]
(an episode ends at its next step: milliseconds, unless the machine is starved)."""

_BOOT: Final = "import sys, json; sys.path[:] = json.loads(sys.argv[1]); " \
    "from hfpc.sim.worker import main; main(int(sys.argv[2]))"


@contextmanager
def held_signals() -> Iterator[None]:
    """SIGINT and SIGTERM blocked in this thread for the block (a no-op off the main thread,
    where Python never runs signal handlers)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def stop_code(returncode: int) -> int | None:
    """The signal a worker's exit code says it was stopped by (128 + n from its own exit, or
    -n when the signal's default action ended it), else None."""
    for sig in STOP_SIGNALS:
        if returncode in (128 + sig, -sig):
            return int(sig)
    return None


def stop_exception(sig: int) -> KeyboardInterrupt:
    """What this process raises for a sweep stopped by ``sig``."""
    from hfpc.errors import Terminated

    return Terminated() if sig == signal.SIGTERM else KeyboardInterrupt()


def start(workers: list[Worker], slot: int | None = None) -> Worker:
    """A new worker, entered in ``workers`` (at ``slot``, else at the end) with SIGINT and
    SIGTERM held, so no signal can come between its start and its entry: whatever stops
    the sweep then finds it."""
    with held_signals():
        w = Worker()
        if slot is None:
            workers.append(w)
        else:
            workers[slot] = w
    return w


class Worker:
    """One worker process and its two pipes (see the module docstring); made by :func:`start`."""

    def __init__(self) -> None:
        to_r, to_w = os.pipe()
        from_r, from_w = os.pipe()
        try:
            # started with SIGINT and SIGTERM held (see start()): the worker inherits the mask
            self.proc = subprocess.Popen(
                [sys.executable, "-I", "-c", _BOOT, json.dumps(sys.path), str(os.getpid())],
                stdin=to_r, stdout=from_w, close_fds=True,
            )
        except BaseException:
            for fd in (to_w, from_r):
                os.close(fd)
            raise
        finally:
            os.close(to_r)
            os.close(from_w)
        self.inbox = Connection(to_w, readable=False)
        self.outbox = Connection(from_r, writable=False)
        self.started = False
        self.task: Task | None = None

    def give(self, task: Task | None) -> None:
        """Send the next episode, or (None) tell the worker there is none: it exits."""
        self.task = task
        try:
            if task is None:
                self.inbox.close()
            else:
                self.inbox.send(task)
        except BrokenPipeError:  # it has just ended: its outbox's EOF says how (see _replace)
            pass

    def close(self) -> None:
        """Close this process's ends of the pipes (idempotent)."""
        for conn in (self.inbox, self.outbox):
            if not conn.closed:
                conn.close()


def run_pool(episodes: Sequence[Task], n: int, on_result: Callable[[], None],
             lost: LostRow) -> dict[int, dict[str, Any]]:
    """Run ``episodes`` on ``n`` worker processes; their metrics by episode index.

    ``on_result`` is called after each episode; ``lost`` makes the row of an episode whose
    worker ended during it. Raises KeyboardInterrupt / Terminated when
    a signal stopped the sweep, HfpcError when a worker cannot start; every worker is gone
    when this returns or raises.
    """
    pending = deque(episodes)
    results: dict[int, dict[str, Any]] = {}
    workers: list[Worker] = []
    try:
        while len(workers) < min(n, len(pending)):
            start(workers)
        for w in workers:
            w.give(pending.popleft())
        while any(w.task is not None for w in workers):
            busy = {w.outbox: w for w in workers if w.task is not None}
            for conn in wait(list(busy)):
                w = busy[conn]  # type: ignore[index]
                try:
                    msg = w.outbox.recv()
                except EOFError:
                    _replace(workers, workers.index(w), results, pending, lost)
                    continue
                if msg[0] == "ready":
                    w.started = True
                    continue
                _kind, index, metrics, stopped = msg
                results[index] = metrics
                on_result()
                if stopped is not None:
                    raise stop_exception(stopped)
                w.give(pending.popleft() if pending else None)
    except BaseException as exc:
        stop_all(workers, signal_of(exc))
        raise
    finally:
        for w in workers:
            w.close()
    _wait_all(workers)
    return results


def _replace(workers: list[Worker], slot: int, results: dict[int, dict[str, Any]],
             pending: deque[Task], lost: LostRow) -> None:
    """The worker at ``slot`` ended without answering: the sweep stops if a signal ended it,
    fails if it never started; otherwise its episode is recorded as failed and a new worker
    takes the next one."""
    w = workers[slot]
    code = w.proc.wait()
    w.close()
    sig = stop_code(code)
    if sig is not None:
        raise stop_exception(sig)
    if not w.started:
        raise HfpcError(f"a sweep worker process ended while starting (exit code {code}); "
                        f"check that '{sys.executable} -c \"import hfpc.sim.worker\"' works")
    if w.task is not None:
        results[w.task.index] = lost(f"the worker process ended during the episode (exit code {code})")
    w.task = None
    if pending:
        start(workers, slot).give(pending.popleft())


def signal_of(exc: BaseException) -> int | None:
    """The signal an exception stands for: SIGTERM for Terminated, SIGINT for KeyboardInterrupt."""
    if isinstance(exc, KeyboardInterrupt):
        return int(getattr(exc, "signum", signal.SIGINT))
    return None


def stop_all(workers: Sequence[Worker], by_signal: int | None, grace_s: float = REAP_GRACE_S) -> None:
    """Stop and reap every worker (see the module docstring), with SIGINT and SIGTERM held."""
    with held_signals():
        alive = [w for w in workers if w.proc.poll() is None]
        for w in alive:
            w.close()  # an idle worker reads EOF; a busy one's answer is not wanted any more
            _kill(w, signal.SIGTERM)
        deadline = time.monotonic() + grace_s
        for w in alive:
            try:
                w.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                _kill(w, signal.SIGKILL)
                w.proc.wait()
        if by_signal is not None and threading.current_thread() is threading.main_thread():
            while signal.sigtimedwait(STOP_SIGNALS, 0) is not None:
                pass  # the same request again (a group signal, a scheduler's repeat)


def _kill(w: Worker, sig: int) -> None:
    try:
        w.proc.send_signal(sig)
    except ProcessLookupError:
        pass


def _wait_all(workers: Sequence[Worker]) -> None:
    """Reap the workers of a sweep that ended normally (each exits once told there is no
    more work); any still running after REAP_GRACE_S is stopped as on an error."""
    deadline = time.monotonic() + REAP_GRACE_S
    for w in workers:
        try:
            w.proc.wait(timeout=max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            stop_all(workers, None)
            return
