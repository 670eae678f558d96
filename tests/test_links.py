"""No file is written through a link planted in an output folder (anyone who can write to a
shared folder can plant one): the lock file, a ``--force`` run's ``.part``, the figures'
folder, a sweep's results and ``mcap/`` folder, the ``--mp4`` video. Each planted link is
refused in one line or replaced by a rename; its target is never touched."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from hfpc.errors import ConfigError, HfpcError
from hfpc.log.lock import NameLock, lock_path
from hfpc.log.reader import read_metadata
from rel_helpers import assert_refused, inproc

QUICK = ("--duration", "0.05", "--no-plot")
PRECIOUS = "a file the runner may write, outside the output folder\n"


@pytest.fixture
def target(tmp_path: Path) -> Path:
    """What a planted link points to."""
    t = tmp_path / "precious.txt"
    t.write_text(PRECIOUS)
    return t


@pytest.fixture
def out(tmp_path: Path) -> Path:
    d = tmp_path / "runs"
    d.mkdir()
    return d


def untouched(target: Path) -> None:
    assert target.read_text() == PRECIOUS


def test_a_link_as_the_lock_file_is_refused(out: Path, target: Path) -> None:
    (out / ".x.mcap.lock").symlink_to(target)
    r = inproc("run", "paper", "--out", str(out), "--name", "x", *QUICK)
    assert_refused(r)
    assert "lock file must not be a symbolic link" in r.err, r.err
    untouched(target)
    assert sorted(p.name for p in out.iterdir()) == [".x.mcap.lock"]


@pytest.mark.parametrize("kind", ["hard link", "fifo", "folder"])
def test_a_lock_file_that_is_not_a_plain_file_is_refused(out: Path, target: Path, kind: str) -> None:
    lock = out / ".x.mcap.lock"
    if kind == "hard link":
        os.link(target, lock)
    elif kind == "fifo":
        os.mkfifo(lock)
    else:
        lock.mkdir()
    with pytest.raises(ConfigError, match="lock file must be a regular file with one name"):
        NameLock(out / "x.mcap").acquire()
    untouched(target)


def test_force_replaces_a_planted_part_link_without_writing_through_it(out: Path, target: Path) -> None:
    (out / "x.mcap.part").symlink_to(target)
    r = inproc("run", "paper", "--out", str(out), "--name", "x", "--force", *QUICK)
    assert r.code == 0, r.err
    untouched(target)
    assert read_metadata(out / "x.mcap")["result"]["status"] == "completed"
    assert sorted(p.name for p in out.iterdir()) == ["x.mcap"]


def test_force_replaces_a_planted_log_link_by_rename(out: Path, target: Path) -> None:
    (out / "x.mcap").symlink_to(target)
    r = inproc("run", "paper", "--out", str(out), "--name", "x", "--force", *QUICK)
    assert r.code == 0, r.err
    untouched(target)
    assert not (out / "x.mcap").is_symlink()
    assert read_metadata(out / "x.mcap")["result"]["status"] == "completed"


def test_a_link_as_the_figures_folder_is_refused_before_the_episode(out: Path, tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (out / "x").symlink_to(elsewhere)
    r = inproc("run", "paper", "--out", str(out), "--name", "x", "--duration", "0.05")
    assert_refused(r)
    assert "figures folder must not be a symbolic link" in r.err, r.err
    assert list(elsewhere.iterdir()) == [] and sorted(p.name for p in out.iterdir()) == ["x"]


def test_plot_refuses_a_link_as_its_default_folder(out: Path, tmp_path: Path) -> None:
    assert inproc("run", "paper", "--out", str(out), "--name", "x", *QUICK).code == 0
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (out / "x").symlink_to(elsewhere)
    r = inproc("plot", str(out / "x.mcap"))
    assert_refused(r)
    assert "figures folder must not be a symbolic link" in r.err and list(elsewhere.iterdir()) == []


def test_figures_replace_a_planted_png_link(out: Path, target: Path) -> None:
    (out / "x").mkdir()
    (out / "x" / "fig3_force.png").symlink_to(target)
    r = inproc("run", "paper", "--out", str(out), "--name", "x", "--duration", "0.05")
    assert r.code == 0, r.err
    untouched(target)
    png = out / "x" / "fig3_force.png"
    assert not png.is_symlink() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not [p for p in (out / "x").iterdir() if p.name.startswith(".")]  # no temporary file left


SWEEP = ("sweep", "--grid", "kd=150,250", "--serial", "--quiet", "--duration", "0.02")


def test_sweep_results_are_never_written_through_a_link(tmp_path: Path) -> None:
    """Planted results are a finished sweep's: refused without --force; with it, each link is
    replaced by the new file, and its target is untouched."""
    sw = tmp_path / "sw"
    sw.mkdir()
    names = ("results.csv", "results.md", "heatmap.png")
    targets = [tmp_path / f"precious-{n}" for n in names]
    for name, t in zip(names, targets, strict=True):
        t.write_text(PRECIOUS)
        (sw / name).symlink_to(t)
    r = inproc(*SWEEP, "--out", str(sw))
    assert_refused(r)
    assert "finished sweep's results" in r.err and "--force" in r.err, r.err
    r = inproc(*SWEEP, "--out", str(sw), "--force")
    assert r.code == 0, r.err
    for name, t in zip(names, targets, strict=True):
        untouched(t)
        assert not (sw / name).is_symlink() and (sw / name).stat().st_size > 0
    assert sorted(p.name for p in sw.iterdir()) == sorted(names)


def test_a_link_as_the_sweeps_mcap_folder_is_refused(tmp_path: Path) -> None:
    sw, elsewhere = tmp_path / "sw", tmp_path / "elsewhere"
    sw.mkdir()
    elsewhere.mkdir()
    (sw / "mcap").symlink_to(elsewhere)
    r = inproc(*SWEEP, "--mcap", "--out", str(sw))
    assert_refused(r)
    assert "mcap folder must not be a symbolic link" in r.err, r.err
    assert list(elsewhere.iterdir()) == []


def test_a_link_as_the_sweep_lock_is_refused(tmp_path: Path, target: Path) -> None:
    from hfpc.log.lock import SweepLock

    sw = tmp_path / "sw"
    sw.mkdir()
    (sw / ".sweep.lock").symlink_to(target)
    with pytest.raises(ConfigError, match="lock file must not be a symbolic link"):
        SweepLock(sw).acquire()
    untouched(target)


def test_the_api_refuses_a_nul_byte_in_its_paths(tmp_path: Path) -> None:
    """The Python API raises the project's own error (HfpcError), never a bare ValueError."""
    from hfpc.presets import preset
    from hfpc.sim.episode import run_episode
    from hfpc.sim.sweep import run_sweep
    from hfpc.view.plots import plot_states

    s = preset("paper").with_overrides({"duration": 0.01})
    for bad in ("a\0b.mcap", str(tmp_path / "a\0b.mcap")):
        with pytest.raises(HfpcError, match="NUL byte"):
            run_episode(s, log_path=Path(bad), record=False)
    with pytest.raises(HfpcError, match="NUL byte"):
        plot_states({}, tmp_path / "f\0g")
    with pytest.raises(HfpcError, match="NUL byte"):
        run_sweep({"duration": 0.01}, [], ["paper"], ["paper"], out=tmp_path / "s\0w", serial=True)
    assert list(tmp_path.iterdir()) == []


def test_a_lock_left_by_a_link_never_reaches_its_target_on_release(out: Path, target: Path) -> None:
    """Releasing removes the lock file itself: a link swapped in while the lock was held is
    removed, not followed."""
    lock = NameLock(out / "x.mcap").acquire()
    os.replace(lock_path(out / "x.mcap"), out / "moved")
    lock_path(out / "x.mcap").symlink_to(target)
    lock.release()
    untouched(target)
    assert not os.path.lexists(lock_path(out / "x.mcap"))
