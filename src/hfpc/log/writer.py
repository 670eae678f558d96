"""EpisodeLog: one episode streamed to one MCAP file that opens in Foxglove.

Topics and messages: see :mod:`hfpc.log.channels`. The file is written as
``<name>.part`` beside ``path``, in zstd chunks of CHUNK_SIZE bytes (so a
killed run leaves a readable prefix), and renamed to ``path`` by
:meth:`EpisodeLog.close`. One foxglove Context per episode, so episodes in one
process or in parallel threads never mix. Memory is flat: steps are written as
they are handed over (:meth:`EpisodeLog.write`), nothing is kept.
"""

from __future__ import annotations

import mimetypes
import os
from pathlib import Path
from types import TracebackType
from typing import Final

import foxglove
import numpy as np
from foxglove.mcap import MCAPCompression, MCAPWriteOptions

from hfpc.errors import ConfigError, HfpcError, StorageError, check_positive
from hfpc.log.channels import LEVELS, EpisodeChannels
from hfpc.log.lock import NameLock
from hfpc.log.scene import FORCE_ARROW_SCALE, ArmGeometry
from hfpc.log.schema import SCHEMA_NAME
from hfpc.safe_files import check_path, check_replaceable, create_new

CHUNK_SIZE: Final = 128 * 1024
"""Target uncompressed chunk size [bytes]: about 320 steps with their /tf and /scene; what a
kill can lose."""

ZSTD_LEVEL: Final = 1
"""zstd level of the chunks: the fastest; float64 state compresses little at any level
(a 15 s paper episode: 2.48 MB against 2.41 MB at zstd's default 3)."""

PART_SUFFIX: Final = ".part"
RESERVED_METADATA: Final = ("log", "result")
"""Metadata names EpisodeLog writes itself: "log" (its settings), "result" (status, reason)."""

_END_LEVELS: Final = {"completed": "info", "ok": "info", "interrupted": "warning", "diverged": "error"}


def part_path(path: Path) -> Path:
    """Where the log of ``path`` is written until it is closed: ``<name>.part``."""
    return path.with_name(path.name + PART_SUFFIX)


def utf8(text: str) -> str:
    """``text`` as valid UTF-8 for the MCAP file: a lone surrogate (an undecodable byte of a
    command-line argument or a file name) becomes its ``\\udcXX`` escape."""
    return text.encode("utf-8", "backslashreplace").decode("utf-8")


