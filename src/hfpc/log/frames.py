"""The arm's frame tree for /tf: world -> link1 -> link2 -> tip.

World x is the paper's x1 (horizontal, the wall normal), world z is x2
(vertical). Joint axes are along -y, so a positive angle lifts the arm:
link1 = rotation q1 about -y at the origin; link2 = translation (l1, 0, 0) in
link1, then rotation q2 about -y; tip = translation (l2, 0, 0) in link2. Hence
tip x1 = l1 cos q1 + l2 cos(q1+q2), x2 = l1 sin q1 + l2 sin(q1+q2).
"""

from __future__ import annotations

import math

from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Timestamp, Vector3

WORLD, LINK1, LINK2, TIP = "world", "link1", "link2", "tip"
"""Frame ids."""


def timestamp(t_ns: int) -> Timestamp:
    """Foxglove Timestamp for a time in integer nanoseconds (>= 0) [ns]."""
    sec, nsec = divmod(t_ns, 1_000_000_000)
    return Timestamp(sec=sec, nsec=nsec)


def joint_quaternion(angle: float) -> tuple[float, float, float, float]:
    """Quaternion (x, y, z, w) of a rotation by ``angle`` [rad] about -y."""
    h = 0.5 * angle
    return (0.0, -math.sin(h), 0.0, math.cos(h))


def _quat(angle: float) -> Quaternion:
    x, y, z, w = joint_quaternion(angle)
    return Quaternion(x=x, y=y, z=z, w=w)


_ORIGIN = Vector3(x=0.0, y=0.0, z=0.0)
_IDENTITY = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)


def arm_transforms(t_ns: int, q1: float, q2: float, lengths: tuple[float, float]) -> FrameTransforms:
    """The three transforms of the arm at joint angles (q1, q2) [rad], each stamped t_ns [ns]."""
    ts = timestamp(t_ns)
    l1, l2 = lengths
    return FrameTransforms(
        transforms=[
            FrameTransform(
                timestamp=ts, parent_frame_id=WORLD, child_frame_id=LINK1,
                translation=_ORIGIN, rotation=_quat(q1),
            ),
            FrameTransform(
                timestamp=ts, parent_frame_id=LINK1, child_frame_id=LINK2,
                translation=Vector3(x=l1, y=0.0, z=0.0), rotation=_quat(q2),
            ),
            FrameTransform(
                timestamp=ts, parent_frame_id=LINK2, child_frame_id=TIP,
                translation=Vector3(x=l2, y=0.0, z=0.0), rotation=_IDENTITY,
            ),
        ]
    )  # fmt: skip
