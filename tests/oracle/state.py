"""The /hfpc/state encoder of the 20-field logs (one ``struct.pack`` a message), kept as the
reference for :func:`hfpc.log.schema.encode_rows` and as the writer of messages in the old
layout. The struct and its tags are that encoder's; its values come from a ROW row instead
of a Step and its command (force_error is the row's, where that encoder computed it), the
two-link arm's: a joint field's first two values (a row holds :data:`hfpc.sim.record.JOINTS`)."""

from __future__ import annotations

import struct

import numpy as np

V1_NAMES = ("t", "q", "qd", "x", "x_des", "force", "force_des", "force_error", "tau", "r", "beta_hat",
            "w_norm", "zeta_max", "contact", "unknown_torque", "nn_out", "robust", "measured",
            "force_used", "kappa")  # fmt: skip
"""The fields of the old schema, field number = index + 1."""


def _tag_bytes(number: int, wire_type: int) -> tuple[int, ...]:
    v = number << 3 | wire_type
    return (v,) if v < 0x80 else (v & 0x7F | 0x80, v >> 7)


# the packed pairs of fields 1-14, then their scalars, then fields 15-20 in their order
_V1 = struct.Struct("<" + "BB2d" * 6 + "Bd" * 7 + "B?" + "BB2d" + "BBB2d" * 2 + "BBd" * 3)
_PAIRS = ("q", "qd", "x", "x_des", "tau", "r")
_SCALARS = ("t", "force", "force_des", "force_error", "beta_hat", "w_norm", "zeta_max")
_LATER = (("unknown_torque", 2), ("nn_out", 2), ("robust", 2), ("measured", 1), ("force_used", 1),
          ("kappa", 1))  # fmt: skip
V1_SIZE = _V1.size
"""Bytes of one message in the old layout."""


def encode_state_v1(row: np.void) -> bytes:
    """The old encoder's message of fields 1-20 of one ROW row (contact true where not 0)."""
    num = {name: n for n, name in enumerate(V1_NAMES, start=1)}
    values: list[object] = []
    for name in _PAIRS:
        values += [num[name] << 3 | 2, 16, *row[name][:2].tolist()]
    for name in _SCALARS:
        values += [num[name] << 3 | 1, float(row[name])]
    values += [num["contact"] << 3 | 0, bool(row["contact"])]
    for name, size in _LATER:
        values += _tag_bytes(num[name], 2 if size == 2 else 1)
        values += [16, *row[name][:2].tolist()] if size == 2 else [float(row[name])]
    return _V1.pack(*values)
