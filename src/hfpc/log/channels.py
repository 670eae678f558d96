"""The episode's four channels in one foxglove Context, and what a batch of step rows becomes on them.

/hfpc/state: hfpc.State protobuf, every step, with the arm's n joint values per joint field
(n = the geometry's links). /tf: foxglove.FrameTransforms of the n links at
tf_rate_hz. /scene: foxglove.SceneUpdate at scene_rate_hz. /events: foxglove
Log (contact made or lost, runner warnings, the episode's end). log_time is
simulation time [ns];
/tf and /scene are emitted on a fixed grid of simulation time.
"""

from __future__ import annotations

from typing import Final

import foxglove
import numpy as np
from foxglove.channels import LogChannel
from foxglove.messages import FrameTransforms, Log, LogLevel, SceneUpdate, Timestamp

from hfpc.errors import HfpcError
from hfpc.log.scene import ArmGeometry, SceneEncoder
from hfpc.log.schema import SCHEMA_NAME, encode_rows, message_size, state_file_descriptor_set
from hfpc.log.tf import TransformsEncoder

STATE_TOPIC: Final = "/hfpc/state"
TF_TOPIC: Final = "/tf"
SCENE_TOPIC: Final = "/scene"
EVENTS_TOPIC: Final = "/events"
TOPICS: Final = (STATE_TOPIC, TF_TOPIC, SCENE_TOPIC, EVENTS_TOPIC)

LEVELS: Final = {"info": LogLevel.Info, "warning": LogLevel.Warning, "error": LogLevel.Error}
"""Event level names and their foxglove LogLevel."""


class EpisodeChannels:
    """The channels of one episode, bound to ``context``; rates in simulation time [Hz]. The
    arm's joints are the geometry's links."""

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
        self.n = len(geometry.lengths)
        """The arm's joints: the values of a joint field on /hfpc/state, the angles on /tf."""
        self._tf_period = max(1, round(1e9 / tf_rate_hz))
        self._scene_period = max(1, round(1e9 / scene_rate_hz))
        self._tf_cell = 0  # the first cell of the /tf grid not drawn yet
        self._scene_cell = 0
        self._contact = False
        self._wall_moves: list[tuple[int, float]] = []  # (from t_ns, offset [m]), in time order
        self._wall_offset = 0.0
        self.t_ns = 0
        """log_time of the last step written [ns]."""

    def write(self, rows: np.ndarray) -> None:
        """Write a batch of ROW rows in time order: /hfpc/state each, contact made or lost where
        the contact column changes (the first row against the previous batch's last), /tf and
        /scene at the rows where they are due, every message after the state of its row."""
        data = encode_rows(rows, self.n)
        k = len(rows)
        if not k:
            return
        t = rows["t"]
        bad = t[~(np.isfinite(t) & (t >= 0.0))]
        if bad.size:  # a log time is an unsigned number of ns
            raise HfpcError(f"the rows' times t must be finite and >= 0 [s], got {bad[0]}")
        t_ns = np.rint(t * 1e9).astype(np.int64)
        contact = rows["contact"] != 0
        changed = np.flatnonzero(contact != np.concatenate(([self._contact], contact[:-1])))
        tf, self._tf_cell = due(t_ns, self._tf_period, self._tf_cell)
        scene, self._scene_cell = due(t_ns, self._scene_period, self._scene_cell)
        marks = sorted([(j, 0) for j in changed.tolist()] + [(j, 1) for j in tf.tolist()]
                       + [(j, 2) for j in scene.tolist()])
        # the raw channel: Channel.log only dispatches on the message type, and these are bytes
        log_state, size, ns = self._state.base.log, message_size(self.n), t_ns.tolist()
        done = 0
        for j, kind in [*marks, (k - 1, -1)]:
            for i in range(done, j + 1):
                log_state(data[i * size : (i + 1) * size], ns[i])
            done = j + 1
            if kind >= 0:
                (self._contact_event, self._log_tf, self._log_scene)[kind](rows[j], ns[j])
        self._contact = bool(contact[-1])
        self.t_ns = ns[-1]

    def _contact_event(self, row: np.void, t_ns: int) -> None:
        """/events: contact made or lost at ``row``, logged at t_ns [ns]."""
        word = "made" if row["contact"] != 0 else "lost"
        self.event(t_ns, "info", f"contact {word} at t={row['t']:.4f} s, F={row['force']:.4g} N")

    def _log_tf(self, row: np.void, t_ns: int) -> None:
        """/tf of ``row``'s n joint angles, at t_ns [ns]."""
        self._tf.base.log(self._tf_bytes(t_ns, row["q"][: self.n].tolist()), t_ns)

    def _log_scene(self, row: np.void, t_ns: int) -> None:
        """/scene of ``row`` (tip, reference, force) and the wall in place at t_ns [ns]."""
        x1, x2 = row["x"].tolist()
        r1, r2 = row["x_des"].tolist()
        scene = self._scene_bytes(t_ns, (x1, x2), (r1, r2), float(row["force"]), self._wall_at(t_ns))
        self._scene.base.log(scene, t_ns)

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


def due(t_ns: np.ndarray, period: int, cell: int) -> tuple[np.ndarray, int]:
    """Where a message on a grid of ``period`` [ns] is due among times t_ns [ns], and the
    grid's next cell: at the first time in each cell t // period not reached before (from
    ``cell`` on), the cell after the latest one reached."""
    cells = t_ns // period
    before = np.maximum.accumulate(np.concatenate(([cell - 1], cells[:-1])))
    return np.flatnonzero(cells > before), max(cell, int(cells.max()) + 1)
