"""EpisodeLog: one episode streamed to one MCAP file that opens in Foxglove.

Topics: /hfpc/state (hfpc.State protobuf, every step), /tf (FrameTransforms,
tf_rate_hz), /scene (SceneUpdate, scene_rate_hz), /events (Log: contact made
or lost, warnings, the episode's end). Every message's log_time is the
simulation time in integer nanoseconds. The file is written as
``<name>.part`` beside ``path`` in chunks of CHUNK_SIZE bytes (so a killed run
leaves a readable prefix) and renamed to ``path`` by :meth:`EpisodeLog.close`.
"""

from __future__ import annotations

import mimetypes
import os
from pathlib import Path
from types import TracebackType
from typing import Final

import foxglove
from foxglove.channels import FrameTransformsChannel, LogChannel, SceneUpdateChannel
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove.messages import Log, LogLevel

from hfpc.errors import ConfigError, HfpcError, check_positive
from hfpc.log.frames import arm_transforms, timestamp
from hfpc.log.scene import FORCE_ARROW_SCALE, SceneBuilder
from hfpc.log.state_schema import (
    SCHEMA_NAME,
    STATE_MESSAGE_SIZE,
    encode_state,
    state_file_descriptor_set,
)
from hfpc.log.types import ArmGeometry, StepSample, check_sample_shapes

STATE_TOPIC: Final = "/hfpc/state"
TF_TOPIC: Final = "/tf"
SCENE_TOPIC: Final = "/scene"
EVENTS_TOPIC: Final = "/events"
TOPICS: Final = (STATE_TOPIC, TF_TOPIC, SCENE_TOPIC, EVENTS_TOPIC)

CHUNK_SIZE: Final = 128 * 1024
"""Target uncompressed chunk size [bytes]: about 700 steps of state; what a kill can lose."""

PART_SUFFIX: Final = ".part"
RESERVED_METADATA: Final = ("log", "result")
"""Metadata names EpisodeLog writes itself: "log" (its settings), "result" (status, reason)."""

_LEVELS: Final = {"info": LogLevel.Info, "warning": LogLevel.Warning, "error": LogLevel.Error}
_NS: Final = 1_000_000_000


def part_path(path: Path) -> Path:
    """Where the log of ``path`` is written until it is closed: ``<name>.part``."""
    return path.with_name(path.name + PART_SUFFIX)


def one_line(exc: BaseException) -> str:
    """``Type: first line of the message`` of an exception."""
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0]}" if text else type(exc).__name__


_END_LEVELS: Final = {
    "completed": "info",
    "ok": "info",
    "interrupted": "warning",
    "diverged": "error",
    "error": "error",
}


def end_level(status: str) -> str:
    """Level of the final /events message: info for "completed" / "ok", warning for
    "interrupted" and unknown statuses, error for "diverged" / "error"."""
    return _END_LEVELS.get(status, "warning")


