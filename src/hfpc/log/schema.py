"""The /hfpc/state protobuf schema and a fixed-layout encoder of a :class:`~hfpc.sim.step.Step`.

Every field is present in every message, so a message has a fixed layout and
is encoded by one ``struct.pack`` call: scalars as ``double`` (wire type 1),
(2,) arrays as packed ``repeated double`` (wire type 2, 16 bytes) and
``contact`` as a ``bool`` varint. That is valid protobuf: any protobuf decoder
(Foxglove's, ``mcap-protobuf-support``'s) reads it, and float64 values
round-trip exactly. Field numbers never change; new fields get new numbers.
"""

from __future__ import annotations

import struct
from typing import TYPE_CHECKING, Final, NamedTuple

from google.protobuf import descriptor_pb2

if TYPE_CHECKING:
    from hfpc.sim.step import Step

SCHEMA_NAME: Final = "hfpc.State"
"""Full protobuf name of the state message (package ``hfpc``)."""

class StateField(NamedTuple):
    """One field of hfpc.State: kind "d" is a double, "2d" a packed (2,) double array, "?" a
    bool; the unit and the meaning are what the docs' field table shows."""

    name: str
    kind: str
    unit: str
    meaning: str


STATE_FIELDS: Final[tuple[StateField, ...]] = (
    StateField("t", "d", "s", "simulation time at the start of the step"),
    StateField("q", "2d", "rad", "joint angles"),
    StateField("qd", "2d", "rad/s", "joint rates"),
    StateField("x", "2d", "m", "tip position (x1, x2)"),
    StateField("x_des", "2d", "m", "the tip's reference (x1 reference = x1e, unused by the law; x2s)"),
    StateField("force", "d", "N", "contact normal force at this state (the true value; the controller "
               "got it one step later)"),
    StateField("force_des", "d", "N", "the force reference F_s"),
    StateField("force_error", "d", "N", "force - force_des (derived, for the Plot panel)"),
    StateField("tau", "2d", "N m", "applied joint torques"),
    StateField("r", "2d", "rad/s", "filtered error (19)"),
    StateField("beta_hat", "d", "N m", "adaptive bound Q^T phi^"),
    StateField("w_norm", "d", "-", "Frobenius norm of W^"),
    StateField("zeta_max", "d", "-", "largest RBF activation"),
    StateField("contact", "?", "-", "tip on the wall"),
    StateField("unknown_torque", "2d", "N m", "u = (h - h^) + F_e dq + T_d, from the plant's truth"),
    StateField("nn_out", "2d", "N m", "W^T zeta, the network's torque"),
    StateField("robust", "2d", "N m", "the bound term -beta r / (|r| + eps), its slope at most robust_gain"),
    StateField("measured", "d", "N", "the reading the controller was given (noise, bias, faults, MuJoCo's "
               "one-step delay)"),
    StateField("force_used", "d", "N", "what the law used of the reading: its force observer's value, or "
               "the reading itself"),
    StateField("kappa", "d", "N/m", "the stiffness in the law's P: nominal_stiffness, or its online "
               "estimate"),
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
    for number, (name, kind, _unit, _meaning) in enumerate(STATE_FIELDS, start=1):
        field = msg.field.add()
        field.name = name
        field.number = number
        field.json_name = name
        field.type = fdp.TYPE_BOOL if kind == "?" else fdp.TYPE_DOUBLE
        field.label = fdp.LABEL_REPEATED if kind == "2d" else fdp.LABEL_OPTIONAL
    return fds.SerializeToString()


_NUMBER: Final = {f.name: n for n, f in enumerate(STATE_FIELDS, start=1)}
_FIRST: Final = STATE_FIELDS[:14]
"""Fields 1-14 (one-byte tags); 15 has a one-byte tag too, 16 and later two-byte tags."""
_SCALARS: Final = tuple(f.name for f in _FIRST if f.kind != "2d")
_ARRAYS: Final = tuple(f.name for f in _FIRST if f.kind == "2d")
_LATER: Final = tuple(f.name for f in STATE_FIELDS[14:])
_LATER_KINDS: Final = tuple(f.kind for f in STATE_FIELDS[14:])
assert set(_LATER_KINDS) <= {"2d", "d"}, "fields 15+ are (2,) arrays or doubles"  # noqa: S101
assert len(STATE_FIELDS) <= 2047, "tags of at most two bytes"  # noqa: S101


def _tag_bytes(number: int, wire_type: int) -> tuple[int, ...]:
    """The varint bytes of tag (number << 3) | wire_type."""
    v = number << 3 | wire_type
    return (v,) if v < 0x80 else (v & 0x7F | 0x80, v >> 7)


# Tag = (field_number << 3) | wire_type; wire type 1 = 64-bit, 2 = length-delimited,
# 0 = varint. Packed (2,) double arrays of fields 1-14 come first on the wire, then the
# scalars, then fields 15 on in their order, all in one struct: protobuf decoders
# accept fields in any order.
_LATER_TAGS: Final = tuple(_tag_bytes(_NUMBER[n], 2 if k == "2d" else 1)
                           for n, k in zip(_LATER, _LATER_KINDS, strict=True))
_ROW: Final = struct.Struct(
    "<" + "BB2d" * len(_ARRAYS)
    + "".join("B?" if f.kind == "?" else "Bd" for f in _FIRST if f.kind != "2d")
    + "".join("B" * len(tag) + ("B2d" if k == "2d" else "d")
              for tag, k in zip(_LATER_TAGS, _LATER_KINDS, strict=True))
)
_PACK_ROW = _ROW.pack
_A_Q, _A_QD, _A_X, _A_XD, _A_TAU, _A_R = (_NUMBER[n] << 3 | 2 for n in _ARRAYS)
_T_T, _T_F, _T_FD, _T_FE, _T_B, _T_W, _T_Z = (_NUMBER[n] << 3 | 1 for n in _SCALARS[:-1])
_T_C = _NUMBER["contact"] << 3 | 0
(_U0,), (_N0, _N1), (_R0, _R1), (_M0, _M1), (_FU0, _FU1), (_K0, _K1) = _LATER_TAGS

STATE_MESSAGE_SIZE: Final = _ROW.size
"""Bytes in one encoded hfpc.State message."""


def encode_state(st: Step) -> bytes:
    """The hfpc.State message of one step (STATE_MESSAGE_SIZE bytes, float64 exact):
    x_des and force_des are the command's reference, r, beta_hat, w_norm, zeta_max,
    nn_out, robust, force_used and kappa its diagnostics; unknown_torque is the step's u."""
    t, q1, q2, dq1, dq2, x1, x2, f, measured, contact, tau1, tau2, c, u1, u2 = st
    fd = c.F_s
    return _PACK_ROW(
        _A_Q, 16, q1, q2, _A_QD, 16, dq1, dq2, _A_X, 16, x1, x2,
        _A_XD, 16, c.x_s1, c.x_s2, _A_TAU, 16, tau1, tau2, _A_R, 16, c.r1, c.r2,
        _T_T, t, _T_F, f, _T_FD, fd, _T_FE, f - fd, _T_B, c.beta_hat, _T_W, c.w_norm,
        _T_Z, c.zeta_max, _T_C, bool(contact),
        _U0, 16, u1, u2, _N0, _N1, 16, c.nn_out1, c.nn_out2, _R0, _R1, 16, c.robust1, c.robust2,
        _M0, _M1, measured, _FU0, _FU1, c.force_used, _K0, _K1, c.kappa,
    )  # fmt: skip
