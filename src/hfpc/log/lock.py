"""One running episode per log name: an OS lock on a lock file beside the log.

``.<name>.mcap.lock`` in the log's folder is locked with ``fcntl.flock`` (an
exclusive, non-blocking lock) for the episode's whole life, before the log or its
``.part`` is touched. The kernel drops the lock when the process ends, however it
ends (SIGKILL included), so a dead run never blocks the next one; a stale lock file
is only a file. The lock file is removed when the lock is released; to stay safe
against a run that opened the file just before the removal, a lock is only taken
once the locked file is still the one at the path (same inode).

The lock file sits in a folder others may write to, so it is opened without following a
link (``O_NOFOLLOW``) and must be a plain file with one name: a link, a FIFO, a folder or a
hard link planted there is refused in one line, never truncated. Its pid is written only
once it is locked; a write that fails (a full disk) removes the file again.
"""

from __future__ import annotations

import errno
import fcntl
import os
import stat
from pathlib import Path
from types import TracebackType

from hfpc.errors import ConfigError, StorageError
from hfpc.safe_files import link_refused


def lock_path(path: Path) -> Path:
    """The lock file of the log ``path``: ``.<name>.mcap.lock`` beside it."""
    return path.with_name(f".{path.name}.lock")


class NameLock:
    """An exclusive lock on the log name ``path`` (``acquire`` refuses a name in use)."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.file = lock_path(self.path)
        self._fd: int | None = None

    def acquire(self) -> NameLock:
        """Take the lock, or raise ConfigError naming the running episode's pid."""
        for _ in range(100):
            fd = self._open()
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                pid = _read_pid(fd)
                os.close(fd)
                raise ConfigError(self.in_use(pid)) from None
            except BaseException:
                os.close(fd)
                raise
            try:
                same = os.fstat(fd).st_ino == os.lstat(self.file).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # removed (and maybe re-created) by a run that just released it
                os.close(fd)
                continue
            try:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
            except OSError as exc:  # a full disk: no empty lock file stays, the name stays free
                try:
                    os.unlink(self.file)
                finally:
                    os.close(fd)
                raise StorageError(f"cannot write the lock file '{self.file}': {exc.strerror}") from None
            self._fd = fd
            return self
        raise ConfigError(f"{self.name()} could not be locked (its lock file keeps changing)")

    def _open(self) -> int:
        """The lock file, created if missing, never through a link (see the module docstring)."""
        flags = os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW | os.O_NONBLOCK
        try:
            fd = os.open(self.file, flags, 0o644)
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise link_refused("the lock file", self.file) from None
            if exc.errno == errno.EISDIR:
                raise self._not_plain("a folder") from None
            raise StorageError(f"cannot create the lock file '{self.file}': {exc.strerror}") from None
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_nlink != 1:
            os.close(fd)
            regular = stat.S_ISREG(st.st_mode)
            raise self._not_plain(f"{st.st_nlink} hard links" if regular else "not a regular file")
        return fd

    def _not_plain(self, shown: str) -> ConfigError:
        return ConfigError(f"the lock file must be a regular file with one name, got {str(self.file)!r} "
                           f"({shown}); remove it")

    def name(self) -> str:
        """What is locked, for messages."""
        return f"log name {self.path.name!r}"

    def in_use(self, pid: int | None) -> str:
        """The refusal when another process holds the lock (``pid``, if it wrote one)."""
        return (f"{self.name()} in {str(self.path.parent)!r} is in use by a running "
                f"episode{f' (pid {pid})' if pid else ''}; choose another --name or wait for it to end")

    def release(self) -> None:
        """Remove the lock file and drop the lock (idempotent)."""
        if self._fd is None:
            return
        fd, self._fd = self._fd, None
        try:
            os.unlink(self.file)
        except FileNotFoundError:
            pass
        finally:
            os.close(fd)

    @property
    def held(self) -> bool:
        return self._fd is not None

    def __enter__(self) -> NameLock:
        return self.acquire()

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.release()


class SweepLock(NameLock):
    """A sweep's lock on its output folder ``out``: ``out/.sweep.lock``, held from before the
    folder's results and logs are looked at until they are written."""

    def __init__(self, out: Path) -> None:
        super().__init__(Path(out) / "sweep")
        self.file = Path(out) / SWEEP_LOCK

    def name(self) -> str:
        return f"--out {str(self.path.parent)!r}"

    def in_use(self, pid: int | None) -> str:
        return (f"{self.name()} is in use by a running sweep{f' (pid {pid})' if pid else ''}; "
                "choose another --out or wait for it to end")


SWEEP_LOCK = ".sweep.lock"
"""The lock file of a sweep's output folder."""


def check_not_in_use(path: Path) -> None:
    """ConfigError if a running episode holds the name ``path`` (takes and drops the lock;
    the lock file is removed again, or never made if the folder does not exist)."""
    if not Path(path).parent.is_dir():
        return
    NameLock(path).acquire().release()


def _read_pid(fd: int) -> int | None:
    try:
        text = os.pread(fd, 32, 0).decode("ascii", "replace").strip()
        return int(text) if text.isdigit() else None
    except OSError:
        return None
