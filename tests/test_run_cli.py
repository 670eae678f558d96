"""`hfpc run` and `hfpc plot` end to end, and the log of a real episode against its series."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import hfpc
from helpers import record_series
from hfpc.cli import main
from hfpc.cli.common import flag
from hfpc.log.reader import read_attachments, read_events, read_metadata, read_states
from hfpc.scenario import PARAMS, Scenario
from hfpc.sim.episode import run_episode
from hfpc.sim.record import NAMES

SRC = str(Path(__file__).resolve().parents[1] / "src")
ENV = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
"""Subprocesses run this checkout's code (``python -m hfpc``), never an ``hfpc`` from PATH."""
TABLED = [name for name in PARAMS if name not in ("name", "model")]
"""The parameters ``hfpc params`` lists: all but the preset's name and the MJCF path (whose
default is this machine's path to the packaged scene)."""


def test_run_writes_log_and_figures(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        [
            "run",
            "paper",
            "--duration",
            "0.5",
            "--out",
            str(tmp_path),
            "--name",
            "short",
            "--wall-stiffness",
            "2e4",
            "--mass-scale",
            "0.8",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0, out
    assert "force error RMS" in out
    log = tmp_path / "short.mcap"
    assert log.is_file() and not (tmp_path / "short.mcap.part").exists()
    figs = sorted((tmp_path / "short").glob("fig*.png"))
    assert len(figs) == 6 and all(f.stat().st_size > 10_000 for f in figs)
    meta = read_metadata(log)
    assert float(meta["scenario"]["wall_stiffness"]) == 2e4
    assert float(meta["scenario"]["mass_scale"]) == 0.8
    assert meta["versions"]["mujoco"] == "4.0.1"
    xml = read_attachments(log)["model.xml"].decode()
    assert "<mujoco" in xml and "tip_wall" in xml
    # hfpc plot regenerates the figures from the log alone
    code = main(["plot", str(log), "--out", str(tmp_path / "again")])
    again = sorted((tmp_path / "again").glob("fig*.png"))
    assert code == 0 and [f.read_bytes() for f in again] == [f.read_bytes() for f in figs]


def test_run_draws_its_figures_from_the_rows_it_kept(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """``hfpc run`` keeps the episode's rows and draws them, never reading its log back; the
    PNGs equal those ``hfpc plot`` draws from that log."""
    import hfpc.log.reader as reader
    import hfpc.sim.episode as episode

    real, read = episode.run_episode, reader.read_states

    def kept(*args: Any, **kw: Any) -> episode.EpisodeResult:
        assert kw["record"] is True
        res = real(*args, **kw)
        res.series = record_series(read(res.log_path))  # the rows by the step record's names
        return res

    def unread(*args: Any, **kw: Any) -> Any:
        raise AssertionError("hfpc run read its log back")

    monkeypatch.setattr(episode, "run_episode", kept)
    monkeypatch.setattr(reader, "read_states", unread)
    assert main(["run", "paper", "--plant", "ideal", "--duration", "0.2", "--out", str(tmp_path),
                 "--name", "k"]) == 0
    monkeypatch.setattr(reader, "read_states", read)
    assert main(["plot", str(tmp_path / "k.mcap"), "--out", str(tmp_path / "p")]) == 0
    drawn, plotted = sorted((tmp_path / "k").glob("*.png")), sorted((tmp_path / "p").glob("*.png"))
    assert len(drawn) == 6 and [f.read_bytes() for f in drawn] == [f.read_bytes() for f in plotted]


def test_run_draws_from_the_log_above_the_memory_bound(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Rows over MAX_RECORD_BYTES are not kept: the figures come from the log, and one line
    on stderr says so; with --no-plot no rows are kept either, silently."""
    import hfpc.sim.episode as episode

    real, kept = episode.run_episode, []

    def noted(*args: Any, **kw: Any) -> episode.EpisodeResult:
        kept.append(kw["record"])
        return real(*args, **kw)

    monkeypatch.setattr(episode, "run_episode", noted)
    run = ["run", "paper", "--plant", "ideal", "--duration", "0.1", "--out", str(tmp_path)]
    assert main([*run, "--name", "n", "--no-plot"]) == 0
    assert "figures" not in capsys.readouterr().err
    monkeypatch.setattr(episode, "MAX_RECORD_BYTES", 1000)
    assert main([*run, "--name", "b"]) == 0
    line = "hfpc: 100 steps take more than 1e-06 GB in memory; the figures are drawn from the log"
    assert line in capsys.readouterr().err.splitlines() and kept == [False, False]
    assert len(list((tmp_path / "b").glob("fig*.png"))) == 6


def test_log_equals_episode(tmp_path: Path) -> None:
    """Round trip on a real MuJoCo episode: what is logged equals what the episode computed."""
    res = run_episode(Scenario(duration=0.4), log_path=tmp_path / "e.mcap")
    assert res.log_path == tmp_path / "e.mcap"
    logged = read_states(res.log_path)
    s = res.series
    assert set(s) == set(NAMES)  # the series and the log have one name per signal
    for name in NAMES:
        if name in ("contact", "singular"):
            np.testing.assert_array_equal(logged[name], s[name].astype(bool), err_msg=name)
        else:
            np.testing.assert_array_equal(logged[name], s[name], err_msg=name)
    events = read_events(res.log_path)
    assert "completed" in events[-1].message


def test_episode_recorded_and_streamed_metrics_match() -> None:
    """``hfpc run --no-plot`` runs with record=False (memory flat); its metrics must equal the
    recorded run's."""
    a = run_episode(Scenario(duration=0.5, plant="ideal"), record=True).metrics
    b = run_episode(Scenario(duration=0.5, plant="ideal"), record=False).metrics
    assert a == b


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out == f"hfpc {hfpc.__version__}\n"
    assert re.fullmatch(r"\d+\.\d+\.\d+\S*", hfpc.__version__)


def test_python_m_hfpc_version() -> None:
    """``python -m hfpc`` is the CLI, run from this checkout."""
    proc = subprocess.run([sys.executable, "-m", "hfpc", "--version"], capture_output=True, text=True,
                          timeout=60, env=ENV)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout == f"hfpc {hfpc.__version__}\n" and proc.stderr == ""


def test_params_prints_one_row_per_parameter(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["params"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == "| parameter | default | unit | allowed | meaning |"
    assert lines[1] == "|---|---|---|---|---|"
    cells = (re.split(r"(?<!\\)\|", line.strip("|")) for line in lines[2:])  # an escaped \| is text
    rows = [[c.strip().replace("\\|", "|") for c in row] for row in cells]
    assert all(len(r) == 5 for r in rows), rows
    assert [r[0] for r in rows] == [f"`{name}`" for name in TABLED]
    defaults = Scenario()
    for name, default, unit, allowed, meaning in rows:
        p = PARAMS[name.strip("`")]
        assert unit == (p.unit or "-") and meaning == p.help and allowed, name
        value = getattr(defaults, name.strip("`"))
        if isinstance(value, float):
            assert float(default) == value, name
        elif isinstance(value, bool):
            assert default == str(value).lower(), name
        else:
            assert default == str(value), name


def test_every_parameter_has_a_run_flag_with_its_unit(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "200")
    with pytest.raises(SystemExit) as exc:
        main(["run", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    blocks = {}
    for block in re.split(r"\n  (?=--)", text):
        words = " ".join(block.split())
        if words.startswith("--"):
            blocks[words.split()[0]] = words
    for name in [n for n in PARAMS if n != "name"]:
        p = PARAMS[name]
        block = blocks.get(flag(name))
        assert block is not None, f"{flag(name)} not in hfpc run --help"
        assert block.startswith(f"{flag(name)} X "), block
        if p.unit:
            assert f"[{p.unit}]" in block, block
        for choice in p.choices or ():
            assert choice in block, block


def test_a_signal_as_the_episode_completes_exits_with_its_code_and_draws_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """SIGTERM in the last step: the episode is complete and its log closed, but the user
    asked to stop, so no figures are drawn and the exit code is the signal's."""
    import dataclasses
    import signal

    import hfpc.sim.episode as episode

    real = episode.run_episode

    def signalled_at_the_end(*args: object, **kw: object) -> episode.EpisodeResult:
        return dataclasses.replace(real(*args, **kw), stop_signal=signal.SIGTERM)  # type: ignore[arg-type]

    monkeypatch.setattr(episode, "run_episode", signalled_at_the_end)
    code = main(["run", "paper", "--plant", "ideal", "--duration", "0.1", "--out", str(tmp_path),
                 "--name", "s"])
    assert code == 128 + signal.SIGTERM
    assert (tmp_path / "s.mcap").is_file() and not (tmp_path / "s").exists()
    err = capsys.readouterr().err
    assert err == (f"hfpc: SIGTERM arrived as the episode completed; its log is closed, the figures are "
                   f"not drawn (hfpc plot {tmp_path / 's.mcap'} draws them)\n")
