"""Reading a log back: column types and shapes (also of an empty log), strict reading against
recovery of a cut file, and logs hfpc did not write (unknown log levels, schemaless channels,
no summary)."""

from __future__ import annotations

import io
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Schema
from mcap.writer import IndexType, Writer

from helpers import GEOM, message_class, synthetic_rows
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
from hfpc.log.schema import (
    SCHEMA_NAME,
    STATE_MESSAGE_SIZE,
    decode_rows,
    encode_rows,
    state_file_descriptor_set,
)
from hfpc.log.writer import EpisodeLog
from hfpc.sim.record import FIELDS, Field
from oracle.state import V1_NAMES, V1_SIZE, encode_state_v1


def _log(path: Path, batches: int = 0, attachments: dict[str, bytes] | None = None) -> Path:
    log = EpisodeLog(path, GEOM, metadata={"run": {"who": "test"}}, attachments=attachments or {})
    log.event(0.0, "info", "first event")
    rows = synthetic_rows(500 * batches)
    for i in range(batches):
        log.write(rows[500 * i : 500 * (i + 1)])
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
    for f in FIELDS:
        want = (bool, (n,)) if f.wire == "?" else (np.float64, (n, f.width(2)) if f.repeated else (n,))
        assert (states[f.name].dtype, states[f.name].shape) == want, f.name
    rows = synthetic_rows(5000)
    assert states["contact"].tolist() == (rows["contact"] != 0).tolist()
    assert states["q"][:, 1].tolist() == rows["q"][:, 1].tolist()


def test_an_empty_log_gives_typed_empty_columns(tmp_path: Path) -> None:
    """A log with no state message still gives every column with its dtype and width, so
    code that indexes ``states["q"][:, 0]`` works on it (a joint field of two joints: with no
    message the log's joints are not known, and the paper's arm has two)."""
    states = read_states(_log(tmp_path / "empty.mcap"))
    assert states["log_time"].dtype == np.int64 and states["log_time"].shape == (0,)
    for f in FIELDS:
        want = (bool, (0,)) if f.wire == "?" else (np.float64, (0, f.width(2)) if f.repeated else (0,))
        assert (states[f.name].dtype, states[f.name].shape) == want, f.name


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
    rows = synthetic_rows(1000)
    log = EpisodeLog(tmp_path / "ep.mcap", GEOM, metadata={}, attachments={})
    log.write(rows[500:])
    log.write(rows[:500])
    states = read_states(log.close("completed", "test"))
    assert states["t"].tolist() == sorted(rows["t"])
    assert np.array_equal(states["q"], rows["q"][:, :2])
    assert states["log_time"].tolist() == sorted(states["log_time"])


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


STATE = message_class(SimpleNamespace(name=SCHEMA_NAME, data=state_file_descriptor_set()))
"""hfpc.State as a generic protobuf encoder builds it from the log's schema (proto3)."""


def _state_log(path: Path, messages: list[bytes], encoding: str = "protobuf") -> Path:
    """A closed MCAP with ``messages`` on /hfpc/state, message i at i ms, written by the mcap
    package's writer (so a message can have any layout)."""
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        protobuf = encoding == "protobuf"
        sid = w.register_schema(SCHEMA_NAME, encoding, state_file_descriptor_set()) if protobuf else 0
        channel = w.register_channel("/hfpc/state", encoding, sid)
        for i, data in enumerate(messages):
            w.add_message(channel, i * 1_000_000, data, i * 1_000_000)
        w.finish()
    return path


def _field_message(f: Field, value: np.ndarray) -> bytes:
    """The one-field hfpc.State of field ``f`` of the two-link arm by the generic encoder (a
    zero is left out)."""
    m = STATE()
    if f.repeated:
        getattr(m, f.name).extend(value[: f.width(2)].tolist())
    else:
        setattr(m, f.name, bool(value) if f.wire == "?" else float(value))
    return bytes(m.SerializeToString())


