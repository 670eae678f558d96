"""Reading a log back: column types and shapes (also of an empty log), strict reading against
recovery of a cut file, and logs hfpc did not write (unknown log levels, schemaless channels,
no summary)."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Schema
from mcap.writer import IndexType, Writer

from helpers import GEOM, synthetic_steps
from hfpc.errors import HfpcError
from hfpc.log import reader
from hfpc.log.reader import (
    iter_decoded,
    iter_records,
    read_attachments,
    read_events,
    read_metadata,
    read_states,
    topic_schemas,
)
from hfpc.log.schema import STATE_FIELDS
from hfpc.log.writer import EpisodeLog


def _log(path: Path, batches: int = 0, attachments: dict[str, bytes] | None = None) -> Path:
    log = EpisodeLog(path, GEOM, metadata={"run": {"who": "test"}}, attachments=attachments or {})
    log.event(0.0, "info", "first event")
    steps = synthetic_steps(500 * batches)
    for i in range(batches):
        log.write(steps[500 * i : 500 * (i + 1)])
    return log.close("completed", "test")


@pytest.fixture(scope="module")
def full(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A closed log of 5,000 steps in several chunks, with one attachment."""
    return _log(tmp_path_factory.mktemp("full") / "ep.mcap", batches=10, attachments={"note.txt": b"hello"})


