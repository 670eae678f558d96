"""EpisodeLog and its FileSink in process: what the log records about itself and its end,
where the file ends up on each path (closed, abandoned, failed write), and the one-line
errors a caller gets for bad arguments or a failing disk."""

from __future__ import annotations

import errno
import os
import re
from collections.abc import Callable
from pathlib import Path

import foxglove
import pytest
from mcap.records import Attachment

from helpers import GEOM, enospc, require, synthetic_rows
from hfpc.errors import ConfigError, HfpcError, StorageError
from hfpc.log.lock import NameLock, lock_path
from hfpc.log.reader import iter_records, read_events, read_metadata, read_states, topic_schemas
from hfpc.log.scene import FORCE_ARROW_SCALE
from hfpc.log.writer import (
    EpisodeLog,
    FileSink,
    check_attachments,
    check_metadata,
    end_level,
    one_line,
    part_path,
    utf8,
)

FULL = "No space left on device (errno 28)"
"""What FileSink.failure() and the StorageError say for ENOSPC."""


def _log(path: Path, **kw: object) -> EpisodeLog:
    return EpisodeLog(path, GEOM, metadata={}, attachments={}, **kw)  # type: ignore[arg-type]


def _open_fds() -> int:
    return len(os.listdir("/dev/fd"))


def _fail_pwrite(monkeypatch: pytest.MonkeyPatch, after: int = 0) -> None:
    """Every pwrite that would write a byte at or beyond ``after`` fails with ENOSPC."""
    real = os.pwrite

    def pwrite(fd: int, data: bytes, offset: int) -> int:
        if offset + len(data) > after:
            raise enospc()
        return real(fd, data, offset)

    monkeypatch.setattr(os, "pwrite", pwrite)


def _name_is_free(path: Path) -> bool:
    lock = NameLock(path).acquire()
    lock.release()
    return not lock_path(path).exists()


# --- the small functions ------------------------------------------------------------------


def test_utf8_escapes_lone_surrogates_and_keeps_valid_text() -> None:
    assert utf8("run-\udcff.mcap") == "run-\\udcff.mcap"
    assert utf8("Kraft 20 N ✓ µ") == "Kraft 20 N ✓ µ"


def test_one_line_is_type_and_first_line() -> None:
    assert one_line(ValueError("  first line\nsecond line")) == "ValueError: first line"
    assert one_line(KeyError()) == "KeyError"
    assert one_line(RuntimeError(" \n ")) == "RuntimeError"


def test_end_level_of_each_status() -> None:
    statuses = ("completed", "ok", "interrupted", "diverged", "error", "unknown", "odd")
    levels = {s: end_level(s) for s in statuses}
    assert levels == {"completed": "info", "ok": "info", "interrupted": "warning", "diverged": "error",
                      "error": "error", "unknown": "warning", "odd": "warning"}


def test_metadata_validation_messages() -> None:
    reserved = ("log", "result")
    check_metadata({"run": {"seed": "1"}}, reserved)
    cases: list[tuple[object, str]] = [
        ({"log": {}}, "metadata names must be str other than ('log', 'result'), got 'log'"),
        ({3: {}}, "metadata names must be str other than ('log', 'result'), got 3"),
        ({"run": ["seed", "1"]}, "metadata['run'] must be a dict of str to str, got list"),
        ({"run": {"seed": 1}}, "metadata['run'] must map str to str, got 'seed': int"),
        ({"run": {2: "x"}}, "metadata['run'] must map str to str, got 2: str"),
    ]
    for metadata, message in cases:
        with pytest.raises(ConfigError) as err:
            check_metadata(metadata, reserved)  # type: ignore[arg-type]
        assert str(err.value) == message


def test_attachment_validation_messages() -> None:
    check_attachments({"a.txt": b"", "b": bytearray(b"x"), "c": memoryview(b"y")})
    cases: list[tuple[object, str]] = [
        ({"": b"x"}, "attachment names must be non-empty str, got ''"),
        ({None: b"x"}, "attachment names must be non-empty str, got None"),
        ({"a.txt": "text"}, "attachments['a.txt'] must be bytes, got str"),
    ]
    for attachments, message in cases:
        with pytest.raises(ConfigError) as err:
            check_attachments(attachments)  # type: ignore[arg-type]
        assert str(err.value) == message