def _assert_states(states: dict[str, np.ndarray], rows: np.ndarray,
                   missing: frozenset[str] = frozenset()) -> None:
    """states are the rows of the two-link arm exactly; a field in ``missing`` is NaN (a bool
    false)."""
    for f in FIELDS:
        if f.name in missing:
            assert not states[f.name].any() if f.wire == "?" else np.isnan(states[f.name]).all(), f.name
        else:
            values = rows[f.name][:, :2] if f.per_joint else rows[f.name]
            want = values != 0 if f.wire == "?" else values
            assert np.array_equal(states[f.name], want), f.name


def test_a_log_of_the_20_field_layout_reads_with_nan_in_the_new_fields(tmp_path: Path) -> None:
    rows = synthetic_rows(60)
    old = [encode_state_v1(r) for r in rows]
    assert {len(m) for m in old} == {V1_SIZE} != {STATE_MESSAGE_SIZE}  # not the layout: protobuf decodes it
    states = read_states(_state_log(tmp_path / "old.mcap", old))
    _assert_states(states, rows, missing={f.name for f in FIELDS} - set(V1_NAMES))
    assert states["log_time"].tolist() == [i * 1_000_000 for i in range(60)]


def test_messages_of_another_layout_are_decoded_by_protobuf(tmp_path: Path) -> None:
    """Fields in reverse order (as long as the layout's messages, other tag bytes) and
    messages lacking fields, beside messages of the layout."""
    rows = synthetic_rows(31, seed=5)[1:]  # t > 0 and in contact: no field is 0 (left out) but singular
    rows["singular"][:10] = 1.0
    backwards = [b"".join(_field_message(f, r[f.name]) for f in reversed(FIELDS)) for r in rows[:10]]
    assert {len(m) for m in backwards} == {STATE_MESSAGE_SIZE}
    missing = frozenset({"q", "kappa", "h_hat", "lyapunov", "singular"})
    partial = [b"".join(_field_message(f, r[f.name]) for f in FIELDS if f.name not in missing)
               for r in rows[10:20]]  # fmt: skip
    ours = [bytes(m) for m in np.frombuffer(encode_rows(rows[20:]), f"V{STATE_MESSAGE_SIZE}")]
    states = read_states(_state_log(tmp_path / "foreign.mcap", backwards + partial + ours))
    _assert_states({k: v[:10] for k, v in states.items()}, rows[:10])
    _assert_states({k: v[10:20] for k, v in states.items()}, rows[10:20], missing)
    _assert_states({k: v[20:] for k, v in states.items()}, rows[20:])


def test_what_is_not_an_hfpc_state_is_refused(tmp_path: Path) -> None:
    with pytest.raises(HfpcError, match=r"^a /hfpc/state message is not an hfpc.State \("):
        decode_rows([b"\xff\xff\xff"])
    with pytest.raises(HfpcError, match="^hfpc.State field x must hold 2 values in every message$"):
        decode_rows([bytes(STATE(x=[1.0, 2.0, 3.0]).SerializeToString())])
    with pytest.raises(HfpcError, match=r"^hfpc.State field tau must hold one value per joint \(2 to 3, as "
                                        r"many as q\), got 2 and 3$"):
        decode_rows([bytes(STATE(q=[1.0, 2.0, 3.0], tau=[1.0, 2.0]).SerializeToString())])
    with pytest.raises(HfpcError, match=r"^hfpc.State field q must hold one value per joint"):
        decode_rows([bytes(STATE(q=[1.0, 2.0, 3.0, 4.0]).SerializeToString())])
    json_log = _state_log(tmp_path / "json.mcap", [b"{}"], encoding="json")
    with pytest.raises(HfpcError, match=r"/hfpc/state in '.*json.mcap' is not hfpc.State protobuf \(encoding "
                                        r"'json', schema None\)"):
        read_states(json_log)
