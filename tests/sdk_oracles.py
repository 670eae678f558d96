"""The foxglove SDK's own message objects for /scene and /tf: the reference the hand-written
encoders (hfpc.log.scene.SceneEncoder, hfpc.log.tf.TransformsEncoder) are checked against.

SceneBuilder builds the foxglove.SceneUpdate of one instant from the SDK's classes,
arm_transforms the foxglove.FrameTransforms of the arm; both use the constants of
:mod:`hfpc.log.scene` and :mod:`hfpc.log.tf`, so only the encoding differs.
"""

from __future__ import annotations

from collections.abc import Sequence

from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    Vector3,
)

from hfpc.log.scene import (
    ARROW_HEAD_DIAMETER,
    ARROW_HEAD_MAX,
    ARROW_SHAFT_DIAMETER,
    FORCE_ARROW_SCALE,
    FORCE_RGBA,
    IDENTITY,
    LINK_DIAMETER,
    LINK_RGBA,
    MINUS_X,
    REF_RGBA,
    TIP_RGBA,
    WALL_RGBA,
    WALL_THICKNESS,
    WALL_WIDTH,
    Z_TO_X,
    ArmGeometry,
)
from hfpc.log.tf import TIP, WORLD, joint_quaternion, link_frame


def timestamp(t_ns: int) -> Timestamp:
    """Foxglove Timestamp for a time in integer nanoseconds (>= 0) [ns]."""
    sec, nsec = divmod(t_ns, 1_000_000_000)
    return Timestamp(sec=sec, nsec=nsec)


def _quat(angle: float) -> Quaternion:
    x, y, z, w = joint_quaternion(angle)
    return Quaternion(x=x, y=y, z=z, w=w)


_ORIGIN = Vector3(x=0.0, y=0.0, z=0.0)
_IDENTITY_Q = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)


def arm_transforms(t_ns: int, q: Sequence[float], lengths: Sequence[float]) -> FrameTransforms:
    """The n + 1 transforms of an n-link arm at joint angles q [rad] (n of them, as many as
    its link lengths [m]), each stamped t_ns [ns]: world -> link1, link_i -> link_(i+1), link_n -> tip."""
    ts = timestamp(t_ns)
    frames = [WORLD, *(link_frame(i) for i in range(len(lengths))), TIP]
    offsets = [_ORIGIN, *(Vector3(x=length, y=0.0, z=0.0) for length in lengths)]
    rotations = [*(_quat(a) for a in q), _IDENTITY_Q]
    return FrameTransforms(
        transforms=[
            FrameTransform(timestamp=ts, parent_frame_id=frames[i], child_frame_id=frames[i + 1],
                           translation=offsets[i], rotation=rotations[i])
            for i in range(len(lengths) + 1)
        ]
    )  # fmt: skip


def _q(xyzw: tuple[float, float, float, float]) -> Quaternion:
    x, y, z, w = xyzw
    return Quaternion(x=x, y=y, z=z, w=w)


def _c(rgba: tuple[float, float, float, float]) -> Color:
    r, g, b, a = rgba
    return Color(r=r, g=g, b=b, a=a)


_Z_TO_X = _q(Z_TO_X)
_IDENTITY = _q(IDENTITY)
_MINUS_X = _q(MINUS_X)
_LINK_COLOR = _c(LINK_RGBA)
_TIP_COLOR = _c(TIP_RGBA)
_WALL_COLOR = _c(WALL_RGBA)
_REF_COLOR = _c(REF_RGBA)
_FORCE_COLOR = _c(FORCE_RGBA)


def arrow_lengths(force: float) -> tuple[float, float]:
    """(shaft, head) length [m] of the force arrow for a force > 0 [N]."""
    length = FORCE_ARROW_SCALE * force
    head = min(ARROW_HEAD_MAX, 0.5 * length)
    return length - head, head


def _v(x: float, y: float, z: float) -> Vector3:
    return Vector3(x=x, y=y, z=z)


class SceneBuilder:
    """Builds the SceneUpdate for one instant; the static shapes are made once."""

    def __init__(self, geometry: ArmGeometry) -> None:
        self._g = geometry
        d = LINK_DIAMETER
        self._links = [
            CylinderPrimitive(
                pose=Pose(position=_v(0.5 * length, 0.0, 0.0), orientation=_Z_TO_X),
                size=_v(d, d, length), bottom_scale=1.0, top_scale=1.0, color=_LINK_COLOR,
            )
            for length in geometry.lengths
        ]  # fmt: skip
        dia = 2.0 * geometry.tip_radius
        self._tip = SpherePrimitive(
            pose=Pose(position=_v(0.0, 0.0, 0.0), orientation=_IDENTITY),
            size=_v(dia, dia, dia), color=_TIP_COLOR,
        )  # fmt: skip
        self._wall = self._wall_cube(0.0)
        self._ref_size = _v(dia, dia, dia)

    def _wall_cube(self, offset: float) -> CubePrimitive:
        g = self._g
        lo, hi = g.wall_height
        return CubePrimitive(
            pose=Pose(
                position=_v(g.wall_x + 0.5 * WALL_THICKNESS + offset, 0.0, 0.5 * (lo + hi)),
                orientation=_IDENTITY,
            ),
            size=_v(WALL_THICKNESS, WALL_WIDTH, hi - lo),
            color=_WALL_COLOR,
        )

    def update(
        self, t_ns: int, tip: tuple[float, float], ref: tuple[float, float], force: float,
        wall_offset: float = 0.0,
    ) -> SceneUpdate:
        """The scene at t_ns [ns]: tip (x1, x2) [m], reference (x1, x2) [m], force [N];
        wall_offset [m]: how far the wall has moved beyond its place (+x1), a retraction fault."""
        ts = timestamp(t_ns)
        wall = self._wall if wall_offset == 0.0 else self._wall_cube(wall_offset)
        arrows = []
        if force > 0.0:
            shaft, head = arrow_lengths(force)
            arrows.append(
                ArrowPrimitive(
                    pose=Pose(position=_v(tip[0], 0.0, tip[1]), orientation=_MINUS_X),
                    shaft_length=shaft, shaft_diameter=ARROW_SHAFT_DIAMETER,
                    head_length=head, head_diameter=ARROW_HEAD_DIAMETER, color=_FORCE_COLOR,
                )
            )  # fmt: skip
        ref_sphere = SpherePrimitive(
            pose=Pose(position=_v(ref[0], 0.0, ref[1]), orientation=_IDENTITY),
            size=self._ref_size, color=_REF_COLOR,
        )  # fmt: skip
        return SceneUpdate(
            entities=[
                *(SceneEntity(timestamp=ts, frame_id=link_frame(i), id=link_frame(i), frame_locked=True,
                              cylinders=[link]) for i, link in enumerate(self._links)),
                SceneEntity(timestamp=ts, frame_id=TIP, id="tip", frame_locked=True,
                            spheres=[self._tip]),
                SceneEntity(timestamp=ts, frame_id=WORLD, id="wall", cubes=[wall]),
                SceneEntity(timestamp=ts, frame_id=WORLD, id="reference", spheres=[ref_sphere]),
                SceneEntity(timestamp=ts, frame_id=WORLD, id="contact_force", arrows=arrows),
            ]
        )  # fmt: skip


