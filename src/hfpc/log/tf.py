"""The arm's frame tree for /tf: world -> link1 -> link2 -> tip.

World x is the paper's x1 (horizontal, the wall normal), world z is x2
(vertical). Joint axes are along -y, so a positive angle lifts the arm:
link1 = rotation q1 about -y at the origin; link2 = translation (l1, 0, 0) in
link1, then rotation q2 about -y; tip = translation (l2, 0, 0) in link2. Hence
tip x1 = l1 cos q1 + l2 cos(q1+q2), x2 = l1 sin q1 + l2 sin(q1+q2).
"""

from __future__ import annotations

import math
import struct

from hfpc.log.wire import field_bytes, field_string, message_doubles, timestamp_field

WORLD, LINK1, LINK2, TIP = "world", "link1", "link2", "tip"
"""Frame ids."""


def joint_quaternion(angle: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by ``angle`` [rad] about -y; y and w NaN for
    an infinite angle as for a NaN one (math.sin refuses infinity; a diverged state is
    still logged)."""
    h = 0.5 * angle if math.isfinite(angle) else math.nan
    return (0.0, -math.sin(h), 0.0, math.cos(h))


_PACK_ROTATION = struct.Struct("<BBBdBd").pack  # FrameTransform.rotation with only y and w


def _rotation_field(angle: float) -> bytes:
    """FrameTransform.rotation (field 5) for ``angle`` about -y, zeros left out like the SDK's."""
    x, y, z, w = joint_quaternion(angle)
    if y != 0.0 and w != 0.0:
        return _PACK_ROTATION(0x2A, 18, 0x11, y, 0x21, w)
    return field_bytes(5, message_doubles((x, y, z, w)))


class TransformsEncoder:
    """The foxglove.FrameTransforms of the arm as protobuf bytes: world -> link1 (q1),
    link1 -> link2 (l1 along x, q2), link2 -> tip (l2 along x), each stamped. The
    episode logs /tf through a raw channel with the SDK's schema; building the SDK's
    message objects for every message would cost more than the rest of the step."""

    def __init__(self, lengths: tuple[float, float]) -> None:
        l1, l2 = lengths
        # FrameTransform fields after the timestamp: parent 2, child 3, translation 4, rotation 5
        self._link1 = field_string(2, WORLD) + field_string(3, LINK1) + field_bytes(4, b"")
        self._link2 = (
            field_string(2, LINK1) + field_string(3, LINK2) + field_bytes(4, message_doubles((l1, 0.0, 0.0)))
        )
        self._tip = (
            field_string(2, LINK2) + field_string(3, TIP)
            + field_bytes(4, message_doubles((l2, 0.0, 0.0)))
            + field_bytes(5, message_doubles((0.0, 0.0, 0.0, 1.0)))
        )  # fmt: skip

    def encode(self, t_ns: int, q1: float, q2: float) -> bytes:
        """The FrameTransforms at joint angles (q1, q2) [rad], stamped t_ns [ns], as bytes."""
        ts = timestamp_field(1, t_ns)
        return (
            field_bytes(1, ts + self._link1 + _rotation_field(q1))
            + field_bytes(1, ts + self._link2 + _rotation_field(q2))
            + field_bytes(1, ts + self._tip)
        )
