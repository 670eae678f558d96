"""The episode's four channels in one foxglove Context, and what a step becomes on them.

/hfpc/state: hfpc.State protobuf, every step. /tf: foxglove.FrameTransforms at
tf_rate_hz. /scene: foxglove.SceneUpdate at scene_rate_hz. /events: foxglove
Log (contact made or lost, runner warnings, the episode's end). log_time is
simulation time [ns];
/tf and /scene are emitted on a fixed grid of simulation time.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import TYPE_CHECKING, Final

import foxglove
from foxglove.channels import LogChannel
from foxglove.messages import FrameTransforms, Log, LogLevel, SceneUpdate, Timestamp

from hfpc.log.scene import ArmGeometry, SceneEncoder
from hfpc.log.schema import SCHEMA_NAME, encode_state, state_file_descriptor_set
from hfpc.log.tf import TransformsEncoder

if TYPE_CHECKING:
    from hfpc.sim.step import Step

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
        # /tf and /scene carry the SDK's schemas; the messages are encoded here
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

    def write(self, steps: Iterable[Step]) -> None:
        """Write each step's state, the /tf and /scene due, and contact transitions."""
        # the raw channel: Channel.log only dispatches on the message type, and these are bytes
        log_state = self._state.base.log
        log_tf, log_scene = self._tf.base.log, self._scene.base.log
        tf_period, scene_period = self._tf_period, self._scene_period
        next_tf, next_scene, was_contact = self._next_tf, self._next_scene, self._contact
        t_ns = self.t_ns
        try:
            for st in steps:
                t, q1, q2, _dq1, _dq2, x1, x2, force, _measured, contact, _tau1, _tau2, c, _u1, _u2 = st
                t_ns = round(t * 1e9)
                log_state(encode_state(st), t_ns)
                if contact != was_contact:
                    was_contact = self._contact = bool(contact)
                    word = "made" if was_contact else "lost"
                    self.event(t_ns, "info", f"contact {word} at t={t:.4f} s, F={force:.4g} N")
                if t_ns >= next_tf:
                    next_tf = self._next_tf = (t_ns // tf_period + 1) * tf_period
                    log_tf(self._tf_bytes(t_ns, q1, q2), t_ns)
                if t_ns >= next_scene:
                    next_scene = self._next_scene = (t_ns // scene_period + 1) * scene_period
                    wall = self._wall_at(t_ns)
                    scene = self._scene_bytes(t_ns, (x1, x2), (c.x_s1, c.x_s2), force, wall)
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
        sec, nsec = divmod(t_ns, 1_000_000_000)
        msg = Log(timestamp=Timestamp(sec=sec, nsec=nsec), level=LEVELS[level], message=message, name="hfpc")
        self._events.log(msg, log_time=t_ns)
