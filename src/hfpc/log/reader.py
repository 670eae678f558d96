"""Read an episode log back: states, events, metadata, attachments.

Uses the ``mcap`` reader with CRC validation and ``mcap-protobuf-support`` to
decode protobuf messages. ``recover=True`` reads a file that was never closed
(a ``.part`` left by a killed run) record by record up to its last complete
chunk, instead of through the summary section it lacks. That file may still be
being written: the foxglove SDK writes a chunk's header first with u64::MAX
placeholder lengths, size and CRC, streams the data, then goes back and fills
them in, so the last chunk of a live ``.part`` can be in any of those states.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import zstandard
from mcap.exceptions import EndOfFile, McapError
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Message, Metadata, Schema
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap_protobuf.decoder import DecoderFactory

from hfpc.errors import HfpcError
from hfpc.log.schema import SCHEMA_NAME, decode_rows, message_joints
from hfpc.sim.record import FIELDS

_LEVEL_NAMES = {0: "unknown", 1: "debug", 2: "info", 3: "warning", 4: "error", 5: "fatal"}


@dataclass(frozen=True)
class LoggedEvent:
    """One /events message: simulation time t [s], level name, message text."""

    t: float
    level: str
    message: str


_UNFINISHED = (EndOfFile, EOFError, McapError, CRCValidationError, OverflowError, zstandard.ZstdError)
"""What reading an unfinished record raises: a read past the end (EndOfFile, from
_OnDisk also for a data length still at its u64::MAX placeholder), a record length
at its placeholder (mcap's record size limit, an McapError), an uncompressed size at
its placeholder (OverflowError in zstd), a chunk whose CRC is not written yet."""


class _OnDisk:
    """A binary file that refuses a read longer than the bytes on disk at open.

    A placeholder length then ends the reading with EndOfFile instead of asking
    Python for 2^64 - 1 bytes; bytes appended after the open are not read.
    """

    def __init__(self, f: BinaryIO) -> None:
        self._f = f
        self._left = os.fstat(f.fileno()).st_size

    def read(self, n: int) -> bytes:
        if n > self._left:
            raise EndOfFile()
        data = self._f.read(n)
        self._left -= len(data)
        return data


def iter_records(path: Path, *, recover: bool = False) -> Iterator[Any]:
    """Every record of the file in order, chunks opened, CRCs validated.

    With recover=True an unfinished tail (a chunk still being written or cut
    short, a partial record) ends the iteration instead of raising. A chunk's
    records come out only once the whole chunk has been read and checked, so the
    result is always a prefix of whole chunks.
    """
    with open(path, "rb") as f:
        reader = StreamReader(_OnDisk(f), validate_crcs=True)  # type: ignore[arg-type]
        try:
            yield from reader.records
        except _UNFINISHED as exc:
            if not recover:
                raise HfpcError(f"'{path}' is not a complete MCAP file: {exc!r}") from exc


def iter_messages(
    path: Path, topics: list[str] | None = None, *, recover: bool = False, log_time_order: bool = True
) -> Iterator[tuple[Schema | None, Channel, Message]]:
    """(schema or None, channel, message) of the messages on ``topics`` (all if None).

    Closed files are read through their index, in log-time order (else in file order);
    recover=True reads in file order up to the last complete chunk.
    """
    if not recover:
        with open(path, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            yield from reader.iter_messages(topics=topics, log_time_order=log_time_order)
        return
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    for record in iter_records(path, recover=True):
        if isinstance(record, Schema):
            schemas[record.id] = record
        elif isinstance(record, Channel):
            channels[record.id] = record
        elif isinstance(record, Message):
            channel = channels[record.channel_id]
            if topics is None or channel.topic in topics:
                yield schemas.get(channel.schema_id), channel, record


def iter_decoded(
    path: Path, topics: list[str] | None = None, *, recover: bool = False
) -> Iterator[tuple[Channel, Message, Any]]:
    """(channel, message, decoded protobuf) for the messages on ``topics`` (all if None), in
    the order of :func:`iter_messages`."""
    factory = DecoderFactory()
    decoders: dict[int, Any] = {}
    for schema, channel, message in iter_messages(path, topics, recover=recover):
        decode = decoders.get(channel.id)
        if decode is None:
            decode = factory.decoder_for(channel.message_encoding, schema)
            if decode is None:
                raise HfpcError(
                    f"no decoder for topic {channel.topic} ({channel.message_encoding}) in '{path}'"
                )
            decoders[channel.id] = decode
        yield channel, message, decode(message.data)


def read_states(path: Path, *, recover: bool = False) -> dict[str, np.ndarray]:
    """The /hfpc/state series, one entry per field of :data:`hfpc.sim.record.FIELDS`, as
    :func:`hfpc.sim.record.series` names and shapes them: t (N,) [s], x, x_des (N, 2) [m], a
    joint field (q, qd, tau, r, null_error, dq_s...) (N, n) for the log's n joints (those of
    its first message, :func:`hfpc.log.schema.message_joints`; 2 for a log without states),
    force... (N,), contact and singular (N,) bool (false where a message lacks the field); a
    float field a message lacks is NaN (a log older than the field).

    Also ``log_time`` (N,) [ns], the messages' MCAP log times. Raises HfpcError if the
    topic's channel is not hfpc.State protobuf.
    """
    data: list[bytes] = []
    log_times: list[int] = []
    # read in file order and sorted below: mcap's log-time merge compares message by message
    messages = iter_messages(path, ["/hfpc/state"], recover=recover, log_time_order=False)
    for schema, channel, message in messages:
        if channel.message_encoding != "protobuf" or schema is None or schema.name != SCHEMA_NAME:
            raise HfpcError(f"/hfpc/state in '{path}' is not {SCHEMA_NAME} protobuf (encoding "
                            f"{channel.message_encoding!r}, schema {schema.name if schema else None!r})")
        data.append(message.data)
        log_times.append(message.log_time)
    times, rows = np.array(log_times, dtype=np.int64), decode_rows(data)
    if not recover:  # log-time order, ties in file order (as mcap's merge orders them)
        order = np.argsort(times, kind="stable")
        times, rows = times[order], rows[order]
    n = message_joints(data[0]) if data else 2
    out = {f.name: rows[f.name] == 1.0 if f.wire == "?" else np.array(rows[f.name][:, :n] if f.per_joint
           else rows[f.name]) for f in FIELDS}  # fmt: skip
    return {**out, "log_time": times}


def read_events(path: Path, *, recover: bool = False) -> list[LoggedEvent]:
    """The /events messages in time order."""
    events = []
    for _ch, message, m in iter_decoded(path, ["/events"], recover=recover):
        level = _LEVEL_NAMES.get(int(m.level), str(m.level))
        events.append(LoggedEvent(t=message.log_time / 1e9, level=level, message=m.message))
    return events


def read_metadata(path: Path, *, recover: bool = False) -> dict[str, dict[str, str]]:
    """Every MCAP metadata record: name -> string map."""
    return {r.name: dict(r.metadata) for r in iter_records(path, recover=recover) if isinstance(r, Metadata)}


def read_attachments(path: Path, *, recover: bool = False) -> dict[str, bytes]:
    """Every MCAP attachment: name -> bytes."""
    return {r.name: bytes(r.data) for r in iter_records(path, recover=recover) if isinstance(r, Attachment)}


def topic_schemas(path: Path) -> dict[str, str]:
    """Topic -> schema name ("" for a schemaless channel), from the file's summary (read
    without opening a chunk, so no chunk CRC is checked)."""
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    if summary is None:
        raise HfpcError(f"'{path}' has no summary section (was it closed?)")
    return {
        ch.topic: summary.schemas[ch.schema_id].name if ch.schema_id else ""
        for ch in summary.channels.values()
    }
