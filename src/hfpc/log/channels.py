"""The episode's four channels in one foxglove Context, and what a step becomes on them.

/hfpc/state: hfpc.State protobuf, every step. /tf: foxglove.FrameTransforms at
tf_rate_hz. /scene: foxglove.SceneUpdate at scene_rate_hz. /events: foxglove
Log (contact made or lost, runner warnings, the episode's end). log_time is
simulation time [ns];
/tf and /scene are emitted on a fixed grid of simulation time.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Final

import foxglove
from foxglove.channels import LogChannel
from foxglove.messages import FrameTransforms, Log, LogLevel, SceneUpdate

from hfpc.log.frames import TransformsEncoder, timestamp
from hfpc.log.scene import SceneEncoder
from hfpc.log.state_schema import SCHEMA_NAME, StateRow, encode_row, sample_row, state_file_descriptor_set
from hfpc.log.types import ArmGeometry, StepSample

STATE_TOPIC: Final = "/hfpc/state"
TF_TOPIC: Final = "/tf"
SCENE_TOPIC: Final = "/scene"
EVENTS_TOPIC: Final = "/events"
TOPICS: Final = (STATE_TOPIC, TF_TOPIC, SCENE_TOPIC, EVENTS_TOPIC)

LEVELS: Final = {"info": LogLevel.Info, "warning": LogLevel.Warning, "error": LogLevel.Error}
"""Event level names and their foxglove LogLevel."""


class EpisodeChannels:
    """The channels of one episode, bound to ``context``; rates in simulation time [Hz]."""

    def __init__(
        self, context: foxglove.Context, geometry: ArmGeometry, tf_rate_hz: float, scene_rate_hz: float
    ) -> None:
        schema = foxglove.Schema(name=SCHEMA_NAME, encoding="protobuf", data=state_file_descriptor_set())
        self._state = foxglove.Channel(
            STATE_TOPIC, schema=schema, message_encoding="protobuf", context=context
        )
        # /tf and /scene carry the SDK's schemas, but the messages are encoded here
        # (TransformsEncoder, SceneEncoder: the same messages, less than half the cost)
        self._tf = foxglove.Channel(
            TF_TOPIC, schema=FrameTransforms.get_schema(), message_encoding="protobuf", context=context
        )
        self._scene = foxglove.Channel(
            SCENE_TOPIC, schema=SceneUpdate.get_schema(), message_encoding="protobuf", context=context
        )
        self._events = LogChannel(EVENTS_TOPIC, context=context)
        self._scene_bytes = SceneEncoder(geometry).encode
        self._tf_bytes = TransformsEncoder(geometry.lengths).encode
        self._tf_period = max(1, round(1e9 / tf_rate_hz))
        self._scene_period = max(1, round(1e9 / scene_rate_hz))
        self._next_tf = 0
        self._next_scene = 0
        self._contact = False
        self._wall_moves: list[tuple[int, float]] = []  # (from t_ns, offset [m]), in time order
        self._wall_offset = 0.0
        self.t_ns = 0
        """log_time of the last step written [ns]."""

    def write_steps(self, samples: Iterable[StepSample]) -> None:
        """Write each sample's state, the /tf and /scene due, and contact transitions: each
        sample as its StateRow (checked one by one, so the samples before a bad one are
        written, then ConfigError names its field)."""
        self.write_rows(sample_row(s) for s in samples)

    def write_rows(self, rows: Iterable[StateRow]) -> None:
        """Write each row's state, the /tf and /scene due, and contact transitions."""
        # the raw channel: Channel.log only dispatches on the message type (JSON or bytes),
        # and these are always bytes (~0.2 us a message)
        log_state = self._state.base.log
        log_tf, log_scene = self._tf.base.log, self._scene.base.log
        tf_period, scene_period = self._tf_period, self._scene_period
        next_tf, next_scene, was_contact = self._next_tf, self._next_scene, self._contact
        t_ns = self.t_ns
        try:
            for row in rows:
                t = row[0]
                t_ns = round(t * 1e9)
                log_state(encode_row(row), t_ns)
                if row[18] != was_contact:
                    was_contact = self._contact = bool(row[18])
                    word = "made" if was_contact else "lost"
                    self.event(t_ns, "info", f"contact {word} at t={t:.4f} s, F={row[9]:.4g} N")
                if t_ns >= next_tf:
                    next_tf = self._next_tf = (t_ns // tf_period + 1) * tf_period
                    log_tf(self._tf_bytes(t_ns, row[1], row[2]), t_ns)
                if t_ns >= next_scene:
                    next_scene = self._next_scene = (t_ns // scene_period + 1) * scene_period
                    wall = self._wall_at(t_ns)
                    scene = self._scene_bytes(t_ns, (row[5], row[6]), (row[7], row[8]), row[9], wall)
                    log_scene(scene, t_ns)
        finally:
            self.t_ns = t_ns  # log_time of the last state written

    def wall_moved(self, t_ns: int, offset: float) -> None:
        """/scene draws the wall ``offset`` [m] beyond its place from t_ns [ns] on."""
        self._wall_moves.append((t_ns, offset))

    def _wall_at(self, t_ns: int) -> float:
        """The wall offset [m] in force at t_ns (moves are applied in time order)."""
        moves = self._wall_moves
        while moves and moves[0][0] <= t_ns:
            self._wall_offset = moves.pop(0)[1]
        return self._wall_offset

    def event(self, t_ns: int, level: str, message: str) -> None:
        """One /events message at t_ns [ns]; level is a key of LEVELS."""
        msg = Log(timestamp=timestamp(t_ns), level=LEVELS[level], message=message, name="hfpc")
        self._events.log(msg, log_time=t_ns)
