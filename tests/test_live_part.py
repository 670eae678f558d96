"""Reading a ``.part`` while the episode is still writing it (recover=True).

The foxglove SDK opens a chunk by writing its header with u64::MAX placeholders
(record length, uncompressed size, CRC, data length), streams the compressed
data, then goes back and fills the header in. A reader that polls the file (a
live viewer, or a test waiting for an episode's states) can see the last
chunk in any of those states, including a header only partly filled in. Each
state below is made from the bytes of a real log; every one must read as the
whole chunks before it, with no error.
"""

from __future__ import annotations

import struct
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from helpers import GEOM, synthetic_rows
from hfpc.errors import HfpcError
from hfpc.log.reader import iter_records, read_states
from hfpc.log.writer import EpisodeLog, part_path

MAX8 = b"\xff" * 8
MAX4 = b"\xff" * 4
CHUNK_OPCODE = 0x06
# offsets in a chunk record: opcode, record length, start, end, uncompressed size,
# uncompressed CRC, compression-name length, "zstd", data length, data
REC_LEN, USIZE, CRC, DATA_LEN, DATA = 1, 25, 33, 45, 53


def _chunk_offsets(b: bytes) -> list[int]:
    """Offsets of the chunk records of a complete MCAP file."""
    out, off = [], 8
    while off + 9 <= len(b):
        op, length = b[off], struct.unpack_from("<Q", b, off + 1)[0]
        if op == CHUNK_OPCODE:
            out.append(off)
        off += 9 + length
    return out


@pytest.fixture(scope="module")
def snapshots(tmp_path_factory: pytest.TempPathFactory) -> tuple[bytes, bytes, int]:
    """(the .part with a chunk open, the same log closed, the offset of that chunk)."""
    path = tmp_path_factory.mktemp("live") / "live.mcap"
    log = EpisodeLog(path, GEOM, metadata={}, attachments={})
    log.write(synthetic_rows(1500, seed=4))
    live = part_path(path).read_bytes()
    log.close("ok", "")
    final = path.read_bytes()
    off = len(live) - DATA
    assert live[off] == CHUNK_OPCODE and live[off + REC_LEN : off + REC_LEN + 8] == MAX8
    assert off in _chunk_offsets(final) and final[:off] == live[:off]
    return live, final, off


def _states(b: bytes, tmp_path: Path) -> np.ndarray:
    p = tmp_path / "snap.mcap.part"
    p.write_bytes(b)
    return read_states(p, recover=True)["t"]


def _torn(final: bytes, off: int, *, fields: tuple[int, ...], keep_data: float) -> bytes:
    """The closed file up to the chunk at off and part of its data, with header fields
    put back to their placeholders."""
    length = struct.unpack_from("<Q", final, off + REC_LEN)[0]
    data_len = length - (DATA - 9)
    b = bytearray(final[: off + DATA + int(keep_data * data_len)])
    for at in fields:
        b[off + at : off + at + (4 if at == CRC else 8)] = MAX4 if at == CRC else MAX8
    return bytes(b)


STATES: dict[str, Callable[[bytes, int], bytes]] = {
    "data streaming, header all placeholders": lambda f, o: _torn(
        f, o, fields=(REC_LEN, USIZE, CRC, DATA_LEN), keep_data=0.5
    ),
    "data written, header not yet filled in": lambda f, o: _torn(
        f, o, fields=(REC_LEN, USIZE, CRC, DATA_LEN), keep_data=1.0
    ),
    "record length filled in, the rest not": lambda f, o: _torn(
        f, o, fields=(USIZE, CRC, DATA_LEN), keep_data=1.0
    ),
    "lengths filled in, size and CRC not": lambda f, o: _torn(f, o, fields=(USIZE, CRC), keep_data=1.0),
    "all but the CRC filled in": lambda f, o: _torn(f, o, fields=(CRC,), keep_data=1.0),
    "header complete, data cut short": lambda f, o: _torn(f, o, fields=(), keep_data=0.7),
}


def test_open_chunk_as_the_sdk_leaves_it(snapshots: tuple[bytes, bytes, int], tmp_path: Path) -> None:
    live, final, off = snapshots
    t = _states(live, tmp_path)
    whole = _states(final[:off], tmp_path)  # the same file cut just before the open chunk
    assert len(t) > 0 and np.array_equal(t, whole)
    assert np.array_equal(t, np.arange(len(t)) * 1e-3)


@pytest.mark.parametrize("state", list(STATES))
def test_every_state_of_an_unfinished_chunk_reads_as_the_chunks_before(
    state: str, snapshots: tuple[bytes, bytes, int], tmp_path: Path
) -> None:
    _live, final, off = snapshots
    expected = _states(final[:off], tmp_path)
    got = _states(STATES[state](final, off), tmp_path)
    assert np.array_equal(got, expected), (state, len(got), len(expected))


def test_the_finished_chunk_adds_its_states(snapshots: tuple[bytes, bytes, int], tmp_path: Path) -> None:
    """The control for the cases above: with the chunk complete, its states are read."""
    _live, final, off = snapshots
    length = struct.unpack_from("<Q", final, off + REC_LEN)[0]
    before = _states(final[:off], tmp_path)
    with_chunk = _states(final[: off + 9 + length], tmp_path)
    assert len(with_chunk) > len(before)
    assert np.array_equal(with_chunk[: len(before)], before)


def test_unfinished_chunk_is_an_error_without_recover(
    snapshots: tuple[bytes, bytes, int], tmp_path: Path
) -> None:
    live, _final, _off = snapshots
    p = tmp_path / "live.mcap"
    p.write_bytes(live)
    with pytest.raises(HfpcError, match="not a complete MCAP file"):
        list(iter_records(p))
