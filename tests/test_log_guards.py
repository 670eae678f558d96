"""The log never replaces a file it was not asked to: existing logs, stale .part files, and a
log path that appears while the episode runs."""

from __future__ import annotations

from pathlib import Path

import pytest

from helpers import GEOM, synthetic_rows
from hfpc.errors import ConfigError, HfpcError
from hfpc.log.writer import EpisodeLog, part_path


def _open(path: Path, overwrite: bool = False) -> EpisodeLog:
    return EpisodeLog(path, GEOM, metadata={}, attachments={}, overwrite=overwrite)


def test_path_that_appears_during_the_episode_is_kept(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    log = _open(path)
    log.write(synthetic_rows(20))
    path.write_bytes(b"someone else's file")
    with pytest.raises(HfpcError, match="appeared during the episode; the log stays at"):
        log.close("completed", "test")
    assert path.read_bytes() == b"someone else's file"
    assert part_path(path).stat().st_size > 1000  # the episode's log, closed, beside it


def test_existing_log_and_stale_part_are_refused_unless_overwrite(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    path.write_bytes(b"old log")
    with pytest.raises(ConfigError, match="must not exist unless overwrite"):
        _open(path)
    assert path.read_bytes() == b"old log"
    path.unlink()
    part_path(path).write_bytes(b"stale")
    with pytest.raises(ConfigError, match="must not exist unless overwrite"):
        _open(path)
    assert part_path(path).read_bytes() == b"stale"
    log = _open(path, overwrite=True)
    log.write(synthetic_rows(5))
    assert log.close("completed", "test") == path and not part_path(path).exists()


def test_overwrite_replaces_a_path_that_appeared(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    log = _open(path, overwrite=True)
    log.write(synthetic_rows(5))
    path.write_bytes(b"in the way")
    assert log.close("completed", "test") == path
    assert path.read_bytes()[:8] == b"\x89MCAP0\r\n"


def test_end_levels_and_one_line_reasons() -> None:
    from hfpc.log.writer import end_level, one_line

    assert [end_level(s) for s in ("completed", "ok", "interrupted", "diverged", "error", "odd")] == [
        "info", "info", "warning", "error", "error", "warning"]
    assert one_line(ValueError("first\nsecond")) == "ValueError: first"
    assert one_line(KeyError()) == "KeyError"


def test_events_and_topics_read_back(tmp_path: Path) -> None:
    from hfpc.log.reader import read_events, topic_schemas

    path = tmp_path / "ep.mcap"
    log = _open(path)
    log.write(synthetic_rows(200))
    log.event(0.05, "warning", "a warning")
    assert log.close("diverged", "why") == path
    events = read_events(path)
    assert [(e.level, e.message) for e in events if "warning" == e.level] == [("warning", "a warning")]
    assert events[-1].level == "error" and events[-1].message == "episode end: status=diverged: why"
    assert topic_schemas(path) == {"/hfpc/state": "hfpc.State", "/tf": "foxglove.FrameTransforms",
                                   "/scene": "foxglove.SceneUpdate", "/events": "foxglove.Log"}
