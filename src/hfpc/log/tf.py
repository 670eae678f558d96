"""The arm's frame tree for /tf: world -> link1 -> ... -> link_n -> tip, n = 2 or 3 links.

World x is the paper's x1 (horizontal, the wall normal), world z is x2
(vertical). Joint axes are along -y, so a positive angle lifts the arm:
link1 = rotation q1 about -y at the origin; link_(i+1) = translation (l_i, 0, 0) in
link_i, then rotation q_(i+1) about -y; tip = translation (l_n, 0, 0) in link_n. Hence
for two links tip x1 = l1 cos q1 + l2 cos(q1+q2), x2 = l1 sin q1 + l2 sin(q1+q2), and
each further link adds l_i (cos, sin) of the sum of the angles up to it.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence

from hfpc.errors import ConfigError
from hfpc.log.wire import field_bytes, field_string, message_doubles, timestamp_field
from hfpc.sim.record import JOINTS

WORLD, TIP = "world", "tip"
"""Frame ids of the root and of the tip point."""


def link_frame(i: int) -> str:
    """Frame id of link i + 1 (0-based joint i): "link1", "link2", ..."""
    return f"link{i + 1}"


LINK1, LINK2 = link_frame(0), link_frame(1)
"""Frame ids of the first two links (every arm has them)."""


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


def check_lengths(lengths: Sequence[float]) -> int:
    """The links of ``lengths`` (2 to :data:`hfpc.sim.record.JOINTS`), else a one-line ConfigError."""
    if not isinstance(lengths, Sequence) or not 2 <= len(lengths) <= JOINTS:
        raise ConfigError(f"lengths must be 2 to {JOINTS} link lengths [m], got {lengths!r}")
    return len(lengths)


class TransformsEncoder:
    """The foxglove.FrameTransforms of an n-link arm as protobuf bytes, n = len(lengths)
    [m]: world -> link1 (q1), link_i -> link_(i+1) (l_i along x, q_(i+1)), link_n -> tip
    (l_n along x), each stamped. The episode logs /tf through a raw channel with the SDK's
    schema; building the SDK's message objects for every message would cost more than the
    rest of the step."""

    def __init__(self, lengths: Sequence[float]) -> None:
        self.n = n = check_lengths(lengths)
        # FrameTransform fields after the timestamp: parent 2, child 3, translation 4, rotation 5;
        # the first link sits at the origin (its translation an empty Vector3, as the SDK writes it)
        offsets = [b"", *(message_doubles((float(length), 0.0, 0.0)) for length in lengths)]
        parents = [WORLD, *(link_frame(i) for i in range(n))]
        children = [*(link_frame(i) for i in range(n)), TIP]
        self._joints = tuple(
            field_string(2, parents[i]) + field_string(3, children[i]) + field_bytes(4, offsets[i])
            for i in range(n)
        )
        self._tip = (
            field_string(2, parents[n]) + field_string(3, TIP) + field_bytes(4, offsets[n])
            + field_bytes(5, message_doubles((0.0, 0.0, 0.0, 1.0)))
        )  # fmt: skip

    def encode(self, t_ns: int, q: Sequence[float]) -> bytes:
        """The FrameTransforms at the n joint angles q [rad], stamped t_ns [ns], as bytes."""
        if len(q) != self.n:
            raise ConfigError(f"q must hold {self.n} joint angles [rad], got {len(q)}")
        ts = timestamp_field(1, t_ns)
        joints = zip(self._joints, q, strict=True)
        return b"".join([field_bytes(1, ts + head + _rotation_field(a)) for head, a in joints]
                        + [field_bytes(1, ts + self._tip)])
