"""The /hfpc/state protobuf schema, and its encoder and decoder of step rows, all from
:data:`hfpc.sim.record.FIELDS`.

Every field is in every message, so a message has one fixed layout, :data:`WIRE`: a numpy
structured dtype of STATE_MESSAGE_SIZE bytes whose tag and length bytes are constants and
whose values are a row's. A batch of k rows becomes one (k,) WIRE array, filled by one
assignment per field: k messages, message i the bytes [i * size, (i + 1) * size) of its
buffer. Per field: a scalar is a ``double`` (tag of wire type 1, 8 bytes little-endian), a
pair a packed ``repeated double`` (tag of wire type 2, length 16, two doubles), a bool a
varint 0 or 1 (tag of wire type 0). Tags of fields 1-15 are one byte, 16-2047 two.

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
                      label=fdp.LABEL_REPEATED if f.size == 2 else fdp.LABEL_OPTIONAL)
    return fds


def state_file_descriptor_set() -> bytes:
    """Serialized FileDescriptorSet of hfpc.State (proto3, so pairs are packed): the MCAP
    schema data."""
    return _file_descriptor_set("proto3").SerializeToString()


def _wire_type(f: Field) -> int:
    return LENGTH_DELIMITED if f.size == 2 else VARINT if f.wire == "?" else FIXED64


_ORDER: Final = (*sorted(FIELDS[:14], key=lambda f: f.size != 2), *FIELDS[14:])
"""The fields in wire order: the 20-field logs' order, fields 21 on after it (module docstring)."""
_TAGS: Final = {f.name: key(f.number, _wire_type(f)) for f in FIELDS}


def _layout(f: Field) -> list[tuple[Any, ...]]:
    """The WIRE entries of one field: tag bytes, length of a pair, value."""
    tag = [(f"{f.name}.tag", "u1", (len(_TAGS[f.name]),))]
    if f.size == 2:
        return [*tag, (f"{f.name}.len", "u1"), (f.name, "<f8", (2,))]
    return [*tag, (f.name, "u1" if f.wire == "?" else "<f8")]


WIRE: Final = np.dtype([entry for f in _ORDER for entry in _layout(f)])
"""One hfpc.State message as a packed numpy structured dtype (the module docstring's layout)."""

STATE_MESSAGE_SIZE: Final = WIRE.itemsize
"""Bytes in one encoded hfpc.State message."""


def _template() -> np.ndarray:
    """A WIRE record with every tag and length set, its values 0."""
    template = np.zeros((), WIRE)
    for f in FIELDS:
        template[f"{f.name}.tag"] = list(_TAGS[f.name])
        if f.size == 2:
            template[f"{f.name}.len"] = 16
    return template


def _offsets(names: Sequence[str]) -> np.ndarray:
    """The message's byte offsets of the values of fields ``names``."""
    fields: Mapping[str, tuple[Any, ...]] = WIRE.fields or {}
    return np.array([fields[n][1] + i for n in names for i in range(fields[n][0].itemsize)], np.intp)


_TEMPLATE: Final = _template()
_TEMPLATE_BYTES: Final = _TEMPLATE.tobytes()
_CONSTANT_AT: Final = np.setdiff1d(np.arange(STATE_MESSAGE_SIZE), _offsets([f.name for f in FIELDS]))
"""Offsets of the tag and length bytes; _CONSTANTS their values."""
_CONSTANTS: Final = np.frombuffer(_TEMPLATE_BYTES, np.uint8)[_CONSTANT_AT]
_BOOL_AT: Final = _offsets([f.name for f in FIELDS if f.wire == "?"])


def encode_rows(rows: np.ndarray) -> bytes:
    """The hfpc.State messages of (k,) ROW rows, concatenated: message i is the bytes
    [i * STATE_MESSAGE_SIZE, (i + 1) * STATE_MESSAGE_SIZE). Values are copied bit for bit;
    a bool field is true where the row's value is not 0 (NaN too)."""
    got = getattr(rows, "dtype", type(rows))
    if got != ROW:
        raise HfpcError(f"rows must be an array of the record's ROW dtype, got {got}")
    wire = np.frombuffer(bytearray(_TEMPLATE_BYTES * len(rows)), WIRE)
    for f in FIELDS:
        wire[f.name] = rows[f.name] != 0 if f.wire == "?" else rows[f.name]
    return wire.tobytes()


def decode_rows(messages: Sequence[bytes]) -> np.ndarray:
    """(N,) ROW rows of N hfpc.State messages; a bool field is 0.0 or 1.0.

    A message of this module's layout (its size, tag and length bytes, bools 0 or 1) is
    read as a WIRE record; any other through protobuf, a field it lacks (a log older than
    the field) NaN. Raises HfpcError on a message that is not an hfpc.State.
    """
    out = record.rows(record.empty(len(messages)))
    sizes = np.fromiter(map(len, messages), np.int64, len(messages))
    fixed = np.flatnonzero(sizes == STATE_MESSAGE_SIZE)
    joined = b"".join([messages[i] for i in fixed.tolist()])
    raw = np.frombuffer(joined, np.uint8).reshape(-1, STATE_MESSAGE_SIZE)
    fits = (raw[:, _CONSTANT_AT] == _CONSTANTS).all(axis=1) & (raw[:, _BOOL_AT] <= 1).all(axis=1)
    at = fixed[fits]
    wire = raw[fits].view(WIRE)[:, 0]
    for f in FIELDS:
        out[f.name][at] = wire[f.name]
    others = np.ones(len(messages), bool)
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
        values = [tuple(getattr(m, f.name)) or (np.nan,) * f.size for m in decoded]
        if any(len(v) != f.size for v in values):
            raise HfpcError(f"{SCHEMA_NAME} field {f.name} must hold {f.size} values in every message")
        out[f.name][at] = np.array(values).reshape(-1, f.size)
