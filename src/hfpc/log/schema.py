"""The /hfpc/state protobuf schema, and its encoder and decoder of step rows, all from
:data:`hfpc.sim.record.FIELDS`.

Every field is in every message, so the messages of an n-joint arm have one fixed layout,
:func:`wire` (n): a numpy structured dtype of :func:`message_size` (n) bytes whose tag and
length bytes are constants and whose values are a row's. A batch of k rows becomes one (k,)
array of it, filled by one assignment per field: k messages, message i the bytes
[i * size, (i + 1) * size) of its buffer. Per field: a scalar is a ``double`` (tag of wire
type 1, 8 bytes little-endian), the task's pair and a joint field (n values) a packed
``repeated double`` (tag of wire type 2, length 8 per value), a bool a varint 0 or 1 (tag
of wire type 0). Tags of fields 1-15 are one byte, 16-2047 two. :data:`WIRE` and
:data:`STATE_MESSAGE_SIZE` are the paper's two-link arm's.

Order on the wire: the pairs of fields 1-14, then the scalars of 1-14, then fields 15 on by
number. That is the order of the logs written before fields 21-26 existed, so their
messages are a prefix of these; protobuf decoders accept fields in any order. Any decoder
(Foxglove's, ``mcap-protobuf-support``'s) reads the messages, float64 exact.
:func:`decode_rows` reads this layout back through the same dtype and any other message
(a log older than a field, another encoder's order) through protobuf.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from typing import Any, Final

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from google.protobuf.message import DecodeError

from hfpc.errors import HfpcError
from hfpc.log.wire import FIXED64, LENGTH_DELIMITED, VARINT, key
from hfpc.sim import record
from hfpc.sim.record import FIELDS, ROW, Field

SCHEMA_NAME: Final = "hfpc.State"
"""Full protobuf name of the state message (package ``hfpc``)."""


def _file_descriptor_set(syntax: str) -> descriptor_pb2.FileDescriptorSet:
    """hfpc.State in ``syntax``: pairs repeated double, wire "?" bool, the rest double."""
    fdp = descriptor_pb2.FieldDescriptorProto
    fds = descriptor_pb2.FileDescriptorSet()
    file = fds.file.add(name="hfpc/state.proto", package="hfpc", syntax=syntax)
    msg = file.message_type.add(name=SCHEMA_NAME.split(".")[-1])
    for f in FIELDS:
        msg.field.add(name=f.name, number=f.number, json_name=f.name,
                      type=fdp.TYPE_BOOL if f.wire == "?" else fdp.TYPE_DOUBLE,
                      label=fdp.LABEL_REPEATED if f.repeated else fdp.LABEL_OPTIONAL)
    return fds


def state_file_descriptor_set() -> bytes:
    """Serialized FileDescriptorSet of hfpc.State (proto3, so pairs are packed): the MCAP
    schema data."""
    return _file_descriptor_set("proto3").SerializeToString()


def _wire_type(f: Field) -> int:
    return LENGTH_DELIMITED if f.repeated else VARINT if f.wire == "?" else FIXED64


_ORDER: Final = (*sorted(FIELDS[:14], key=lambda f: not f.repeated), *FIELDS[14:])
"""The fields in wire order: the 20-field logs' order, fields 21 on after it (module docstring)."""
_TAGS: Final = {f.name: key(f.number, _wire_type(f)) for f in FIELDS}


def _layout(f: Field, n: int) -> list[tuple[Any, ...]]:
    """The wire entries of one field for n joints: tag bytes, length of a repeated field, value."""
    tag = [(f"{f.name}.tag", "u1", (len(_TAGS[f.name]),))]
    if f.repeated:
        return [*tag, (f"{f.name}.len", "u1"), (f.name, "<f8", (f.width(n),))]
    return [*tag, (f.name, "u1" if f.wire == "?" else "<f8")]


class _Layout:
    """The fixed message layout of n joints: its dtype, its template bytes, where its constant
    bytes and its bools are."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.dtype = np.dtype([entry for f in _ORDER for entry in _layout(f, n)])
        self.size = self.dtype.itemsize
        template = np.zeros((), self.dtype)
        for f in FIELDS:
            template[f"{f.name}.tag"] = list(_TAGS[f.name])
            if f.repeated:
                template[f"{f.name}.len"] = 8 * f.width(n)
        self.template = template.tobytes()
        self.constant_at = np.setdiff1d(np.arange(self.size), self._offsets([f.name for f in FIELDS]))
        self.constants = np.frombuffer(self.template, np.uint8)[self.constant_at]
        self.bool_at = self._offsets([f.name for f in FIELDS if f.wire == "?"])

    def _offsets(self, names: Sequence[str]) -> np.ndarray:
        """The message's byte offsets of the values of fields ``names``."""
        fields: Mapping[str, tuple[Any, ...]] = self.dtype.fields or {}
        return np.array([fields[n][1] + i for n in names for i in range(fields[n][0].itemsize)], np.intp)


@functools.cache
def _fixed(n: int) -> _Layout:
    return _Layout(n)


def wire(n: int = 2) -> np.dtype:
    """One hfpc.State message of an n-joint arm as a packed numpy structured dtype."""
    return _fixed(n).dtype


