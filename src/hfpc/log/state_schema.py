"""The /hfpc/state protobuf schema and a fixed-layout encoder for it.

Every field is present in every message, so a message has a fixed layout and
is encoded by one ``struct.pack`` call: scalars as ``double`` (wire type 1),
(2,) arrays as packed ``repeated double`` (wire type 2, 16 bytes) and
``contact`` as a ``bool`` varint. That is valid protobuf: any protobuf decoder
(Foxglove's, ``mcap-protobuf-support``'s) reads it, and float64 values
round-trip exactly. Field numbers never change; new fields get new numbers.
"""

from __future__ import annotations

import struct
from typing import Final

from google.protobuf import descriptor_pb2

from hfpc.log.types import StepSample, check_sample_shapes

SCHEMA_NAME: Final = "hfpc.State"
"""Full protobuf name of the state message (package ``hfpc``)."""

# (name, kind, unit): kind "d" is a double, "2d" a packed (2,) double array, "?" a bool.
STATE_FIELDS: Final[tuple[tuple[str, str, str], ...]] = (
    ("t", "d", "s"),
    ("q", "2d", "rad"),
    ("qd", "2d", "rad/s"),
    ("x", "2d", "m"),
    ("x_des", "2d", "m"),
    ("force", "d", "N"),
    ("force_des", "d", "N"),
    ("force_error", "d", "N"),  # derived: force - force_des, for the Plot panel
    ("tau", "2d", "N m"),
    ("r", "2d", "rad/s"),
    ("beta_hat", "d", "N m"),
    ("w_norm", "d", "-"),
    ("zeta_max", "d", "-"),
    ("contact", "?", "-"),
)
"""The fields of hfpc.State in field-number order (number = index + 1)."""


def state_file_descriptor_set() -> bytes:
    """Serialized FileDescriptorSet of hfpc.State: the MCAP schema data."""
    fdp = descriptor_pb2.FieldDescriptorProto
    fds = descriptor_pb2.FileDescriptorSet()
    f = fds.file.add()
    f.name = "hfpc/state.proto"
    f.package = "hfpc"
    f.syntax = "proto3"
    msg = f.message_type.add()
    msg.name = SCHEMA_NAME.split(".")[-1]
    for number, (name, kind, _unit) in enumerate(STATE_FIELDS, start=1):
        field = msg.field.add()
        field.name = name
        field.number = number
        field.json_name = name
        if kind == "?":
            field.type = fdp.TYPE_BOOL
        else:
            field.type = fdp.TYPE_DOUBLE
        field.label = fdp.LABEL_REPEATED if kind == "2d" else fdp.LABEL_OPTIONAL
    return fds.SerializeToString()


_NUMBER: Final = {name: n for n, (name, _k, _u) in enumerate(STATE_FIELDS, start=1)}
_SCALARS: Final = tuple(name for name, kind, _u in STATE_FIELDS if kind != "2d")
_ARRAYS: Final = tuple(name for name, kind, _u in STATE_FIELDS if kind == "2d")
assert max(_NUMBER.values()) <= 15, "one-byte tags only"  # noqa: S101

# Tag byte = (field_number << 3) | wire_type; wire type 1 = 64-bit, 2 = length-delimited,
# 0 = varint. Packed (2,) double arrays come first on the wire, then the scalars, all in
# one struct: protobuf decoders accept fields in any order.
_ROW: Final = struct.Struct(
    "<" + "BB2d" * len(_ARRAYS)
    + "".join("B?" if k == "?" else "Bd" for n, k, _u in STATE_FIELDS if k != "2d")
)
_PACK_ROW = _ROW.pack
_A_Q, _A_QD, _A_X, _A_XD, _A_TAU, _A_R = (_NUMBER[n] << 3 | 2 for n in _ARRAYS)
_T_T, _T_F, _T_FD, _T_FE, _T_B, _T_W, _T_Z = (_NUMBER[n] << 3 | 1 for n in _SCALARS[:-1])
_T_C = _NUMBER["contact"] << 3 | 0

STATE_MESSAGE_SIZE: Final = _ROW.size
"""Bytes in one encoded hfpc.State message."""

StateRow = tuple[
    float, float, float, float, float, float, float, float, float, float,
    float, float, float, float, float, float, float, float, bool,
]
"""One /hfpc/state message as plain values, in this order: t [s], q1, q2 [rad],
qd1, qd2 [rad/s], x1, x2, x_des1, x_des2 [m], force, force_des [N], tau1, tau2
[N m], r1, r2 [rad/s], beta_hat [N m], w_norm, zeta_max, contact."""


def sample_row(s: StepSample) -> StateRow:
    """The :data:`StateRow` of a StepSample; ConfigError, naming the field, unless every
    array of ``s`` is a float64 ndarray of shape (2,)."""
    check_sample_shapes(s)
    q1, q2 = s.q.tolist()
    v1, v2 = s.qd.tolist()
    x1, x2 = s.x.tolist()
    xd1, xd2 = s.x_des.tolist()
    u1, u2 = s.tau.tolist()
    r1, r2 = s.r.tolist()
    return (
        float(s.t), q1, q2, v1, v2, x1, x2, xd1, xd2, float(s.force), float(s.force_des),
        u1, u2, r1, r2, float(s.beta_hat), float(s.w_norm), float(s.zeta_max), bool(s.contact),
    )  # fmt: skip


def encode_row(row: StateRow) -> bytes:
    """One hfpc.State protobuf message (fixed layout, float64 exact) of a :data:`StateRow`:
    one ``struct.pack``, STATE_MESSAGE_SIZE bytes."""
    t, q1, q2, v1, v2, x1, x2, xd1, xd2, f, fd, u1, u2, r1, r2, b, w, z, c = row
    return _PACK_ROW(
        _A_Q, 16, q1, q2, _A_QD, 16, v1, v2, _A_X, 16, x1, x2,
        _A_XD, 16, xd1, xd2, _A_TAU, 16, u1, u2, _A_R, 16, r1, r2,
        _T_T, t, _T_F, f, _T_FD, fd, _T_FE, f - fd, _T_B, b, _T_W, w, _T_Z, z, _T_C, bool(c),
    )  # fmt: skip
