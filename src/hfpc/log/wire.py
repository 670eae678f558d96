"""Protobuf wire format, the few pieces the /tf and /scene encoders need.

A message is its fields concatenated; a field is a key ``(number << 3) |
wire_type`` as a varint, then the value: wire type 0 a varint (ints, bools),
1 eight little-endian bytes (double), 2 a varint length then that many bytes
(strings, sub-messages, packed arrays). Decoders accept fields in any order
and treat an absent field as its default (0, "", empty), so an encoder may
leave zeros out, as the SDK's does. See
https://protobuf.dev/programming-guides/encoding/.
"""

from __future__ import annotations

import struct
from typing import Final

VARINT: Final = 0
FIXED64: Final = 1
LENGTH_DELIMITED: Final = 2

_DOUBLE = struct.Struct("<d").pack


def varint(n: int) -> bytes:
    """Base-128 varint of an integer 0 <= n < 2**64."""
    if n < 0x80:
        return bytes((n,))
    out = bytearray()
    while n >= 0x80:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


def key(number: int, wire_type: int) -> bytes:
    """The key of field ``number`` (1 <= number < 2**29) with ``wire_type``."""
    return varint(number << 3 | wire_type)


def field_double(number: int, value: float) -> bytes:
    """A double field, written even if it is 0.0."""
    return key(number, FIXED64) + _DOUBLE(value)


def field_bytes(number: int, payload: bytes) -> bytes:
    """A length-delimited field: a string's UTF-8, a sub-message's encoding."""
    n = len(payload)
    if number < 16 and n < 0x80:  # one-byte key and length
        return bytes((number << 3 | LENGTH_DELIMITED, n)) + payload
    return key(number, LENGTH_DELIMITED) + varint(n) + payload


def field_string(number: int, text: str) -> bytes:
    """A string field."""
    return field_bytes(number, text.encode())


def field_bool(number: int, value: bool) -> bytes:
    """A bool field (varint 0 or 1)."""
    return key(number, VARINT) + (b"\x01" if value else b"\x00")


def message_doubles(values: tuple[float, ...]) -> bytes:
    """A message whose fields 1, 2, ... are these doubles, zeros left out
    (Vector3 x, y, z; Quaternion x, y, z, w; Color r, g, b, a)."""
    return b"".join(field_double(i, v) for i, v in enumerate(values, start=1) if v != 0.0)


def timestamp_field(number: int, t_ns: int) -> bytes:
    """A google.protobuf.Timestamp field (seconds = 1, nanos = 2) for t_ns >= 0 [ns]."""
    sec, nsec = divmod(t_ns, 1_000_000_000)
    body = (b"\x08" + varint(sec) if sec else b"") + (b"\x10" + varint(nsec) if nsec else b"")
    return field_bytes(number, body)


def length_prefix(number: int, n: int) -> bytes:
    """Key and length of a length-delimited field of n bytes (the payload follows)."""
    if number < 16 and n < 0x80:
        return bytes((number << 3 | LENGTH_DELIMITED, n))
    return key(number, LENGTH_DELIMITED) + varint(n)
