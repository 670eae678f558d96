"""The /scene SceneUpdate: links, tip, wall, reference point and contact-force arrow.

Links are cylinders in their own frames (a CylinderPrimitive's axis is +z, so
each is turned +90 deg about y onto the link's +x); the tip sphere is in frame
``tip``; the wall (a cube whose -x face is at x = wall_x) and the reference
point x_des are in ``world``. The force arrow shows the wall's force on the
arm: tail at the tip point, pointing -x, FORCE_ARROW_SCALE long per newton.
"""

from __future__ import annotations

import math
from typing import Final

from foxglove.messages import (
    ArrowPrimitive,
    Color,
    CubePrimitive,
    CylinderPrimitive,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Vector3,
)

from hfpc.log.frames import LINK1, LINK2, TIP, WORLD, timestamp
from hfpc.log.types import ArmGeometry

FORCE_ARROW_SCALE: Final = 0.01
"""Length of the force arrow per unit force [m/N] (1 cm per N: 20 N draws 0.2 m)."""

LINK_DIAMETER: Final = 0.03
"""Drawn diameter of the link cylinders [m]."""

WALL_THICKNESS: Final = 0.05
"""Drawn thickness of the wall along x [m]."""

WALL_WIDTH: Final = 0.4
"""Drawn width of the wall along y [m]."""

_S = math.sqrt(0.5)
_Z_TO_X = Quaternion(x=0.0, y=_S, z=0.0, w=_S)  # +90 deg about y: +z onto +x
_IDENTITY = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
_MINUS_X = Quaternion(x=0.0, y=0.0, z=1.0, w=0.0)  # 180 deg about z: +x onto -x
_LINK_COLOR = Color(r=0.2, g=0.45, b=0.85, a=1.0)
_TIP_COLOR = Color(r=0.95, g=0.6, b=0.1, a=1.0)
_WALL_COLOR = Color(r=0.6, g=0.6, b=0.6, a=0.5)
_REF_COLOR = Color(r=0.1, g=0.8, b=0.2, a=0.8)
_FORCE_COLOR = Color(r=0.9, g=0.1, b=0.1, a=1.0)


def _v(x: float, y: float, z: float) -> Vector3:
    return Vector3(x=x, y=y, z=z)


class SceneBuilder:
    """Builds the SceneUpdate for one instant; the static shapes are made once."""

    def __init__(self, geometry: ArmGeometry) -> None:
        self._g = geometry
        l1, l2 = geometry.lengths
        d = LINK_DIAMETER
        self._link1 = CylinderPrimitive(
            pose=Pose(position=_v(0.5 * l1, 0.0, 0.0), orientation=_Z_TO_X),
            size=_v(d, d, l1), bottom_scale=1.0, top_scale=1.0, color=_LINK_COLOR,
        )  # fmt: skip
        self._link2 = CylinderPrimitive(
            pose=Pose(position=_v(0.5 * l2, 0.0, 0.0), orientation=_Z_TO_X),
            size=_v(d, d, l2), bottom_scale=1.0, top_scale=1.0, color=_LINK_COLOR,
        )  # fmt: skip
        dia = 2.0 * geometry.tip_radius
        self._tip = SpherePrimitive(
            pose=Pose(position=_v(0.0, 0.0, 0.0), orientation=_IDENTITY),
            size=_v(dia, dia, dia), color=_TIP_COLOR,
        )  # fmt: skip
        lo, hi = geometry.wall_height
        self._wall = CubePrimitive(
            pose=Pose(
                position=_v(geometry.wall_x + 0.5 * WALL_THICKNESS, 0.0, 0.5 * (lo + hi)),
                orientation=_IDENTITY,
            ),
            size=_v(WALL_THICKNESS, WALL_WIDTH, hi - lo),
            color=_WALL_COLOR,
        )
        self._ref_size = _v(dia, dia, dia)

    def update(
        self, t_ns: int, tip: tuple[float, float], ref: tuple[float, float], force: float
    ) -> SceneUpdate:
        """The scene at t_ns [ns]: tip (x1, x2) [m], reference (x1, x2) [m], force [N]."""
        ts = timestamp(t_ns)
        arrows = []
        if force > 0.0:
            length = FORCE_ARROW_SCALE * force
            head = min(0.03, 0.5 * length)
            arrows.append(
                ArrowPrimitive(
                    pose=Pose(position=_v(tip[0], 0.0, tip[1]), orientation=_MINUS_X),
                    shaft_length=length - head, shaft_diameter=0.008,
                    head_length=head, head_diameter=0.02, color=_FORCE_COLOR,
                )
            )  # fmt: skip
        ref_sphere = SpherePrimitive(
            pose=Pose(position=_v(ref[0], 0.0, ref[1]), orientation=_IDENTITY),
            size=self._ref_size, color=_REF_COLOR,
        )  # fmt: skip
        return SceneUpdate(
            entities=[
                SceneEntity(timestamp=ts, frame_id=LINK1, id="link1", frame_locked=True,
                            cylinders=[self._link1]),
                SceneEntity(timestamp=ts, frame_id=LINK2, id="link2", frame_locked=True,
                            cylinders=[self._link2]),
                SceneEntity(timestamp=ts, frame_id=TIP, id="tip", frame_locked=True,
                            spheres=[self._tip]),
                SceneEntity(timestamp=ts, frame_id=WORLD, id="wall", cubes=[self._wall]),
                SceneEntity(timestamp=ts, frame_id=WORLD, id="reference", spheres=[ref_sphere]),
                SceneEntity(timestamp=ts, frame_id=WORLD, id="contact_force", arrows=arrows),
            ]
        )  # fmt: skip
