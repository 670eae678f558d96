"""Files hfpc creates or replaces in a user's folder, never through a link.

Whoever can write to a shared output folder can plant a symbolic link where hfpc is about
to write (``runs/paper/.x.mcap.lock -> ~/.bashrc``); a write that follows it overwrites the
link's target with the rights of whoever runs hfpc. So:

- a new file is created with ``O_CREAT | O_EXCL | O_NOFOLLOW`` (:func:`create_new`): the
  kernel refuses any name that exists, a link (even a dangling one) included, so what is
  opened is the file just made;
- a file that replaces another is written under a temporary name and renamed over it
  (:meth:`Folder.replace_all`): ``rename`` replaces a link itself, never its target, and a
  write that fails (a full disk) removes its temporary file, so what stays is the old file
  or the whole new one, never a half-written one;
- a folder hfpc names itself (the figures' ``<out>/<name>``, a sweep's ``mcap/``) is opened
  with ``O_DIRECTORY | O_NOFOLLOW`` and written relative to that descriptor
  (:class:`Folder`): a link there is refused in one line, and swapping the folder for a link
  after the check changes nothing. A folder the user names (``--out``) may be a link: that
  is the user's own choice.
"""

from __future__ import annotations

import errno
import os
import secrets
import stat
from collections.abc import Callable, Sequence
from pathlib import Path
from types import TracebackType
from typing import BinaryIO, Final

from hfpc.errors import ConfigError, HfpcError

MAX_PATH: Final = 3000
"""Longest path hfpc accepts for an input or output [bytes]; PATH_MAX is 4096 on Linux."""

NEW_FILE: Final = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC
"""Flags of every file hfpc creates: a new one, never an existing name or a link."""

Writer = Callable[[BinaryIO], object]


def check_path(what: str, text: str | os.PathLike[str]) -> Path:
    """A path given by a user, or a one-line ConfigError naming ``what``: not empty, no NUL
    byte, encodable, no component longer than 255 bytes and at most MAX_PATH bytes in all."""
    text = os.fspath(text)
    if text == "":
        raise ConfigError(f"{what} must be a path, got ''")
    try:
        raw = os.fsencode(text)
    except UnicodeError:
        raise ConfigError(f"{what} must be an encodable path, got {text!r}") from None
    if b"\0" in raw:
        raise ConfigError(f"{what} must not contain a NUL byte, got {text!r}")
    if len(raw) > MAX_PATH or any(len(part) > 255 for part in raw.split(b"/")):
        raise ConfigError(
            f"{what} is too long (at most {MAX_PATH} bytes, 255 per name), got {len(raw)} bytes"
        )
    return Path(text)


def link_refused(what: str, path: Path) -> ConfigError:
    """The one-line refusal of a symbolic link found where hfpc writes."""
    return ConfigError(
        f"{what} must not be a symbolic link, got {str(path)!r} (hfpc does not write through "
        "links: remove it or choose another name)"
    )


def create_new(path: Path | str, mode: int = 0o644, *, dir_fd: int | None = None) -> int:
    """A descriptor of the new file ``path`` (relative to ``dir_fd`` if given), opened for
    writing. FileExistsError if the name exists, as a file, a folder or a link."""
    return os.open(path, NEW_FILE, mode, dir_fd=dir_fd)


def kind_at(path: Path, dir_fd: int | None = None) -> str | None:
    """What is at ``path`` without following a link: "file", "link", "folder", "other" or
    None (nothing)."""
    try:
        mode = os.lstat(path, dir_fd=dir_fd).st_mode
    except FileNotFoundError:
        return None
    if stat.S_ISLNK(mode):
        return "link"
    if stat.S_ISDIR(mode):
        return "folder"
    return "file" if stat.S_ISREG(mode) else "other"


def check_replaceable(what: str, path: Path, dir_fd: int | None = None) -> None:
    """ConfigError unless ``path`` is free or a file or link hfpc may replace by rename (a
    folder, a FIFO or a device at that name cannot be)."""
    kind = kind_at(path, dir_fd)
    if kind in ("folder", "other"):
        shown = "a folder" if kind == "folder" else "not a regular file"
        raise ConfigError(f"{what} must name a file hfpc can replace, got {str(path)!r} ({shown})")


class Folder:
    """A folder opened once and written relative to its descriptor (see the module docstring).

    follow_link: whether ``path`` itself may be a link (a folder the user named); else a
    link there is refused. create: make it (and its missing parents) if it does not exist;
    a folder made here is removed again when a write into it fails and leaves it empty.
    """

    def __init__(self, path: Path, *, what: str, follow_link: bool = False, create: bool = False) -> None:
        self.path = check_path(what, path)
        self.what = what
        self.created = False
        if create and kind_at(self.path) is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            try:
                os.mkdir(self.path)  # never follows: an existing name, a link included, is EEXIST
                self.created = True
            except FileExistsError:
                pass
        flags = os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC | (0 if follow_link else os.O_NOFOLLOW)
        try:
            self.fd: int | None = os.open(self.path, flags)
        except OSError as exc:
            if exc.errno not in (errno.ELOOP, errno.ENOTDIR):  # a link is either, by its target
                raise
            if kind_at(self.path) == "link":
                raise link_refused(what, self.path) from None
            raise ConfigError(f"{what} must be a folder, got {str(self.path)!r} (a file)") from None

    def replace_all(self, items: Sequence[tuple[str, Writer]]) -> list[Path]:
        """Write each (name, write) item under a temporary name, then rename them all into
        place; if any write fails, remove every temporary file (and the folder, if made here
        and now empty) and raise. Returns the paths written."""
        if self.fd is None:
            raise HfpcError(f"replace_all after close() of {self.path}")
        for name, _ in items:
            check_replaceable(f"{self.what} entry", self.path / name, self.fd)
        temps: list[tuple[str, str]] = []
        try:
            for name, write in items:
                temp = f".{name}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
                fd = create_new(temp, dir_fd=self.fd)
                temps.append((temp, name))
                with os.fdopen(fd, "wb") as f:
                    write(f)
            for temp, name in temps:
                os.replace(temp, name, src_dir_fd=self.fd, dst_dir_fd=self.fd)
        except BaseException:
            for temp, _ in temps:
                try:
                    os.unlink(temp, dir_fd=self.fd)
                except FileNotFoundError:
                    pass
            if self.created:
                try:
                    os.rmdir(self.path)
                except OSError:  # something else is in it
                    pass
            raise
        return [self.path / name for _, name in temps]

    def close(self) -> None:
        """Close the folder's descriptor (idempotent)."""
        if self.fd is not None:
            fd, self.fd = self.fd, None
            os.close(fd)

    def __enter__(self) -> Folder:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()
