"""A full disk: the episode stops at the first failed write with one line and exit 1, the
partial log stays readable up to that point, nothing more is written; no Rust panic, no
traceback, none of the SDK's "error logging message" prints.

foxglove-sdk 0.30's MCAP writer does not raise on a failed write: it prints
``error logging message: McapError(Io(... StorageFull ...))`` for the failing message and
``AttemptedWriteAfterFailure`` for each later one (about 15,000 lines for the paper
episode), and the interpreter ends in a pyo3 panic at exit. hfpc writes through its own
sink (hfpc.log.writer.FileSink), which sees the OSError itself.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Iterator
from pathlib import Path

import pytest

from helpers import enospc, fill_disk_at_close, require
from hfpc.log.reader import read_states
from rel_helpers import assert_clean, hfpc, inproc

SIZE = 256 * 1024


@pytest.fixture
def small_fs(tmp_path: Path) -> Iterator[Path]:
    """A real 256 KiB tmpfs (skipped unless this process may mount one; CI runs as root)."""
    where = tmp_path / "small"
    where.mkdir()
    require(None if os.geteuid() == 0 and shutil.which("mount") else "mounting a tmpfs needs root and mount")
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={SIZE}", "tmpfs", str(where)],
                       capture_output=True, text=True)
    require(None if r.returncode == 0 else f"cannot mount a tmpfs: {r.stderr.strip()}")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], check=False)


def _check_partial(part: Path, t_max: float) -> None:
    s = read_states(part, recover=True)
    assert len(s["t"]) > 0
    assert s["t"][-1] < t_max


def test_full_tmpfs_stops_at_first_failed_write(small_fs: Path, tmp_path: Path) -> None:
    r = hfpc("run", "paper", "--out", str(small_fs), "--name", "full", cwd=tmp_path, timeout=120)
    assert r.code == 1, r.err
    assert_clean(r)
    assert len(r.err_lines) == 1, r.err
    assert "No space left on device" in r.err and "full.mcap.part" in r.err
    part = small_fs / "full.mcap.part"
    assert sorted(p.name for p in small_fs.iterdir()) == ["full.mcap.part"]  # no .mcap, no figures
    _check_partial(part, 15.0)
    size = part.stat().st_size
    # the readable prefix is what `hfpc plot` draws, with a line saying how much was read
    p = hfpc("plot", str(part), "--out", str(tmp_path / "figs"), cwd=tmp_path)
    assert p.code == 0, p.err
    assert "unfinished" in p.out and "of the episode's 15 s" in p.out
    assert part.stat().st_size == size


def test_injected_write_error_stops_the_episode(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Where no tmpfs can be mounted: the same promise with ENOSPC injected into the sink's
    writes after 300 kB (in-process)."""
    import hfpc.log.writer as writer

    real = os.pwrite
    calls = {"after": 0}

    def pwrite(fd: int, data: bytes, offset: int) -> int:
        if offset + len(data) > 300_000:
            calls["after"] += 1
            raise enospc()
        return real(fd, data, offset)

    monkeypatch.setattr(writer.os, "pwrite", pwrite)
    r = inproc("run", "paper", "--out", str(tmp_path / "o"), "--name", "inj")
    monkeypatch.setattr(writer.os, "pwrite", real)
    assert r.code == 1, r.err
    assert len(r.err_lines) == 1 and "No space left on device" in r.err
    assert calls["after"] == 1  # the first failed write is the last one tried
    part = tmp_path / "o" / "inj.mcap.part"
    assert part.stat().st_size <= 300_000
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["inj.mcap.part"]
    _check_partial(part, 15.0)


def test_disk_full_before_the_first_step(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The very first write fails (the header): one line, exit 1, no unusable .part, no empty folder."""
    import hfpc.log.writer as writer

    def pwrite(fd: int, data: bytes, offset: int) -> int:
        raise enospc()

    monkeypatch.setattr(writer.os, "pwrite", pwrite)
    r = inproc("run", "paper", "--out", str(tmp_path / "new" / "o"), "--name", "x", "--duration", "0.1")
    monkeypatch.undo()
    assert r.code == 1, r.err
    assert len(r.err_lines) == 1 and "No space left on device" in r.err, r.err
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_disk_full_at_the_close(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The last writes (end event, summary) fail: not "completed", exit 1, the .part stays."""
    fill_disk_at_close(monkeypatch)
    r = inproc("run", "paper", "--out", str(tmp_path / "o"), "--name", "c", "--duration", "0.5")
    monkeypatch.undo()
    assert r.code == 1, (r.out, r.err)
    assert len(r.err_lines) == 1 and "failed at its close" in r.err, r.err
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == ["c.mcap.part"]


def _fill(where: Path, leave: int = 0) -> None:
    """Take every free block of the file system at ``where`` with one file, ``filler``, then
    give back ``leave`` bytes of it."""
    fd = os.open(where / "filler", os.O_WRONLY | os.O_CREAT | os.O_EXCL)
    try:
        while os.write(fd, b"\0" * 4096):
            pass
    except OSError:  # ENOSPC: full
        pass
    finally:
        os.close(fd)
    size = (where / "filler").stat().st_size
    os.truncate(where / "filler", max(0, size - leave))


def test_a_disk_full_before_the_start_leaves_nothing(small_fs: Path, tmp_path: Path) -> None:
    """Not a block left: the lock file can be made but not written; it is removed again, so
    the folder holds what it held (no empty lock file)."""
    _fill(small_fs)
    r = hfpc("run", "paper", "--out", str(small_fs), "--name", "x", "--duration", "0.05", cwd=tmp_path)
    assert r.code == 1, r.err
    assert_clean(r)
    assert len(r.err_lines) == 1 and "No space left on device" in r.err and "lock file" in r.err, r.err
    assert sorted(p.name for p in small_fs.iterdir()) == ["filler"]


def test_a_disk_that_fills_while_the_figures_are_saved_leaves_no_png(small_fs: Path, tmp_path: Path) -> None:
    """12 KiB left, less than one figure: exit 1 with one line, and no PNG, whole or not, and
    no figures folder stay (they are written under temporary names and renamed at the end)."""
    assert inproc("run", "paper", "--out", str(tmp_path / "o"), "--name", "f", "--duration", "0.2",
                  "--no-plot").code == 0
    _fill(small_fs, leave=12 * 1024)
    r = hfpc("plot", str(tmp_path / "o" / "f.mcap"), "--out", str(small_fs / "figs"), cwd=tmp_path)
    assert r.code == 1, r.err
    assert_clean(r)
    assert len(r.err_lines) == 1 and "No space left on device" in r.err, r.err
    assert sorted(p.name for p in small_fs.iterdir()) == ["filler"]
