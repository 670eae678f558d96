"""The /scene SceneUpdate: links (2 or 3), tip, wall, reference point and contact-force arrow.

Links are cylinders in their own frames, link1 ... link_n of :mod:`hfpc.log.tf` (a
CylinderPrimitive's axis is +z, so each is turned +90 deg about y onto the link's +x); the
tip sphere is in frame ``tip``; the wall (a cube whose -x face is at x = wall_x) and the
reference point x_des are in ``world``. The force arrow shows the wall's force on the arm:
tail at the tip point, pointing -x, FORCE_ARROW_SCALE long per newton.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from typing import Final

from hfpc.errors import ConfigError, check_finite, check_positive
from hfpc.log.tf import TIP, WORLD, check_lengths, link_frame
from hfpc.log.wire import (
    field_bool,
    field_bytes,
    field_double,
    field_string,
    length_prefix,
    message_doubles,
    timestamp_field,
)

FORCE_ARROW_SCALE: Final = 0.01
"""Length of the force arrow per unit force [m/N] (1 cm per N: 20 N draws 0.2 m)."""

LINK_DIAMETER: Final = 0.03
"""Drawn diameter of the link cylinders [m]."""

WALL_THICKNESS: Final = 0.05
"""Drawn thickness of the wall along x [m]."""

WALL_WIDTH: Final = 0.4
"""Drawn width of the wall along y [m]."""

_S = math.sqrt(0.5)
Z_TO_X: Final = (0.0, _S, 0.0, _S)
"""Quaternion (x, y, z, w): +90 deg about y, +z onto +x (cylinder axis onto the link)."""
IDENTITY: Final = (0.0, 0.0, 0.0, 1.0)
MINUS_X: Final = (0.0, 0.0, 1.0, 0.0)
"""Quaternion: 180 deg about z, +x onto -x (the force arrow points into the arm)."""
LINK_RGBA: Final = (0.2, 0.45, 0.85, 1.0)
TIP_RGBA: Final = (0.95, 0.6, 0.1, 1.0)
WALL_RGBA: Final = (0.6, 0.6, 0.6, 0.5)
REF_RGBA: Final = (0.1, 0.8, 0.2, 0.8)
FORCE_RGBA: Final = (0.9, 0.1, 0.1, 1.0)
ARROW_SHAFT_DIAMETER: Final = 0.015
"""[m]"""
ARROW_HEAD_DIAMETER: Final = 0.04
"""[m]"""
ARROW_HEAD_MAX: Final = 0.04
"""Longest arrow head [m]; a short arrow's head is half its length."""



def entity_ids(n: int) -> tuple[str, ...]:
    """The SceneEntity ids of every /scene message of an n-link arm, in order: each link's
    (its frame's id), then the tip, the wall, the reference and the contact force."""
    return (*(link_frame(i) for i in range(n)), "tip", "wall", "reference", "contact_force")


ENTITY_IDS: Final = entity_ids(2)
"""The SceneEntity ids of every /scene message of the two-link arm, in order."""


@dataclass(frozen=True)
class ArmGeometry:
    """What the 3-D scene needs to draw the arm and the wall.

    lengths: link lengths (l1, ..., l_n) [m], 2 or 3 links, joint i to joint i + 1 and the
    last joint to the tip (:attr:`hfpc.model.plant.Plant.lengths`).
    tip_radius: radius of the drawn tip sphere [m].
    wall_x: x1e, the face of the wall seen by the tip point [m].
    wall_height: (bottom, top) z range of the drawn wall [m].
    """

    lengths: tuple[float, ...] = (0.432, 0.432)
    tip_radius: float = 0.025
    wall_x: float = 0.61
    wall_height: tuple[float, float] = (-0.9, 0.9)

    def __post_init__(self) -> None:
        check_lengths(self.lengths)
        for i, v in enumerate(self.lengths):
            check_positive(f"lengths[{i}]", v, "m")
        check_positive("tip_radius", self.tip_radius, "m")
        check_finite("wall_x", self.wall_x, "m")
        if len(self.wall_height) != 2:
            raise ConfigError(f"wall_height must be (bottom, top) [m], got {self.wall_height!r}")
        lo = check_finite("wall_height[0]", self.wall_height[0], "m")
        hi = check_finite("wall_height[1]", self.wall_height[1], "m")
        if not hi > lo:
            raise ConfigError(f"wall_height must have bottom < top [m], got {self.wall_height!r}")


def arrow_lengths(force: float) -> tuple[float, float]:
    """(shaft, head) length [m] of the force arrow for a force > 0 [N]."""
    length = FORCE_ARROW_SCALE * force
    head = min(ARROW_HEAD_MAX, 0.5 * length)
    return length - head, head


def _pose(position: tuple[float, float, float], orientation: tuple[float, float, float, float]) -> bytes:
    return field_bytes(1, message_doubles(position)) + field_bytes(2, message_doubles(orientation))


def _entity_head(frame_id: str, entity_id: str, frame_locked: bool) -> bytes:
    """SceneEntity fields 2, 3 and 5 (the SDK leaves a false frame_locked out)."""
    head = field_string(2, frame_id) + field_string(3, entity_id)
    return head + field_bool(5, True) if frame_locked else head


_PACK_XZ = struct.Struct("<BdBd").pack  # Vector3 with only x (field 1) and z (field 3)
_PACK_ARROW = struct.Struct("<BdBdBdBd").pack  # ArrowPrimitive fields 2-5, doubles


