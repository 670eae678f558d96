"""One running episode per log name: an OS lock on a lock file beside the log.

``.<name>.mcap.lock`` in the log's folder is locked with ``fcntl.flock`` (an
exclusive, non-blocking lock) for the episode's whole life, before the log or its
``.part`` is touched. The kernel drops the lock when the process ends, however it
ends (SIGKILL included), so a dead run never blocks the next one; a stale lock file
is only a file. The lock file is removed when the lock is released; to stay safe
against a run that opened the file just before the removal, a lock is only taken
once the locked file is still the one at the path (same inode).
"""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
from types import TracebackType

from hfpc.errors import ConfigError, StorageError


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
            try:
                fd = os.open(self.file, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
            except OSError as exc:
                raise StorageError(f"cannot create the lock file '{self.file}': {exc.strerror}") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                pid = _read_pid(fd)
                os.close(fd)
                raise ConfigError(
                    f"log name {self.path.name!r} in {str(self.path.parent)!r} is in use by a running "
                    f"episode{f' (pid {pid})' if pid else ''}; choose another --name or wait for it to end"
                ) from None
            except BaseException:
                os.close(fd)
                raise
            try:
                same = os.fstat(fd).st_ino == os.stat(self.file).st_ino
            except FileNotFoundError:
                same = False
            if not same:  # removed (and maybe re-created) by a run that just released it
                os.close(fd)
                continue
            try:
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
            except OSError as exc:  # a full disk: closing drops the lock, the name stays free
                os.close(fd)
                raise StorageError(f"cannot write the lock file '{self.file}': {exc.strerror}") from None
            self._fd = fd
            return self
        raise ConfigError(f"log name {self.path.name!r} could not be locked (its lock file keeps changing)")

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
