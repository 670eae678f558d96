"""What the reliability tests share: running hfpc in a subprocess (the checkout's code) or
in-process through hfpc.cli.main, and the checks of a refusal."""

from __future__ import annotations

import contextlib
import io
import os
import subprocess
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

HANG_S = 60.0
"""Upper bound [s] for what must return at once rather than hang or loop (a refusal, a
schedule computed in one step): generous, so a machine starved by other jobs still passes,
while a hang or an endless loop fails."""

SRC = Path(os.environ.get("HFPC_TEST_SRC") or Path(__file__).resolve().parents[1] / "src")
"""The hfpc source a subprocess runs (HFPC_TEST_SRC: another checkout's src, to see a test fail)."""


@dataclass
class Ran:
    code: int
    out: str
    err: str

    @property
    def err_lines(self) -> list[str]:
        return [line for line in self.err.splitlines() if line.strip()]


def env() -> dict[str, str]:
    """The environment of a subprocess: this checkout's src first on the path."""
    e = dict(os.environ)
    e["PYTHONPATH"] = str(SRC) + (os.pathsep + e["PYTHONPATH"] if e.get("PYTHONPATH") else "")
    e.pop("RUST_BACKTRACE", None)
    return e


def cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "hfpc", *args]


def hfpc(*args: str, cwd: Path, timeout: float = 120.0) -> Ran:
    """Run ``python -m hfpc ARGS`` in ``cwd`` and wait for it."""
    p = subprocess.run(cmd(*args), cwd=cwd, env=env(), capture_output=True, text=True, errors="replace",
                       timeout=timeout)
    return Ran(p.returncode, p.stdout, p.stderr)


def start(*args: str, cwd: Path) -> subprocess.Popen[str]:
    """Start ``python -m hfpc ARGS`` in ``cwd`` (its own session, pipes for output)."""
    return subprocess.Popen(cmd(*args), cwd=cwd, env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, errors="replace", start_new_session=True)


def wait_for(cond, timeout: float = 60.0, what: str = "condition") -> None:  # type: ignore[no-untyped-def]
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


def inproc(*args: str) -> Ran:
    """``hfpc.cli.main(ARGS)`` in this process (SystemExit from argparse counted as its code)."""
    from hfpc.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), \
            warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")  # a warning is a line on a user's stderr: counted as one
        try:
            code = main(list(args))
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    lines = "".join(f"{w.filename}:{w.lineno}: {w.category.__name__}: {w.message}\n" for w in caught)
    return Ran(code, out.getvalue(), err.getvalue() + lines)


def assert_refused(r: Ran) -> None:
    """Exit 2 with one stderr line, no traceback."""
    assert r.code == 2, (r.code, r.out, r.err)
    assert "Traceback" not in r.err, r.err
    assert len(r.err_lines) == 1, r.err


def assert_clean(r: Ran) -> None:
    """No traceback, no Rust panic, no SDK error print."""
    for bad in ("Traceback", "panicked", "PanicException", "error logging message", "McapError"):
        assert bad not in r.err, r.err


class Watched:
    """A process started by :func:`start` whose output is read as it comes (by two threads),
    so a test can wait for a line on stderr while the process runs."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        import threading

        self.proc = proc
        self.out_lines: list[str] = []
        self.err_lines: list[str] = []
        self._readers = [threading.Thread(target=self._read, args=(stream, lines), daemon=True)
                         for stream, lines in ((proc.stdout, self.out_lines), (proc.stderr, self.err_lines))]
        for t in self._readers:
            t.start()

    @staticmethod
    def _read(stream: Any, lines: list[str]) -> None:
        for line in stream:
            lines.append(line.rstrip("\n"))

    def has_line(self, text: str) -> bool:
        return any(text in line for line in self.err_lines)

    def finish(self, timeout: float = 120.0) -> Ran:
        """Wait for the process to end (killing its group after ``timeout`` s) and for its
        output to close, and return what it printed. A process it started that still holds
        its stdout or stderr fails the test (its streams are left open then: closing a
        stream another thread is reading would block for ever)."""
        try:
            self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, 9)
            self.proc.wait()
            raise AssertionError(f"still running after {timeout} s; stderr: {self.err_lines}") from None
        for t in self._readers:
            t.join(timeout=30)
        if any(t.is_alive() for t in self._readers):
            raise AssertionError(f"a process started by pid {self.proc.pid} still holds its output")
        for stream in (self.proc.stdout, self.proc.stderr):
            if stream is not None:
                stream.close()
        return Ran(self.proc.returncode, "".join(f"{line}\n" for line in self.out_lines),
                   "".join(f"{line}\n" for line in self.err_lines))


def group_alive(pgid: int) -> list[str]:
    """The processes still running in the process group ``pgid`` (zombies, which hold nothing
    but their pid, are not counted), as 'pid cmdline'."""
    import psutil

    out = []
    for p in psutil.process_iter(["pid", "status", "cmdline"]):
        try:
            if os.getpgid(p.pid) == pgid and p.info["status"] != psutil.STATUS_ZOMBIE:
                out.append(f"{p.pid} {' '.join(p.info['cmdline'] or [])[:120]}")
        except (ProcessLookupError, psutil.Error):
            pass
    return out