class EpisodeLog:
    """Context manager that streams one episode to ``path`` (see the module docstring).

    metadata: named string maps, each written as one MCAP metadata record.
    attachments: name -> bytes, each written as one MCAP attachment (media type from the name).
    overwrite: replace an existing ``path`` (and a stale ``.part``); otherwise refuse.
    tf_rate_hz, scene_rate_hz: rates of /tf and /scene in simulation time [Hz].
    Memory use does not grow with the episode: messages are streamed, never kept.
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
    ) -> None:
        path = Path(path)
        tf_rate = check_positive("tf_rate_hz", tf_rate_hz, "Hz")
        scene_rate = check_positive("scene_rate_hz", scene_rate_hz, "Hz")
        _check_metadata(metadata)
        _check_attachments(attachments)
        part = part_path(path)
        for p in (path, part):
            if p.exists() and not overwrite:
                raise ConfigError(f"path must not exist unless overwrite=True, got existing '{p}'")
        if not path.parent.is_dir():
            raise ConfigError(f"path must be in an existing folder, got '{path}'")
        self.path = path
        self.part = part
        self._overwrite = overwrite
        self._lengths = geometry.lengths
        self._tf_period = max(1, round(_NS / tf_rate))
        self._scene_period = max(1, round(_NS / scene_rate))
        self._next_tf = 0
        self._next_scene = 0
        self._t_ns = 0
        self._steps = 0
        self._contact = False
        self._closed = False
        self._scene = SceneBuilder(geometry)
        self._ctx = foxglove.Context()
        options = MCAPWriteOptions(
            compression=MCAPCompression.Zstd, chunk_size=CHUNK_SIZE, compression_threads=0
        )
        self._writer = foxglove.open_mcap(
            part, allow_overwrite=overwrite, context=self._ctx, writer_options=options
        )
        schema = foxglove.Schema(name=SCHEMA_NAME, encoding="protobuf", data=state_file_descriptor_set())
        self._state = foxglove.Channel(
            STATE_TOPIC, schema=schema, message_encoding="protobuf", context=self._ctx
        )
        self._log_state = self._state.log
        self._tf = FrameTransformsChannel(TF_TOPIC, context=self._ctx)
        self._scene_ch = SceneUpdateChannel(SCENE_TOPIC, context=self._ctx)
        self._events = LogChannel(EVENTS_TOPIC, context=self._ctx)
        settings = {
            "state_schema": SCHEMA_NAME,
            "tf_rate_hz": repr(tf_rate),
            "scene_rate_hz": repr(scene_rate),
            "force_arrow_scale_m_per_N": repr(FORCE_ARROW_SCALE),
            "chunk_size_bytes": str(CHUNK_SIZE),
        }
        self._writer.write_metadata("log", settings)
        for name, record in metadata.items():
            self._writer.write_metadata(name, dict(record))
        for name, data in attachments.items():
            media = mimetypes.guess_type(name)[0] or "application/octet-stream"
            self._writer.attach(log_time=0, create_time=0, name=name, media_type=media, data=bytes(data))

    def __enter__(self) -> EpisodeLog:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if self._closed:
            return
        if exc is not None:
            self.close("error", one_line(exc))
        else:
            self.close("unknown", "the with block ended without close(status, reason)")

    def log_step(self, s: StepSample) -> None:
        """Log one physics step: /hfpc/state always, /tf and /scene when due, contact events."""
        if self._closed:
            raise HfpcError(f"log_step called after close() of '{self.path}'")
        t_ns = round(s.t * 1e9)
        if self._steps == 0:
            check_sample_shapes(s)
        data = encode_state(s)
        if len(data) != STATE_MESSAGE_SIZE:
            check_sample_shapes(s)
            raise ConfigError(
                f"StepSample arrays must be float64, got {len(data)}-byte state "
                f"(expected {STATE_MESSAGE_SIZE})"
            )
        self._log_state(data, log_time=t_ns)
        self._t_ns = t_ns
        self._steps += 1
        contact = bool(s.contact)
        if contact is not self._contact:
            self._contact = contact
            word = "made" if contact else "lost"
            self._log_event(t_ns, "info", f"contact {word} at t={s.t:.4f} s, F={s.force:.4g} N")
        if t_ns >= self._next_tf:
            self._next_tf = (t_ns // self._tf_period + 1) * self._tf_period
            self._tf.log(
                arm_transforms(t_ns, float(s.q[0]), float(s.q[1]), self._lengths),
                log_time=t_ns,
            )
        if t_ns >= self._next_scene:
            self._next_scene = (t_ns // self._scene_period + 1) * self._scene_period
            x, xd = s.x, s.x_des
            update = self._scene.update(
                t_ns, (float(x[0]), float(x[1])), (float(xd[0]), float(xd[1])), float(s.force)
            )
            self._scene_ch.log(update, log_time=t_ns)

    def event(self, t: float, level: str, message: str) -> None:
        """Log a message on /events at simulation time t [s]; level: "info" | "warning" | "error"."""
        if self._closed:
            raise HfpcError(f"event called after close() of '{self.path}'")
        if level not in _LEVELS:
            raise ConfigError(f"level must be one of 'info', 'warning', 'error', got {level!r}")
        self._log_event(round(t * 1e9), level, message)

    def close(self, status: str, reason: str) -> Path:
        """Log the end (status, reason), close the file, rename it to ``path`` and return that.

        The final /events message reads ``episode end: status=<status>: <reason>``; its level
        is :func:`end_level` (status). Calling close again returns the same path.
        """
        if self._closed:
            return self.path
        status = " ".join(str(status).split()) or "unknown"
        reason = " ".join(str(reason).split())
        self._log_event(self._t_ns, end_level(status), f"episode end: status={status}: {reason}")
        result = {
            "status": status,
            "reason": reason,
            "steps": str(self._steps),
            "t_end_s": repr(self._t_ns / _NS),
        }
        self._writer.write_metadata("result", result)
        self._writer.close()
        self._closed = True
        if self.path.exists() and not self._overwrite:
            raise HfpcError(f"path '{self.path}' appeared during the episode; the log stays at '{self.part}'")
        os.replace(self.part, self.path)
        return self.path

    @property
    def closed(self) -> bool:
        """Whether close() has run."""
        return self._closed

    def _log_event(self, t_ns: int, level: str, message: str) -> None:
        msg = Log(timestamp=timestamp(t_ns), level=_LEVELS[level], message=message, name="hfpc")
        self._events.log(msg, log_time=t_ns)


def _check_metadata(metadata: dict[str, dict[str, str]]) -> None:
    for name, record in metadata.items():
        if not isinstance(name, str) or name in RESERVED_METADATA:
            raise ConfigError(f"metadata names must be str other than {RESERVED_METADATA}, got {name!r}")
        if not isinstance(record, dict):
            raise ConfigError(f"metadata[{name!r}] must be a dict of str to str, got {type(record).__name__}")
        for k, v in record.items():
            if not isinstance(k, str) or not isinstance(v, str):
                raise ConfigError(f"metadata[{name!r}] must map str to str, got {k!r}: {type(v).__name__}")


def _check_attachments(attachments: dict[str, bytes]) -> None:
    for name, data in attachments.items():
        if not isinstance(name, str) or not name:
            raise ConfigError(f"attachment names must be non-empty str, got {name!r}")
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise ConfigError(f"attachments[{name!r}] must be bytes, got {type(data).__name__}")
