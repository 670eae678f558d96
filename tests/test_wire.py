"""The hand-written /tf and /scene encoders against the SDK's own messages.

The episode logs /tf and /scene as bytes made by :class:`TransformsEncoder` and
:class:`SceneEncoder` (on raw channels with the SDK's schemas); these must
decode, with the schema the MCAP file carries, to exactly the message the SDK
encodes from the same inputs (the SDK objects built by SceneBuilder.update and
arm_transforms, kept beside the tests as the reference).
"""

from __future__ import annotations

import numpy as np
import pytest
from foxglove.messages import FrameTransforms, SceneUpdate
from google.protobuf.internal.encoder import _VarintBytes
from hypothesis import given
from hypothesis import strategies as st

from helpers import message_class
from hfpc.log.scene import ArmGeometry, SceneEncoder, entity_ids
from hfpc.log.tf import TransformsEncoder
from hfpc.log.wire import field_bytes, timestamp_field, varint
from sdk_oracles import SceneBuilder, arm_transforms

SCENE = message_class(SceneUpdate.get_schema())
TRANSFORMS = message_class(FrameTransforms.get_schema())
GEOMETRIES = (
    ArmGeometry(),
    ArmGeometry(lengths=(0.3, 0.5), tip_radius=0.02, wall_x=0.4, wall_height=(-0.2, 1.1)),
    ArmGeometry(lengths=(0.432, 0.432, 0.25)),
    ArmGeometry(lengths=(0.3, 0.2, 0.1), tip_radius=0.02, wall_x=0.5),
)


@pytest.mark.parametrize("n", [0, 1, 127, 128, 300, 16383, 16384, 999_999_999, 2**35, 2**63 + 5])
def test_varint_matches_protobuf(n: int) -> None:
    assert varint(n) == _VarintBytes(n)


def test_length_delimited_field_long_payload() -> None:
    payload = bytes(range(256)) * 2  # 512 bytes: a two-byte length
    assert field_bytes(2, payload) == b"\x12" + _VarintBytes(512) + payload
    assert field_bytes(20, b"ab") == _VarintBytes(20 << 3 | 2) + b"\x02ab"


def test_timestamp_field_zero_parts_left_out() -> None:
    assert timestamp_field(1, 0) == b"\x0a\x00"
    assert timestamp_field(1, 2 * 10**9) == b"\x0a\x02\x08\x02"
    assert timestamp_field(1, 5) == b"\x0a\x02\x10\x05"


finite = st.floats(-10.0, 10.0, allow_nan=False, width=64)
edge = st.sampled_from([0.0, -0.0, 1e-300, -1e-300, 1.0, -2.5])


@given(
    t_ns=st.integers(0, 10**12),
    tip=st.tuples(finite | edge, finite | edge),
    ref=st.tuples(finite | edge, finite | edge),
    force=st.floats(-50.0, 500.0, allow_nan=False) | edge,
    geometry=st.sampled_from(GEOMETRIES),
    wall=st.sampled_from([0.0, 0.05, 0.3]) | st.floats(0.0, 1.0),
)
def test_scene_bytes_decode_to_the_sdk_message(
    t_ns: int, tip: tuple[float, float], ref: tuple[float, float], force: float, geometry: ArmGeometry,
    wall: float,
) -> None:
    sdk = SCENE.FromString(SceneBuilder(geometry).update(t_ns, tip, ref, force, wall).encode())
    ours = SCENE.FromString(SceneEncoder(geometry).encode(t_ns, tip, ref, force, wall))
    assert ours == sdk
    cube = ours.entities[len(geometry.lengths) + 1].cubes[0]  # after the links and the tip
    assert cube.pose.position.x - 0.5 * cube.size.x == pytest.approx(geometry.wall_x + wall)  # face
    assert [e.id for e in ours.entities] == list(entity_ids(len(geometry.lengths)))
    assert len(ours.entities[-1].arrows) == (1 if force > 0.0 else 0)


@given(
    t_ns=st.integers(0, 10**12),
    q=st.tuples(finite | edge, finite | edge, finite | edge),
    geometry=st.sampled_from(GEOMETRIES),
)
def test_tf_bytes_decode_to_the_sdk_message(
    t_ns: int, q: tuple[float, float, float], geometry: ArmGeometry
) -> None:
    angles = q[: len(geometry.lengths)]
    sdk = TRANSFORMS.FromString(arm_transforms(t_ns, angles, geometry.lengths).encode())
    ours = TRANSFORMS.FromString(TransformsEncoder(geometry.lengths).encode(t_ns, angles))
    assert ours == sdk


def test_scene_encoder_reuses_pieces_across_timestamp_lengths() -> None:
    """The cached fixed entities are keyed by the timestamp's byte length: messages at
    times of every length, in any order, still match the SDK's."""
    g = GEOMETRIES[0]
    enc, ref = SceneEncoder(g), SceneBuilder(g)
    times = [0, 5, 300, 10**6, 10**9, 10**9 + 1, 3 * 10**9 + 123_456_789, 7, 2**40]
    for t_ns in times + times[::-1]:
        args = (t_ns, (0.61, -0.02), (0.61, 0.03), 21.5)
        assert SCENE.FromString(enc.encode(*args)) == SCENE.FromString(ref.update(*args).encode())


def test_decoded_arrow_matches_the_force() -> None:
    """A property of the message itself, not of the comparison: the arrow starts at the tip,
    points along -x and is FORCE_ARROW_SCALE long per newton."""
    from hfpc.log.scene import FORCE_ARROW_SCALE

    data = SceneEncoder(GEOMETRIES[0]).encode(12_345_000_000, (0.6123, -0.0456), (0.61, 0.0), 18.0)
    m = SCENE.FromString(data)
    (arrow,) = m.entities[-1].arrows
    assert (arrow.pose.position.x, arrow.pose.position.y, arrow.pose.position.z) == (0.6123, 0.0, -0.0456)
    assert arrow.shaft_length + arrow.head_length == pytest.approx(FORCE_ARROW_SCALE * 18.0)
    o = arrow.pose.orientation
    assert np.allclose([o.x, o.y, o.z, o.w], [0.0, 0.0, 1.0, 0.0])
    assert m.entities[0].timestamp.seconds == 12 and m.entities[0].timestamp.nanos == 345_000_000


def test_scene_encoder_cache_stays_bounded() -> None:
    """A wall moved to many places (a caller of EpisodeLog.wall_moved) does not grow the
    cache of fixed pieces without bound, and every message still matches the SDK's."""
    g = GEOMETRIES[0]
    enc, ref = SceneEncoder(g), SceneBuilder(g)
    for k in range(500):
        args = (10**9 + k * 10**6, (0.61, 0.0), (0.61, 0.01), 20.0, k * 1e-4)
        assert SCENE.FromString(enc.encode(*args)) == SCENE.FromString(ref.update(*args).encode())
    assert len(enc._static_pieces) <= 64
