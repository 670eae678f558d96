"""``hfpc plot`` on anything but a complete hfpc log: one line, exit 2; a ``.part`` or a
truncated log is drawn from its readable prefix with a line saying how much was read."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from helpers import require
from hfpc.log.reader import read_states
from hfpc.view.plots import FIGURES
from rel_helpers import assert_clean, assert_refused, hfpc, inproc


@pytest.fixture(scope="module")
def good_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("good")
    r = inproc("run", "paper", "--duration", "3", "--out", str(d), "--name", "g", "--no-plot")
    assert r.code == 0, r.err
    return d / "g.mcap"


def _foreign_mcap(path: Path) -> None:
    """An MCAP file written by another tool: the mcap package's own writer, a JSON channel."""
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start(profile="", library="someone-else")
        schema = w.register_schema(name="Pose", encoding="jsonschema", data=b'{"type": "object"}')
        ch = w.register_channel(topic="/pose", message_encoding="json", schema_id=schema)
        for i in range(100):
            w.add_message(ch, log_time=i * 1000, publish_time=i * 1000, data=b'{"x": %d}' % i)
        w.finish()


def _foreign_state_topic(path: Path) -> None:
    """Another tool's MCAP that happens to use the topic /hfpc/state, with JSON messages."""
    from mcap.writer import Writer

    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        ch = w.register_channel(topic="/hfpc/state", message_encoding="json", schema_id=0)
        w.add_message(ch, log_time=0, publish_time=0, data=b"{}")
        w.finish()


def _png(path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure()
    FigureCanvasAgg(fig)
    fig.savefig(path, format="png")


@pytest.mark.parametrize("kind", ["empty", "random", "png", "foreign", "foreign_state", "directory",
                                  "missing", "magic_only", "magic_then_garbage"])
def test_not_an_hfpc_log_refused(tmp_path: Path, kind: str) -> None:
    p = tmp_path / f"in-{kind}.mcap"
    if kind == "empty":
        p.write_bytes(b"")
    elif kind == "random":
        p.write_bytes(os.urandom(100_000))
    elif kind == "png":
        _png(p)
    elif kind == "foreign":
        _foreign_mcap(p)
    elif kind == "foreign_state":
        _foreign_state_topic(p)
    elif kind == "directory":
        p.mkdir()
    elif kind == "magic_only":
        p.write_bytes(b"\x89MCAP0\r\n")
    elif kind == "magic_then_garbage":
        p.write_bytes(b"\x89MCAP0\r\n" + os.urandom(50_000))
    before = sorted(x.name for x in tmp_path.iterdir())
    r = inproc("plot", str(p))
    assert_refused(r)
    assert sorted(x.name for x in tmp_path.iterdir()) == before  # no figure folder made


def test_foreign_and_random_in_a_subprocess(tmp_path: Path) -> None:
    """As a user runs it: one line, exit 2, nothing from the SDK or a traceback."""
    _foreign_mcap(tmp_path / "f.mcap")
    (tmp_path / "r.mcap").write_bytes(os.urandom(10_000))
    for name in ("f.mcap", "r.mcap"):
        r = hfpc("plot", name, cwd=tmp_path)
        assert_refused(r)
        assert_clean(r)


@pytest.mark.parametrize("cut", [0.5, 0.9])
def test_truncated_log_plots_its_prefix(tmp_path: Path, good_log: Path, cut: float) -> None:
    data = good_log.read_bytes()
    p = tmp_path / "cut.mcap"
    p.write_bytes(data[: int(len(data) * cut)])
    r = inproc("plot", str(p), "--out", str(tmp_path / "figs"))
    assert r.code == 0, r.err
    n = len(read_states(p, recover=True)["t"])
    assert f"read its readable prefix: {n} states" in r.out and "of the episode's 3 s" in r.out
    assert sorted(x.name for x in (tmp_path / "figs").iterdir()) == sorted(f for f, _t, _d in FIGURES)


def test_part_plots_its_prefix(tmp_path: Path, good_log: Path) -> None:
    data = good_log.read_bytes()
    p = tmp_path / "run.mcap.part"
    p.write_bytes(data[: len(data) // 2])
    r = inproc("plot", str(p))
    assert r.code == 0, r.err
    assert "unfinished" in r.out
    assert (tmp_path / "run" / "fig1_trajectory.png").exists()  # the default folder drops .mcap.part


def test_part_too_short_to_hold_a_state(tmp_path: Path, good_log: Path) -> None:
    p = tmp_path / "early.mcap.part"
    p.write_bytes(good_log.read_bytes()[:4000])
    r = inproc("plot", str(p))
    assert_refused(r)
    assert "no /hfpc/state" in r.err


def test_out_is_a_file_or_unwritable(tmp_path: Path, good_log: Path) -> None:
    (tmp_path / "afile").write_text("x")
    assert_refused(inproc("plot", str(good_log), "--out", str(tmp_path / "afile")))
    assert_refused(inproc("plot", str(good_log), "--out", str(tmp_path / "afile" / "sub")))
    ro = tmp_path / "ro"
    ro.mkdir()
    if os.geteuid() == 0 and shutil.which("mount"):
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "ro,size=64k", "tmpfs", str(ro)]).returncode != 0:
            require("cannot mount a read-only tmpfs")
        try:
            r = inproc("plot", str(good_log), "--out", str(ro / "figs"))
        finally:
            subprocess.run(["umount", "-l", str(ro)], check=False)
    else:
        ro.chmod(0o500)
        r = inproc("plot", str(good_log), "--out", str(ro / "figs"))
    assert_refused(r)
    assert "--out must be a writable folder" in r.err


def test_complete_log_still_plots(tmp_path: Path, good_log: Path) -> None:
    r = inproc("plot", str(good_log), "--out", str(tmp_path / "f"))
    assert r.code == 0, r.err
    assert "unfinished" not in r.out
    assert len(list((tmp_path / "f").glob("*.png"))) == len(FIGURES)
