"""Episode logging to MCAP (viewable in Foxglove) and reading the logs back.

Names are imported lazily, so ``import hfpc.log.types`` does not pay for
foxglove, mcap and protobuf until a log is written or read.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from hfpc.log.channels import EVENTS_TOPIC, SCENE_TOPIC, STATE_TOPIC, TF_TOPIC, TOPICS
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
    from hfpc.log.writer import EpisodeLog, part_path

_WHERE = {
    **dict.fromkeys(("EVENTS_TOPIC", "SCENE_TOPIC", "STATE_TOPIC", "TF_TOPIC", "TOPICS"), "channels"),
    **dict.fromkeys(
        (
            "LoggedEvent",
            "iter_decoded",
            "iter_records",
            "read_attachments",
            "read_events",
            "read_metadata",
            "read_states",
            "topic_schemas",
        ),
        "reader",
    ),  # fmt: skip
    **dict.fromkeys(("ArmGeometry", "StepSample"), "types"),
    **dict.fromkeys(("EpisodeLog", "part_path"), "writer"),
}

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
assert sorted(__all__) == sorted(_WHERE)


def __getattr__(name: str) -> Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module 'hfpc.log' has no attribute {name!r}")
    return getattr(importlib.import_module(f"hfpc.log.{module}"), name)
