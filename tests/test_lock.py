"""NameLock in one process: two NameLock objects on one path hold two flock open file
descriptions, so they conflict exactly as two runs do. The messages are what a user reads
when a second run is refused."""

from __future__ import annotations

import errno
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path

import pytest

from helpers import enospc
from hfpc.errors import ConfigError, StorageError
from hfpc.log.lock import NameLock, check_not_in_use, lock_path


def _open_fds() -> int:
    return len(os.listdir("/dev/fd"))


def _refusal(path: Path, pid: int | None) -> str:
    holder = f" (pid {pid})" if pid is not None else ""
    return (
        f"log name {path.name!r} in {str(path.parent)!r} is in use by a running episode{holder}; "
        "choose another --name or wait for it to end"
    )


@pytest.fixture
def log_path(tmp_path: Path) -> Path:
    return tmp_path / "ep.mcap"


@pytest.fixture
def foreign_holder(log_path: Path) -> Iterator[int]:
    """A lock held by something that is not a NameLock (it never wrote a pid): yields its fd."""
    fd = os.open(lock_path(log_path), os.O_RDWR | os.O_CREAT, 0o644)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    try:
        yield fd
    finally:
        os.close(fd)


def test_lock_file_sits_beside_the_log() -> None:
    assert lock_path(Path("/data/runs/ep.mcap")) == Path("/data/runs/.ep.mcap.lock")


def test_a_name_in_use_is_refused_naming_name_folder_and_pid(log_path: Path) -> None:
    first = NameLock(log_path).acquire()
    second = NameLock(log_path)
    fds = _open_fds()
    with pytest.raises(ConfigError) as err:
        second.acquire()
    assert str(err.value) == _refusal(log_path, os.getpid())
    assert not second.held and first.held
    assert _open_fds() == fds  # the refused attempt closed what it opened
    assert lock_path(log_path).read_text() == f"{os.getpid()}\n"  # the holder's file is untouched
    first.release()
    assert second.acquire().held
    second.release()


def test_holder_without_a_pid_is_refused_without_one(log_path: Path, foreign_holder: int) -> None:
    with pytest.raises(ConfigError) as err:
        NameLock(log_path).acquire()
    assert str(err.value) == _refusal(log_path, None)


def test_holder_with_garbage_in_its_file_is_refused_without_a_pid(
    log_path: Path, foreign_holder: int
) -> None:
    os.write(foreign_holder, b"\xff\xfe12\x00 not a pid")
    with pytest.raises(ConfigError) as err:
        NameLock(log_path).acquire()
    assert str(err.value) == _refusal(log_path, None)


def test_pid_with_surrounding_whitespace_is_named(log_path: Path, foreign_holder: int) -> None:
    os.write(foreign_holder, b"  4242 \n")
    with pytest.raises(ConfigError) as err:
        NameLock(log_path).acquire()
    assert str(err.value) == _refusal(log_path, 4242)


def test_lock_file_holds_this_pid_only_and_is_not_executable(log_path: Path) -> None:
    old = os.umask(0o022)
    try:
        lock = NameLock(log_path).acquire()
    finally:
        os.umask(old)
    assert (lock_path(log_path).stat().st_mode & 0o777) == 0o644
    assert lock_path(log_path).read_text() == f"{os.getpid()}\n"
    lock.release()


def test_a_stale_lock_file_is_reused_and_its_old_pid_overwritten(log_path: Path) -> None:
    """A SIGKILLed run leaves its lock file (with its pid, maybe longer than ours) behind."""
    lock_path(log_path).write_text("123456789012345678\n")
    with NameLock(log_path) as lock:
        assert lock.held
        assert lock_path(log_path).read_text() == f"{os.getpid()}\n"
    assert not lock.held
    assert not lock_path(log_path).exists()


def test_release_removes_the_file_and_is_idempotent(log_path: Path) -> None:
    lock = NameLock(log_path).acquire()
    fds = _open_fds()
    lock.release()
    assert not lock.held and not lock_path(log_path).exists()
    assert _open_fds() == fds - 1
    lock.release()
    assert not lock_path(log_path).exists()


def test_release_survives_a_lock_file_removed_by_hand(log_path: Path) -> None:
    lock = NameLock(log_path).acquire()
    lock_path(log_path).unlink()
    lock.release()
    assert not lock.held
    assert NameLock(log_path).acquire().held


def test_unacquired_lock_is_not_held_and_its_release_touches_nothing(log_path: Path) -> None:
    holder = NameLock(log_path).acquire()
    idle = NameLock(log_path)
    assert idle.held is False
    idle.release()  # must not remove the holder's lock file nor close anything
    assert lock_path(log_path).read_text() == f"{os.getpid()}\n"
    with pytest.raises(ConfigError, match="is in use by a running episode"):
        NameLock(log_path).acquire()
    holder.release()