def one_line(exc: BaseException) -> str:
    """``Type: first line of the message`` of an exception."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


def end_level(status: str) -> str:
    """Level of the final /events message: info for "completed" / "ok", error for
    "diverged" / "error", warning for "interrupted" and any other status."""
    return "error" if status == "error" else _END_LEVELS.get(status, "warning")


class FileSink:
    """The file-like object the SDK's MCAP writer writes into: the ``.part`` file, and the
    first failed write.

    foxglove-sdk 0.30 does not raise when a write fails: ``Channel.log`` prints
    ``error logging message: McapError(Io(... StorageFull ...))`` to stderr, every later
    message prints ``AttemptedWriteAfterFailure`` and the interpreter ends in a Rust panic
    at exit. Through this sink the writer never sees a failure: the first OSError is kept
    in :attr:`error`, and from then on nothing more reaches the disk (writes and seeks
    only move a virtual position, so the writer's own bookkeeping stays consistent). The
    file keeps what was written before the failure, a prefix that ``read_states(...,
    recover=True)`` reads up to its last complete chunk.
    """

    def __init__(self, path: Path, overwrite: bool) -> None:
        try:
            if overwrite:  # an old .part is removed, not truncated: a link is removed, never its target
                Path(path).unlink(missing_ok=True)
            self.fd: int | None = create_new(path)
        except FileExistsError:
            raise ConfigError(f"path must not exist unless overwrite=True, got existing '{path}'") from None
        except OSError as exc:
            raise StorageError(f"cannot create the log '{path}': {exc.strerror}") from None
        self.pos = 0
        self.end = 0
        self.error: OSError | None = None
        self.written = 0
        """Bytes on disk, as far as this sink knows (the high-water mark before any failure)."""

    def write(self, data: bytes | bytearray) -> int:
        view = memoryview(data)
        n = len(view)
        if self.error is None and self.fd is not None:
            done = 0
            try:
                while done < n:
                    done += os.pwrite(self.fd, view[done:], self.pos + done)
            except OSError as exc:
                self.error = exc
            self.written = max(self.written, self.pos + done)
        self.pos += n
        self.end = max(self.end, self.pos)
        return n

    def seek(self, offset: int, whence: int = os.SEEK_SET) -> int:
        base = {os.SEEK_SET: 0, os.SEEK_CUR: self.pos, os.SEEK_END: self.end}[whence]
        self.pos = base + offset
        return self.pos

    def tell(self) -> int:
        return self.pos

    def flush(self) -> None:
        return None

    def close(self) -> None:
        if self.fd is not None:
            fd, self.fd = self.fd, None
            try:
                os.close(fd)
            except OSError as exc:
                if self.error is None:
                    self.error = exc

    def failure(self) -> str:
        """The failed write as one line (empty if none)."""
        if self.error is None:
            return ""
        what = self.error.strerror or type(self.error).__name__
        return what if self.error.errno is None else f"{what} (errno {self.error.errno})"


class EpisodeLog:
    """Context manager that streams one episode to ``path`` (see the module docstring).

    geometry: what /scene draws and /tf uses (link lengths).
    metadata: named string maps, each written as one MCAP metadata record.
    attachments: name -> bytes, each one MCAP attachment (media type guessed from the name).
    overwrite: replace an existing ``path`` (and a stale ``.part``), otherwise ConfigError;
    a link at either is replaced, never written through, and a folder there is refused.
    tf_rate_hz, scene_rate_hz: rates of /tf and /scene in simulation time [Hz].
    If an exception leaves the ``with`` block, close("error", its one-line reason) runs.
    The log's name is locked (:class:`hfpc.log.lock.NameLock`) from before any file is
    touched until close: a second EpisodeLog of the same path, in this process or
    another, is refused whatever ``overwrite`` says. The first failed write (a full disk)
    raises StorageError from the write that found it; nothing more is written and close
    leaves the ``.part`` (the readable prefix) where it is.
    context: the foxglove Context to log into (default a new one). Pass one of the
    episode's own to give the same channels more sinks (a WebSocket server) or more
    channels (/camera/side); the MCAP file records every channel of that context.
    """

    def __init__(
        self,
        path: Path,
        geometry: ArmGeometry,
        *,
        metadata: dict[str, dict[str, str]],
        attachments: dict[str, bytes],
        overwrite: bool = False,
        tf_rate_hz: float = 50.0,
        scene_rate_hz: float = 50.0,
        context: foxglove.Context | None = None,
    ) -> None:
        path = check_path("path", path)
        tf_rate = check_positive("tf_rate_hz", tf_rate_hz, "Hz")
        scene_rate = check_positive("scene_rate_hz", scene_rate_hz, "Hz")
        check_metadata(metadata, RESERVED_METADATA)
        check_attachments(attachments)
        part = part_path(path)
        if not path.parent.is_dir():
            raise ConfigError(f"path must be in an existing folder, got '{path}'")
        self._lock = NameLock(path).acquire()  # before anything is looked at or touched
        try:
            for p in (path, part):
                check_replaceable("path", p)
                if os.path.lexists(p) and not overwrite:
                    raise ConfigError(f"path must not exist unless overwrite=True, got existing '{p}'")
            self._sink = FileSink(part, overwrite)
        except BaseException:
            self._lock.release()
            raise
        self.path = path
        self.part = part
        self._overwrite = overwrite
        self._steps = 0
        self._closed = False
        self._where = part  # what close() returns: the .part until the rename succeeds
        try:
            self._open(geometry, metadata, attachments, tf_rate, scene_rate, context)
        except BaseException:
            self._abandon()
            raise

    def _open(self, geometry: ArmGeometry, metadata: dict[str, dict[str, str]], attachments: dict[str, bytes],
              tf_rate: float, scene_rate: float, context: foxglove.Context | None) -> None:
        ctx = context if context is not None else foxglove.Context()
        self._ctx = ctx  # keep it alive: dropping the Context closes its channels
        options = MCAPWriteOptions(
            compression=MCAPCompression.Zstd, compression_level=ZSTD_LEVEL, chunk_size=CHUNK_SIZE,
            compression_threads=0,
        )
        self._writer = foxglove.open_mcap(self._sink, context=ctx, writer_options=options)
        self._channels = EpisodeChannels(ctx, geometry, tf_rate, scene_rate)
        settings = {
            "state_schema": SCHEMA_NAME,
            "tf_rate_hz": repr(tf_rate),
            "scene_rate_hz": repr(scene_rate),
            "force_arrow_scale_m_per_N": repr(FORCE_ARROW_SCALE),
            "chunk_size_bytes": str(CHUNK_SIZE),
            "zstd_level": str(ZSTD_LEVEL),
        }
        self._writer.write_metadata("log", settings)
        for name, record in metadata.items():
            self._writer.write_metadata(utf8(name), {utf8(k): utf8(v) for k, v in record.items()})
        for name, data in attachments.items():
            media = mimetypes.guess_type(name)[0] or "application/octet-stream"
            self._writer.attach(log_time=0, create_time=0, name=utf8(name), media_type=media,
                                data=bytes(data))
        self._check_written()

    def _abandon(self) -> None:
        """Opening failed: close what was opened, remove the unusable ``.part``, unlock."""
        writer = getattr(self, "_writer", None)
        try:
            if writer is not None:
                writer.close()
        finally:
            self._closed = True
            self._sink.close()
            self.part.unlink(missing_ok=True)
            self._lock.release()

    def _check_written(self) -> None:
        if self._sink.error is not None:
            raise StorageError(
                f"writing the log '{self.part}' failed: {self._sink.failure()}"
            )

    @property
    def write_failed(self) -> str:
        """Why a write failed, one line (empty while every write succeeded)."""
        return self._sink.failure()

    @property
    def bytes_written(self) -> int:
        """Bytes of the log on disk."""
        return self._sink.written

    def __enter__(self) -> EpisodeLog:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._closed:
            return
        if exc is not None:
            self.close("error", one_line(exc))
        else:
            self.close("unknown", "the with block ended without close(status, reason)")

    def write(self, rows: np.ndarray) -> None:
        """Log a batch of physics steps, (k,) :data:`hfpc.sim.record.ROW` rows in time order:
        /hfpc/state each, /tf and /scene when due, contact events."""
        if self._closed:
            raise HfpcError(f"write called after close() of '{self.path}'")
        self._check_written()
        self._channels.write(rows)
        self._steps += len(rows)  # a batch refused before anything was written is not counted
        self._check_written()

    def wall_moved(self, t: float, offset: float) -> None:
        """From t [s] on, /scene draws the wall ``offset`` [m] beyond its place (+x1): a
        retraction fault. Steps logged before or after this call are drawn by their time."""
        if self._closed:
            raise HfpcError(f"wall_moved called after close() of '{self.path}'")
        self._channels.wall_moved(round(t * 1e9), float(offset))

    def event(self, t: float, level: str, message: str) -> None:
        """Log a message on /events at simulation time t [s]; level: "info" | "warning" | "error"."""
        if self._closed:
            raise HfpcError(f"event called after close() of '{self.path}'")
        if level not in LEVELS:
            raise ConfigError(f"level must be one of 'info', 'warning', 'error', got {level!r}")
        self._check_written()
        self._channels.event(round(t * 1e9), level, utf8(message))
        self._check_written()

    def close(self, status: str, reason: str, result: dict[str, str] | None = None) -> Path:
        """Log the end (status, reason), close the file, rename it to ``path`` and return that.

        The final /events message reads ``episode end: status=<status>: <reason>``, at the
        last step's time, with level :func:`end_level` (status); the "result" metadata record
        holds status, reason, steps and t_end_s, and the entries of ``result`` (the tracking
        verdict, say). Calling close again returns the same path.
        After a failed write nothing more is written: the ``.part`` stays, and its path is
        returned; so it is when ``path`` appeared during the episode (HfpcError).
        """
        if self._closed:
            return self._where
        try:
            self._where = self._close(status, reason, result or {})
            return self._where
        finally:
            self._closed = True
            self._sink.close()
            self._lock.release()

    def _close(self, status: str, reason: str, extra: dict[str, str]) -> Path:
        if self._sink.error is not None:
            self._writer.close()  # into the sink, which writes nothing more
            return self.part
        status = " ".join(str(status).split()) or "unknown"
        reason = " ".join(str(reason).split())
        t_ns = self._channels.t_ns
        self._channels.event(t_ns, end_level(status), utf8(f"episode end: status={status}: {reason}"))
        result = {"status": utf8(status), "reason": utf8(reason), "steps": str(self._steps),
                  "t_end_s": repr(t_ns / 1e9)}
        result.update({utf8(k): utf8(" ".join(str(v).split())) for k, v in extra.items()
                       if k not in result})  # fmt: skip
        self._writer.write_metadata("result", result)
        self._writer.close()
        self._sink.close()  # a delayed write error (NFS, quota) shows here, before the rename
        if self._sink.error is not None:
            return self.part
        if os.path.lexists(self.path) and not self._overwrite:
            raise HfpcError(f"path '{self.path}' appeared during the episode; the log stays at '{self.part}'")
        try:
            os.replace(self.part, self.path)  # replaces a link at path itself, never its target
        except OSError as exc:  # a folder made at that name during the episode
            raise HfpcError(f"the log cannot be renamed to '{self.path}' ({exc.strerror}); it stays at "
                            f"'{self.part}'") from None
        return self.path

    @property
    def closed(self) -> bool:
        """Whether close() has run."""
        return self._closed


def check_metadata(metadata: dict[str, dict[str, str]], reserved: tuple[str, ...]) -> None:
    """Raise ConfigError unless metadata maps names (not in ``reserved``) to str -> str maps."""
    for name, record in metadata.items():
        if not isinstance(name, str) or name in reserved:
            raise ConfigError(f"metadata names must be str other than {reserved}, got {name!r}")
        if not isinstance(record, dict):
            raise ConfigError(f"metadata[{name!r}] must be a dict of str to str, got {type(record).__name__}")
        for k, v in record.items():
            if not isinstance(k, str) or not isinstance(v, str):
                raise ConfigError(f"metadata[{name!r}] must map str to str, got {k!r}: {type(v).__name__}")


def check_attachments(attachments: dict[str, bytes]) -> None:
    """Raise ConfigError unless attachments maps non-empty names to bytes."""
    for name, data in attachments.items():
        if not isinstance(name, str) or not name:
            raise ConfigError(f"attachment names must be non-empty str, got {name!r}")
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise ConfigError(f"attachments[{name!r}] must be bytes, got {type(data).__name__}")