def _position_xz(x: float, z: float) -> bytes:
    """Pose.position (x, 0, z) as field 1 of a Pose, zeros left out like the SDK's."""
    if x != 0.0 and z != 0.0:
        return b"\x0a\x12" + _PACK_XZ(0x09, x, 0x19, z)
    return field_bytes(1, message_doubles((x, 0.0, z)))


class SceneEncoder:
    """The foxglove.SceneUpdate of one instant as protobuf bytes, without building SDK
    objects (the episode logs /scene through a raw channel with the SDK's schema).
    Everything but the timestamps, the reference point, the force arrow and a moved
    wall is encoded once."""

    def __init__(self, geometry: ArmGeometry) -> None:
        d = LINK_DIAMETER
        dia = 2.0 * geometry.tip_radius
        lo, hi = geometry.wall_height

        def cylinder(length: float) -> bytes:
            return (
                field_bytes(1, _pose((0.5 * length, 0.0, 0.0), Z_TO_X))
                + field_bytes(2, message_doubles((d, d, length)))
                + field_double(3, 1.0) + field_double(4, 1.0)
                + field_bytes(5, message_doubles(LINK_RGBA))
            )  # fmt: skip

        tip = (
            field_bytes(1, _pose((0.0, 0.0, 0.0), IDENTITY))
            + field_bytes(2, message_doubles((dia, dia, dia)))
            + field_bytes(3, message_doubles(TIP_RGBA))
        )
        self._wall_x, self._wall_z = geometry.wall_x + 0.5 * WALL_THICKNESS, 0.5 * (lo + hi)
        self._wall_head = _entity_head(WORLD, "wall", False)
        self._wall_rest = (
            field_bytes(2, message_doubles((WALL_THICKNESS, WALL_WIDTH, hi - lo)))
            + field_bytes(3, message_doubles(WALL_RGBA))
        )
        # SceneEntity bodies after the timestamp (field 1): arrows 7, cubes 8, spheres 9, cylinders 10
        self._static = (
            *(_entity_head(link_frame(i), link_frame(i), True) + field_bytes(10, cylinder(length))
              for i, length in enumerate(geometry.lengths)),
            _entity_head(TIP, "tip", True) + field_bytes(9, tip),
        )
        self._static_pieces: dict[tuple[int, float], list[bytes]] = {}
        self._ref_head = _entity_head(WORLD, "reference", False)
        self._ref_orientation = field_bytes(2, message_doubles(IDENTITY))
        self._ref_rest = field_bytes(2, message_doubles((dia, dia, dia))) + field_bytes(
            3, message_doubles(REF_RGBA)
        )
        self._force_head = _entity_head(WORLD, "contact_force", False)
        self._arrow_orientation = field_bytes(2, message_doubles(MINUS_X))
        self._arrow_color = field_bytes(6, message_doubles(FORCE_RGBA))

    def _pieces(self, n_ts: int, wall_offset: float) -> list[bytes]:
        """[p0, b0 + p1, ..., b_last]: the fixed entities (links, tip, the wall moved by
        wall_offset [m]) joined by a timestamp of n_ts bytes."""
        pose = _pose((self._wall_x + wall_offset, 0.0, self._wall_z), IDENTITY)
        wall = field_bytes(1, pose) + self._wall_rest
        pieces, tail = [], b""
        for body in (*self._static, self._wall_head + field_bytes(8, wall)):
            pieces.append(tail + length_prefix(2, n_ts + len(body)))
            tail = body
        return [*pieces, tail]

    def encode(
        self, t_ns: int, tip: tuple[float, float], ref: tuple[float, float], force: float,
        wall_offset: float = 0.0,
    ) -> bytes:
        """The SceneUpdate at t_ns [ns] as bytes: tip (x1, x2) [m], reference (x1, x2) [m], force
        [N]; wall_offset [m]: how far the wall has moved beyond its place (+x1), a retraction fault."""
        ts = timestamp_field(1, t_ns)
        n_ts = len(ts)
        # SceneUpdate.entities (field 2), each a SceneEntity: timestamp, then its body; the
        # fixed entities are prefix_k + ts + body_k, i.e. ts.join of pieces that depend on
        # the timestamp's length and the wall's place only (a few of each per episode)
        pieces = self._static_pieces.get((n_ts, wall_offset))
        if pieces is None:
            if len(self._static_pieces) >= 64:  # a wall moved to many places: stay bounded
                self._static_pieces.clear()
            pieces = self._static_pieces[(n_ts, wall_offset)] = self._pieces(n_ts, wall_offset)
        parts = [ts.join(pieces)]
        # the reference sphere: pose (position, orientation), size, color
        pose = _position_xz(ref[0], ref[1]) + self._ref_orientation
        sphere = length_prefix(1, len(pose)) + pose + self._ref_rest
        body = self._ref_head + length_prefix(9, len(sphere)) + sphere
        parts += (length_prefix(2, n_ts + len(body)), ts, body)
        body = self._force_head
        if force > 0.0:
            shaft, head = arrow_lengths(force)
            pose = _position_xz(tip[0], tip[1]) + self._arrow_orientation
            arrow = (
                length_prefix(1, len(pose)) + pose
                + _PACK_ARROW(0x11, shaft, 0x19, ARROW_SHAFT_DIAMETER, 0x21, head, 0x29, ARROW_HEAD_DIAMETER)
                + self._arrow_color
            )  # fmt: skip
            body += length_prefix(7, len(arrow)) + arrow
        parts += (length_prefix(2, n_ts + len(body)), ts, body)
        return b"".join(parts)