# --- FileSink -----------------------------------------------------------------------------


@pytest.fixture
def sink_path(tmp_path: Path) -> Path:
    return tmp_path / "ep.mcap.part"


def test_fresh_sink_is_empty(sink_path: Path) -> None:
    sink = FileSink(sink_path, overwrite=False)
    assert (sink.tell(), sink.seek(0, os.SEEK_END), sink.written, sink.failure()) == (0, 0, 0, "")
    sink.close()
    assert sink_path.read_bytes() == b""


def test_sink_completes_short_writes(sink_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = os.pwrite
    calls = []

    def pwrite(fd: int, data: bytes, offset: int) -> int:
        calls.append(offset)
        if len(calls) > 100:  # a sink that never completes a write: fail instead of hanging
            raise OSError(errno.EIO, "too many short writes")
        return real(fd, bytes(data[:3]), offset)

    monkeypatch.setattr(os, "pwrite", pwrite)
    sink = FileSink(sink_path, overwrite=False)
    sink.write(b"0123456789")
    sink.seek(4)
    sink.write(b"abcde")
    monkeypatch.undo()
    sink.close()
    assert sink.error is None
    assert sink_path.read_bytes() == b"0123abcde9"
    assert sink.written == 10


def test_sink_writes_seeks_back_and_patches_like_a_file(sink_path: Path) -> None:
    """The MCAP writer goes back to fill a chunk's header in after its data."""
    sink = FileSink(sink_path, overwrite=False)
    assert sink.write(b"abcdef") == 6
    assert sink.write(bytearray(b"gh")) == 2
    assert sink.seek(2) == 2
    assert sink.write(memoryview(b"XY")) == 2
    assert sink.tell() == 4
    assert sink.seek(-1, os.SEEK_CUR) == 3
    assert sink.seek(0, os.SEEK_END) == 8
    sink.flush()
    assert sink.written == 8
    sink.close()
    assert sink_path.read_bytes() == b"abXYefgh"
    assert sink.error is None


def test_sink_keeps_the_first_failure_and_writes_nothing_after_it(
    sink_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A full disk in the middle of a write: the bytes that made it stay, counted; later
    writes (even once space is free again) and a later close error change nothing."""
    real = os.pwrite

    def pwrite(fd: int, data: bytes, offset: int) -> int:
        if offset >= 10:
            raise enospc()
        return real(fd, bytes(data[:4]), offset)  # 4 bytes of the failing write get out

    sink = FileSink(sink_path, overwrite=False)
    sink.write(b"header")
    monkeypatch.setattr(os, "pwrite", pwrite)
    assert sink.write(b"0123456789") == 10
    monkeypatch.undo()
    assert sink.error is not None and sink.error.errno == errno.ENOSPC
    assert sink.failure() == FULL
    assert sink.written == 10
    assert sink.write(b"more") == 4  # the writer is told all went well ...
    assert sink.tell() == 20 and sink.seek(0, os.SEEK_END) == 20
    assert sink.written == 10  # ... but nothing more reached the disk
    sink.close()
    assert sink_path.read_bytes() == b"header0123"
    assert sink.failure() == FULL


def test_failure_without_strerror_names_the_exception_type(
    sink_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def pwrite(fd: int, data: bytes, offset: int) -> int:
        raise OSError()

    monkeypatch.setattr(os, "pwrite", pwrite)
    sink = FileSink(sink_path, overwrite=False)
    sink.write(b"x")
    sink.close()
    assert sink.failure() == "OSError"  # no errno to name


def _failing_close_of(path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """os.close of the file at ``path`` closes it, then reports EIO (NFS, a quota at close)."""
    real = os.close

    def close(fd: int) -> None:
        ours = path.exists() and os.fstat(fd).st_ino == path.stat().st_ino
        real(fd)
        if ours:
            raise OSError(errno.EIO, os.strerror(errno.EIO))

    monkeypatch.setattr(os, "close", close)


def test_sink_close_releases_the_descriptor_once(sink_path: Path) -> None:
    fds = _open_fds()
    sink = FileSink(sink_path, overwrite=False)
    assert _open_fds() == fds + 1
    sink.close()
    assert _open_fds() == fds
    sink.close()
    assert sink.write(b"late") == 4
    assert sink_path.read_bytes() == b"" and sink.error is None


def test_sink_close_error_is_kept(sink_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    sink = FileSink(sink_path, overwrite=False)
    sink.write(b"data")
    _failing_close_of(sink_path, monkeypatch)
    sink.close()
    monkeypatch.undo()
    assert sink.failure() == "Input/output error (errno 5)"


def test_sink_close_error_does_not_hide_an_earlier_write_error(
    sink_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    sink = FileSink(sink_path, overwrite=False)
    _fail_pwrite(monkeypatch)
    sink.write(b"data")
    _failing_close_of(sink_path, monkeypatch)
    sink.close()
    monkeypatch.undo()
    assert sink.failure() == FULL


def test_sink_refuses_an_existing_file_unless_overwrite(sink_path: Path) -> None:
    sink_path.write_bytes(b"an older log, longer than the new one")
    with pytest.raises(ConfigError) as err:
        FileSink(sink_path, overwrite=False)
    assert str(err.value) == f"path must not exist unless overwrite=True, got existing '{sink_path}'"
    assert sink_path.read_bytes() == b"an older log, longer than the new one"
    sink = FileSink(sink_path, overwrite=True)
    sink.write(b"new")
    sink.close()
    assert sink_path.read_bytes() == b"new"


def test_sink_file_mode_and_descriptor_not_inherited(sink_path: Path) -> None:
    old = os.umask(0o022)
    try:
        sink = FileSink(sink_path, overwrite=False)
    finally:
        os.umask(old)
    assert (sink_path.stat().st_mode & 0o777) == 0o644
    assert sink.fd is not None and not os.get_inheritable(sink.fd)
    sink.close()


def test_sink_in_a_missing_folder_is_a_storage_error(tmp_path: Path) -> None:
    path = tmp_path / "gone" / "ep.mcap.part"
    with pytest.raises(StorageError) as err:
        FileSink(path, overwrite=True)
    assert str(err.value) == f"cannot create the log '{path}': No such file or directory"


# --- EpisodeLog: arguments ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"tf_rate_hz": 0}, "tf_rate_hz must be a finite number > 0 [Hz], got 0"),
        ({"scene_rate_hz": -2.5}, "scene_rate_hz must be a finite number > 0 [Hz], got -2.5"),
    ],
)
def test_bad_rates_are_refused_before_anything_is_made(
    tmp_path: Path, kw: dict[str, object], message: str
) -> None:
    with pytest.raises(ConfigError) as err:
        _log(tmp_path / "ep.mcap", **kw)
    assert str(err.value) == message
    assert list(tmp_path.iterdir()) == []


def test_missing_folder_is_refused_and_not_created(tmp_path: Path) -> None:
    path = tmp_path / "not" / "there" / "ep.mcap"
    with pytest.raises(ConfigError) as err:
        _log(path)
    assert str(err.value) == f"path must be in an existing folder, got '{path}'"
    assert list(tmp_path.iterdir()) == []


def test_bad_metadata_and_attachments_are_refused_before_anything_is_made(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"metadata\['run'\] must map str to str"):
        EpisodeLog(tmp_path / "ep.mcap", GEOM, metadata={"run": {"seed": 1}}, attachments={})  # type: ignore[dict-item]
    with pytest.raises(ConfigError, match="attachment names must be non-empty str"):
        EpisodeLog(tmp_path / "ep.mcap", GEOM, metadata={}, attachments={"": b""})
    assert list(tmp_path.iterdir()) == []


# --- EpisodeLog: what the file records ----------------------------------------------------


def test_log_settings_record(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    _log(path, tf_rate_hz=25, scene_rate_hz=12.5).close("completed", "done")
    assert read_metadata(path)["log"] == {
        "state_schema": "hfpc.State", "tf_rate_hz": "25.0", "scene_rate_hz": "12.5",
        "force_arrow_scale_m_per_N": repr(FORCE_ARROW_SCALE), "chunk_size_bytes": "131072", "zstd_level": "1",
    }  # fmt: skip


def test_default_rates_are_50_hz(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    _log(path).close("completed", "done")
    settings = read_metadata(path)["log"]
    assert (settings["tf_rate_hz"], settings["scene_rate_hz"]) == ("50.0", "50.0")


def test_result_record_and_end_event(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    log = _log(path)
    steps = synthetic_rows(250)
    log.write(steps[:100])
    log.write(steps[100:])
    assert log.close("completed", "reached the end") == path
    assert read_metadata(path)["result"] == {
        "status": "completed", "reason": "reached the end", "steps": "250", "t_end_s": "0.249"}
    end = read_events(path)[-1]
    assert (end.t, end.level) == (0.249, "info")
    assert end.message == "episode end: status=completed: reached the end"
    assert len(read_states(path)["t"]) == 250


def test_status_and_reason_are_put_on_one_line(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    _log(path).close("  timed \t out\n", " stopped\n  by   the user ")
    assert read_metadata(path)["result"] == {
        "status": "timed out", "reason": "stopped by the user", "steps": "0", "t_end_s": "0.0"}
    end = read_events(path)[-1]
    assert (end.t, end.level) == (0.0, "warning")
    assert end.message == "episode end: status=timed out: stopped by the user"


def test_blank_status_becomes_unknown(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    _log(path).close(" \n ", "")
    assert read_metadata(path)["result"]["status"] == "unknown"
    assert read_events(path)[-1].message == "episode end: status=unknown: "


def test_undecodable_text_is_escaped_not_refused(tmp_path: Path) -> None:
    """Lone surrogates come from undecodable bytes of argv or file names."""
    path = tmp_path / "ep.mcap"
    log = EpisodeLog(path, GEOM, metadata={"run\udcff": {"arg\udcfe": "v\udcfd"}}, attachments={})
    log.event(0.0, "info", "file \udce9")
    log.close("stopped\udcc0", "by \udcc1")
    meta = read_metadata(path)
    assert meta["run\\udcff"] == {"arg\\udcfe": "v\\udcfd"}
    assert (meta["result"]["status"], meta["result"]["reason"]) == ("stopped\\udcc0", "by \\udcc1")
    assert [e.message for e in read_events(path)] == [
        "file \\udce9", "episode end: status=stopped\\udcc0: by \\udcc1"]


def test_an_undecodable_attachment_name_is_escaped_too(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    EpisodeLog(path, GEOM, metadata={}, attachments={"log\udcff.txt": b"x"}).close("completed", "done")
    assert [r.name for r in iter_records(path) if isinstance(r, Attachment)] == ["log\\udcff.txt"]


def test_close_again_after_the_path_appeared_returns_the_part(tmp_path: Path) -> None:
    """The HfpcError says the log stays at the .part; a second close must not point at the
    file that appeared instead."""
    path = tmp_path / "ep.mcap"
    log = _log(path)
    log.write(synthetic_rows(10))
    path.write_bytes(b"someone else's")
    with pytest.raises(HfpcError, match="appeared during the episode"):
        log.close("completed", "done")
    assert log.close("completed", "again") == part_path(path)
    assert read_states(part_path(path))["t"].size == 10


def test_attachments_media_types_times_and_bytes(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    attachments = {"config.json": b"{}", "plot.png": bytearray(b"\x89PNG"),
                   "blob.hfpcraw": memoryview(b"\0\1")}
    EpisodeLog(path, GEOM, metadata={}, attachments=attachments).close("completed", "done")  # type: ignore[arg-type]
    found = {r.name: (r.media_type, r.log_time, r.create_time, bytes(r.data))
             for r in iter_records(path) if isinstance(r, Attachment)}
    assert found == {"config.json": ("application/json", 0, 0, b"{}"),
                     "plot.png": ("image/png", 0, 0, b"\x89PNG"),
                     "blob.hfpcraw": ("application/octet-stream", 0, 0, b"\0\1")}


def test_with_block_without_close_ends_as_unknown(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    with _log(path) as log:
        log.write(synthetic_rows(10))
    assert log.closed is True and path.exists() and not part_path(path).exists()
    reason = "the with block ended without close(status, reason)"
    assert read_metadata(path)["result"] == {"status": "unknown", "reason": reason, "steps": "10",
                                             "t_end_s": "0.009"}
    end = read_events(path)[-1]
    assert (end.level, end.message) == ("warning", f"episode end: status=unknown: {reason}")


def test_exception_in_with_block_ends_as_error_with_its_first_line(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    with pytest.raises(RuntimeError, match="controller blew up"), _log(path) as log:
        log.write(synthetic_rows(5))
        raise RuntimeError("controller blew up\ntraceback details")
    result = read_metadata(path)["result"]
    assert (result["status"], result["reason"]) == ("error", "RuntimeError: controller blew up")
    assert read_events(path)[-1].level == "error"
    assert _name_is_free(path)


def test_with_block_after_close_keeps_the_first_end(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    with _log(path) as log:
        log.close("diverged", "state became NaN")
    assert read_metadata(path)["result"]["status"] == "diverged"
    assert [e.message for e in read_events(path)] == ["episode end: status=diverged: state became NaN"]


def test_closed_reports_the_state_and_close_is_repeatable(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    log = _log(path)
    assert log.closed is False
    assert log.close("completed", "done") == path
    assert log.closed is True
    assert log.close("error", "again") == path
    assert read_metadata(path)["result"]["status"] == "completed"
    assert log.bytes_written == path.stat().st_size and log.write_failed == ""
    assert not part_path(path).exists() and _name_is_free(path)


def test_log_is_written_as_part_until_closed(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    log = _log(path)
    log.write(synthetic_rows(20))
    assert sorted(p.name for p in tmp_path.iterdir()) == [".ep.mcap.lock", "ep.mcap.part"]
    log.close("completed", "done")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ep.mcap"]


def test_episodes_open_at_once_do_not_mix(tmp_path: Path) -> None:
    a, b = _log(tmp_path / "a.mcap"), _log(tmp_path / "b.mcap")
    a.write(synthetic_rows(30))
    b.write(synthetic_rows(7))
    a.event(0.01, "warning", "only in a")
    b.close("completed", "b")
    a.close("completed", "a")
    assert len(read_states(tmp_path / "a.mcap")["t"]) == 30
    assert len(read_states(tmp_path / "b.mcap")["t"]) == 7
    assert "only in a" in [e.message for e in read_events(tmp_path / "a.mcap")]
    assert "only in a" not in [e.message for e in read_events(tmp_path / "b.mcap")]


def test_callers_context_channels_are_recorded(tmp_path: Path) -> None:
    path = tmp_path / "ep.mcap"
    ctx = foxglove.Context()
    camera = foxglove.Channel("/camera/side", message_encoding="json", context=ctx)
    log = _log(path, context=ctx)
    log.write(synthetic_rows(5))
    camera.log({"frame": 1}, log_time=2_000_000)
    log.close("completed", "done")
    assert set(topic_schemas(path)) == {"/hfpc/state", "/tf", "/scene", "/events", "/camera/side"}


def test_log_starts_no_threads(tmp_path: Path) -> None:
    """Chunks are compressed in the thread that writes them: a sweep already runs one
    episode per core, and zstd workers per episode would oversubscribe the cores."""
    require(None if os.path.isdir("/proc/self/task") else "counts OS threads in Linux's /proc")
    before = set(os.listdir("/proc/self/task"))
    log = _log(tmp_path / "ep.mcap")
    log.write(synthetic_rows(1500))  # more than one 128 KiB chunk
    during = set(os.listdir("/proc/self/task"))
    log.close("completed", "done")
    assert during - before == set()


# --- EpisodeLog: failures -----------------------------------------------------------------


def test_full_disk_at_the_header_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    path = tmp_path / "ep.mcap"
    _fail_pwrite(monkeypatch)
    fds = _open_fds()
    with pytest.raises(StorageError) as err:
        _log(path)
    monkeypatch.undo()
    assert str(err.value) == f"writing the log '{part_path(path)}' failed: {FULL}"
    assert list(tmp_path.iterdir()) == []
    assert _open_fds() == fds
    assert _name_is_free(path)


def test_failed_open_detaches_from_the_callers_context(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Nothing logged on the caller's context after the failure goes into the abandoned log."""
    ctx = foxglove.Context()
    _fail_pwrite(monkeypatch)
    with pytest.raises(StorageError) as err:
        _log(tmp_path / "ep.mcap", context=ctx)
    monkeypatch.undo()
    assert FULL in str(err.value)  # the exception (and the traceback it holds) is still alive here
    assert not foxglove.Channel("/after", message_encoding="json", context=ctx).has_sinks()


def test_sdk_refusing_to_open_leaves_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The original error surfaces even if the .part has already gone (removed by hand)."""
    path = tmp_path / "ep.mcap"

    def open_mcap(*args: object, **kw: object) -> None:
        part_path(path).unlink()
        raise RuntimeError("writer refused")

    monkeypatch.setattr(foxglove, "open_mcap", open_mcap)
    with pytest.raises(RuntimeError, match="^writer refused$"):
        _log(path)
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []
    assert _name_is_free(path)


def test_full_disk_mid_episode_keeps_the_part(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The disk fills up after the first chunk: the write that finds it raises, nothing more
    is written, and the .part keeps its readable prefix."""
    path = tmp_path / "ep.mcap"
    log = _log(path)
    _fail_pwrite(monkeypatch, after=log.bytes_written + 150_000)  # room for one chunk
    with pytest.raises(StorageError) as err:
        log.write(synthetic_rows(2000))  # about three 128 KiB chunks
    assert str(err.value) == f"writing the log '{part_path(path)}' failed: {FULL}"
    size = part_path(path).stat().st_size
    assert log.write_failed == FULL and log.bytes_written == size
    for later in (lambda: log.write(synthetic_rows(1)), lambda: log.event(0.0, "info", "x")):
        with pytest.raises(StorageError, match="No space left on device"):
            later()
    assert log.close("completed", "done") == part_path(path)
    assert log.close("completed", "again") == part_path(path)
    monkeypatch.undo()
    assert not path.exists() and part_path(path).stat().st_size == size
    assert _name_is_free(path)
    assert 0 < len(read_states(part_path(path), recover=True)["t"]) < 2000


def test_error_at_close_keeps_the_part(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A delayed write error (NFS, quota) reported by close(2): the log is not renamed."""
    path = tmp_path / "ep.mcap"
    log = _log(path)
    log.write(synthetic_rows(50))
    _failing_close_of(part_path(path), monkeypatch)
    assert log.close("completed", "done") == part_path(path)
    monkeypatch.undo()
    assert log.write_failed == "Input/output error (errno 5)"
    assert log.close("completed", "again") == part_path(path)
    assert not path.exists()
    assert read_metadata(part_path(path))["result"]["status"] == "completed"
    assert _name_is_free(path)


@pytest.mark.parametrize("call", [
    lambda log: log.write(synthetic_rows(1)),
    lambda log: log.event(0.0, "info", "late"),
    lambda log: log.wall_moved(0.0, 0.01),
])  # fmt: skip
def test_calls_after_close_are_refused(tmp_path: Path, call: Callable[[EpisodeLog], None]) -> None:
    path = tmp_path / "ep.mcap"
    log = _log(path)
    log.close("completed", "done")
    with pytest.raises(HfpcError, match=re.escape(f"called after close() of '{path}'")):
        call(log)