def test_missing_folder_is_a_storage_error_naming_the_lock_file(tmp_path: Path) -> None:
    path = tmp_path / "missing" / "ep.mcap"
    with pytest.raises(StorageError) as err:
        NameLock(path).acquire()
    assert str(err.value) == f"cannot create the lock file '{lock_path(path)}': No such file or directory"
    assert not path.parent.exists()


def test_flock_failure_other_than_contention_propagates_and_closes_the_file(
    log_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """e.g. ENOLCK on a file system without locks: not reported as "in use"."""

    def flock(fd: int, op: int) -> None:
        raise OSError(errno.ENOLCK, os.strerror(errno.ENOLCK))

    monkeypatch.setattr(fcntl, "flock", flock)
    fds = _open_fds()
    with pytest.raises(OSError) as err:
        NameLock(log_path).acquire()
    assert err.value.errno == errno.ENOLCK
    assert _open_fds() == fds


def test_lock_file_removed_between_open_and_lock_is_retried(
    log_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The releasing run unlinks the file this run had just opened: the lock taken on that
    orphan would not stop a third run, so the file at the path is opened again."""
    real = fcntl.flock
    calls = []

    def flock(fd: int, op: int) -> None:
        real(fd, op)
        calls.append(fd)
        if len(calls) == 1:
            os.unlink(lock_path(log_path))

    monkeypatch.setattr(fcntl, "flock", flock)
    fds = _open_fds()
    lock = NameLock(log_path).acquire()
    monkeypatch.undo()
    assert len(calls) == 2 and lock.held
    assert _open_fds() == fds + 1  # the orphan's descriptor was closed
    assert lock_path(log_path).read_text() == f"{os.getpid()}\n"
    with pytest.raises(ConfigError) as err:  # the lock is on the file a third run opens
        NameLock(log_path).acquire()
    assert str(err.value) == _refusal(log_path, os.getpid())
    lock.release()


def test_lock_file_replaced_by_a_new_holder_is_refused(
    log_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Between this run's open and its lock, the holder released and a third run took the
    name on a new file: this run must see the new holder, not keep the orphan."""
    real = fcntl.flock
    third: list[NameLock] = []

    def flock(fd: int, op: int) -> None:
        real(fd, op)
        if not third:
            os.unlink(lock_path(log_path))
            third.append(NameLock(log_path))
            third[0].acquire()

    monkeypatch.setattr(fcntl, "flock", flock)
    fds = _open_fds()
    with pytest.raises(ConfigError) as err:
        NameLock(log_path).acquire()
    monkeypatch.undo()
    assert str(err.value) == _refusal(log_path, os.getpid())
    assert third[0].held
    assert _open_fds() == fds + 1  # only the third run's lock is open
    third[0].release()


def test_gives_up_when_the_lock_file_keeps_changing(log_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = fcntl.flock

    def flock(fd: int, op: int) -> None:
        real(fd, op)
        os.unlink(lock_path(log_path))

    monkeypatch.setattr(fcntl, "flock", flock)
    fds = _open_fds()
    lock = NameLock(log_path)
    with pytest.raises(ConfigError) as err:
        lock.acquire()
    monkeypatch.undo()
    assert str(err.value) == "log name 'ep.mcap' could not be locked (its lock file keeps changing)"
    assert not lock.held
    assert _open_fds() == fds


def test_check_not_in_use_of_a_free_name_leaves_nothing(log_path: Path) -> None:
    check_not_in_use(log_path)
    assert list(log_path.parent.iterdir()) == []


def test_check_not_in_use_in_a_missing_folder_creates_nothing(tmp_path: Path) -> None:
    check_not_in_use(tmp_path / "missing" / "ep.mcap")
    assert list(tmp_path.iterdir()) == []


def test_check_not_in_use_refuses_a_held_name_and_leaves_the_holder_alone(log_path: Path) -> None:
    holder = NameLock(log_path).acquire()
    with pytest.raises(ConfigError) as err:
        check_not_in_use(log_path)
    assert str(err.value) == _refusal(log_path, os.getpid())
    assert holder.held and lock_path(log_path).read_text() == f"{os.getpid()}\n"
    holder.release()


def test_a_full_disk_when_writing_the_pid_frees_the_name(
    log_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A StorageError naming the lock file, and the lock is dropped: the next run is not
    told the name is in use by this very process."""
    real = os.write

    def write(fd: int, data: bytes) -> int:
        raise enospc()

    monkeypatch.setattr(os, "write", write)
    before = _open_fds()
    refusal = r"^cannot write the lock file '.*\.ep\.mcap\.lock': No space left on device$"
    with pytest.raises(StorageError, match=refusal):
        NameLock(log_path).acquire()
    assert _open_fds() == before
    monkeypatch.setattr(os, "write", real)
    NameLock(log_path).acquire().release()