@pytest.fixture(scope="module")
def cut(full: Path) -> Path:
    """The first two thirds of ``full``: what a killed run can leave (no summary, no footer)."""
    data = full.read_bytes()
    path = full.with_name("cut.mcap")
    path.write_bytes(data[: len(data) * 2 // 3])
    return path


def test_columns_have_their_types_and_shapes(full: Path) -> None:
    states = read_states(full)
    n = len(states["t"])
    assert n == 5000
    assert states["log_time"].dtype == np.int64 and states["log_time"].shape == (n,)
    for name, kind, _unit, _meaning in STATE_FIELDS:
        want = {"?": (bool, (n,)), "2d": (np.float64, (n, 2)), "d": (np.float64, (n,))}[kind]
        assert (states[name].dtype, states[name].shape) == want, name
    steps = synthetic_steps(5000)
    assert states["contact"].tolist() == [s.contact for s in steps]
    assert states["q"][:, 1].tolist() == [s.q2 for s in steps]


def test_an_empty_log_gives_typed_empty_columns(tmp_path: Path) -> None:
    """A log with no state message still gives every column with its dtype and width, so
    code that indexes ``states["q"][:, 0]`` works on it."""
    states = read_states(_log(tmp_path / "empty.mcap"))
    assert states["log_time"].dtype == np.int64 and states["log_time"].shape == (0,)
    for name, kind, _unit, _meaning in STATE_FIELDS:
        want = {"?": (bool, (0,)), "2d": (np.float64, (0, 2)), "d": (np.float64, (0,))}[kind]
        assert (states[name].dtype, states[name].shape) == want, name


def test_a_cut_log_is_refused_unless_recovering(full: Path, cut: Path) -> None:
    # the mcap reader's own error (no summary to read the index from)
    with pytest.raises(reader._UNFINISHED):
        read_states(cut)
    with pytest.raises(reader._UNFINISHED):
        read_events(cut)
    with pytest.raises(HfpcError, match=r"cut.mcap' is not a complete MCAP file: EndOfFile"):
        read_metadata(cut)
    with pytest.raises(HfpcError, match=r"cut.mcap' is not a complete MCAP file: EndOfFile"):
        read_attachments(cut)


def test_recovery_reads_a_prefix_of_whole_chunks(full: Path, cut: Path) -> None:
    whole, part = read_states(full), read_states(cut, recover=True)
    n = len(part["t"])
    assert 0 < n < len(whole["t"])
    for name in ("t", "q", "force", "contact", "log_time"):
        assert np.array_equal(part[name], whole[name][:n]), name
    events = read_events(cut, recover=True)
    assert 0 < len(events) < len(read_events(full))
    assert events == read_events(full)[: len(events)]
    assert events[0].message == "first event"
    assert read_metadata(cut, recover=True)["run"] == {"who": "test"}
    assert read_attachments(cut, recover=True) == {"note.txt": b"hello"}
    assert read_attachments(full) == {"note.txt": b"hello"}


def _foreign_log(path: Path, level: int) -> Path:
    """An MCAP that another tool wrote: a foxglove.Log message with ``level`` on /events
    (the schema copied from an hfpc log) and a schemaless JSON channel."""
    schema = next(r for r in iter_records(_log(path.with_name(f"hfpc-{path.name}")))
                  if isinstance(r, Schema) and r.name == "foxglove.Log")
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(schema.name, schema.encoding, schema.data)
        events = w.register_channel("/events", "protobuf", sid)
        raw = w.register_channel("/raw", "json", 0)
        # foxglove.Log: field 2 level (varint), field 3 message (string)
        w.add_message(events, 1_500_000_000, bytes([0x10, level, 0x1A, 2]) + b"hi", 1_500_000_000)
        w.add_message(raw, 1, b"{}", 1)
        w.finish()
    return path


def test_levels_outside_the_known_ones_read_as_their_number(tmp_path: Path) -> None:
    events = read_events(_foreign_log(tmp_path / "foreign.mcap", level=9))
    assert [(e.t, e.level, e.message) for e in events] == [(1.5, "9", "hi")]
    assert [e.level for e in read_events(_foreign_log(tmp_path / "warn.mcap", level=3))] == ["warning"]


def test_topic_schemas_of_a_schemaless_channel_and_of_a_file_without_summary(tmp_path: Path) -> None:
    assert topic_schemas(_foreign_log(tmp_path / "foreign.mcap", level=2)) == {
        "/events": "foxglove.Log", "/raw": ""}
    bare = tmp_path / "bare.mcap"
    with open(bare, "wb") as f:
        w = Writer(f, index_types=IndexType.NONE, repeat_channels=False, repeat_schemas=False,
                   use_statistics=False, use_summary_offsets=False)
        w.start()
        w.add_message(w.register_channel("/raw", "json", 0), 1, b"{}", 1)
        w.finish()
    assert make_reader(io.BytesIO(bare.read_bytes())).get_summary() is None
    with pytest.raises(HfpcError, match=r"bare.mcap' has no summary section \(was it closed\?\)$"):
        topic_schemas(bare)


def test_bytes_appended_after_opening_are_not_read(tmp_path: Path) -> None:
    """A live .part grows while it is read; the reader stops at the size it had at open."""
    path = tmp_path / "growing"
    path.write_bytes(b"0123456789")
    with open(path, "rb") as f:
        on_disk = reader._OnDisk(f)
        assert on_disk.read(6) == b"012345"
        with open(path, "ab") as g:
            g.write(b"abcdefghij")
        with pytest.raises(reader.EndOfFile):
            on_disk.read(6)
        assert on_disk.read(4) == b"6789"


def test_a_closed_log_reads_in_log_time_order(tmp_path: Path) -> None:
    """Steps written out of order (the second half first) come back sorted by time."""
    steps = synthetic_steps(1000)
    log = EpisodeLog(tmp_path / "ep.mcap", GEOM, metadata={}, attachments={})
    log.write(steps[500:])
    log.write(steps[:500])
    t = read_states(log.close("completed", "test"))["t"]
    assert t.tolist() == sorted(s.t for s in steps)


def test_a_bad_chunk_crc_is_refused_when_reading_strictly(full: Path, tmp_path: Path) -> None:
    """The first chunk's stored CRC of its uncompressed records is changed: its data still
    decompresses, so only the CRC check can notice."""
    with open(full, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    data = bytearray(full.read_bytes())
    start = summary.chunk_indexes[0].chunk_start_offset
    crc_at = start + 1 + 8 + 8 + 8 + 8  # opcode, length, start and end time, uncompressed size
    assert data[start] == 0x06 and int.from_bytes(data[crc_at : crc_at + 4], "little") != 0
    data[crc_at] ^= 0xFF
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(reader.CRCValidationError):
        read_states(bad)
    with pytest.raises(HfpcError, match="is not a complete MCAP file: CRCValidationError"):
        read_metadata(bad)


def test_iter_decoded_is_strict_by_default_and_names_an_undecodable_topic(cut: Path, tmp_path: Path) -> None:
    with pytest.raises(reader._UNFINISHED):
        list(iter_decoded(cut))
    assert len(list(iter_decoded(cut, ["/events"], recover=True))) > 0
    foreign = _foreign_log(tmp_path / "foreign.mcap", level=2)
    with pytest.raises(HfpcError, match=r"^no decoder for topic /raw \(json\) in '.*foreign.mcap'$"):
        list(iter_decoded(foreign, recover=True))
