"""Episode logging to MCAP (viewable in Foxglove) and reading the logs back."""

from __future__ import annotations

from hfpc.log.reader import (
    LoggedEvent,
    iter_decoded,
    iter_records,
    read_attachments,
    read_events,
    read_metadata,
    read_states,
    topic_schemas,
)
from hfpc.log.types import ArmGeometry, StepSample
from hfpc.log.writer import (
    EVENTS_TOPIC,
    SCENE_TOPIC,
    STATE_TOPIC,
    TF_TOPIC,
    TOPICS,
    EpisodeLog,
    part_path,
)

__all__ = [
    "EVENTS_TOPIC",
    "SCENE_TOPIC",
    "STATE_TOPIC",
    "TF_TOPIC",
    "TOPICS",
    "ArmGeometry",
    "EpisodeLog",
    "LoggedEvent",
    "StepSample",
    "iter_decoded",
    "iter_records",
    "part_path",
    "read_attachments",
    "read_events",
    "read_metadata",
    "read_states",
    "topic_schemas",
]