def message_size(n: int = 2) -> int:
    """Bytes in one encoded hfpc.State message of an n-joint arm."""
    return _fixed(n).size


WIRE: Final = wire(2)
"""One hfpc.State message of the two-link arm (the module docstring's layout)."""

STATE_MESSAGE_SIZE: Final = message_size(2)
"""Bytes in one encoded hfpc.State message of the two-link arm."""

JOINT_COUNTS: Final = tuple(range(2, record.JOINTS + 1))
"""The joint counts whose fixed layouts :func:`decode_rows` reads directly."""


def encode_rows(rows: np.ndarray, n: int = 2) -> bytes:
    """The hfpc.State messages of (k,) ROW rows of an n-joint arm, concatenated: message i is
    the bytes [i * size, (i + 1) * size), size = :func:`message_size` (n). Values are copied
    bit for bit (a joint field's first n); a bool field is true where the row's value is not 0
    (NaN too)."""
    got = getattr(rows, "dtype", type(rows))
    if got != ROW:
        raise HfpcError(f"rows must be an array of the record's ROW dtype, got {got}")
    layout = _fixed(n)
    out = np.frombuffer(bytearray(layout.template * len(rows)), layout.dtype)
    for f in FIELDS:
        values = rows[f.name][:, :n] if f.per_joint else rows[f.name]
        out[f.name] = values != 0 if f.wire == "?" else values
    return out.tobytes()


def message_joints(message: bytes) -> int:
    """The joints of the arm an hfpc.State message describes: those of its fixed layout, else
    the values of its q (at least 2)."""
    for n in JOINT_COUNTS:
        if len(message) == message_size(n):
            return n
    try:
        return max(2, len(_message_class().FromString(message).q))
    except DecodeError as exc:
        raise HfpcError(f"a /hfpc/state message is not an {SCHEMA_NAME} ({exc})") from None


def decode_rows(messages: Sequence[bytes]) -> np.ndarray:
    """(N,) ROW rows of N hfpc.State messages; a bool field is 0.0 or 1.0, a joint field's
    values past the message's joints 0.0.

    A message of one of this module's layouts (its size, tag and length bytes, bools 0 or 1)
    is read as a record of that layout; any other through protobuf, a field it lacks (a log
    older than the field) NaN. Raises HfpcError on a message that is not an hfpc.State.
    """
    out = record.rows(record.empty(len(messages), record.JOINTS))
    sizes = np.fromiter(map(len, messages), np.int64, len(messages))
    others = np.ones(len(messages), bool)
    for n in JOINT_COUNTS:
        layout = _fixed(n)
        fixed = np.flatnonzero(sizes == layout.size)
        joined = b"".join([messages[i] for i in fixed.tolist()])
        raw = np.frombuffer(joined, np.uint8).reshape(-1, layout.size)
        fits = (raw[:, layout.constant_at] == layout.constants).all(axis=1) & (
            raw[:, layout.bool_at] <= 1).all(axis=1)
        at = fixed[fits]
        decoded = raw[fits].view(layout.dtype)[:, 0]
        for f in FIELDS:
            if f.per_joint:
                out[f.name][at, :n] = decoded[f.name]
                out[f.name][at, n:] = 0.0
            else:
                out[f.name][at] = decoded[f.name]
        others[at] = False
    _decode_into(out, np.flatnonzero(others), messages)
    return out


@functools.cache
def _message_class() -> Any:
    """hfpc.State as a proto2 class: its scalars have presence, so a missing one is seen."""
    pool = descriptor_pool.DescriptorPool()
    pool.Add(_file_descriptor_set("proto2").file[0])
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(SCHEMA_NAME))


def _decode_into(out: np.ndarray, at: np.ndarray, messages: Sequence[bytes]) -> None:
    """Fill rows ``at`` of ``out`` (NaN) with the fields that the protobuf ``messages`` at
    those indices hold."""
    decode = _message_class().FromString
    try:
        decoded = [decode(messages[i]) for i in at.tolist()]
    except DecodeError as exc:
        raise HfpcError(f"a /hfpc/state message is not an {SCHEMA_NAME} ({exc})") from None
    for f in FIELDS:
        if f.size == 1:
            out[f.name][at] = [getattr(m, f.name) if m.HasField(f.name) else np.nan for m in decoded]
            continue
        if f.per_joint:
            for i, m in zip(at.tolist(), decoded, strict=True):
                v = tuple(getattr(m, f.name))
                n = max(2, len(m.q))
                if len(v) not in (0, n) or n > record.JOINTS:
                    raise HfpcError(f"{SCHEMA_NAME} field {f.name} must hold one value per joint "
                                    f"(2 to {record.JOINTS}, as many as q), got {len(v)} and {len(m.q)}")
                out[f.name][i] = (*v, *(0.0,) * (record.JOINTS - n)) if v else np.nan
            continue
        values = [tuple(getattr(m, f.name)) or (np.nan,) * f.size for m in decoded]
        if any(len(v) != f.size for v in values):
            raise HfpcError(f"{SCHEMA_NAME} field {f.name} must hold {f.size} values in every message")
        out[f.name][at] = np.array(values).reshape(-1, f.size)
