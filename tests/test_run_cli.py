"""`hfpc run` and `hfpc plot` end to end, and the log of a real episode against its series."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from hfpc.cli import main
from hfpc.log import read_attachments, read_events, read_metadata, read_states
from hfpc.scenario import Scenario
from hfpc.sim.episode import run_episode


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
    assert len(figs) == 5 and all(f.stat().st_size > 10_000 for f in figs)
    meta = read_metadata(log)
    assert float(meta["scenario"]["wall_stiffness"]) == 2e4
    assert float(meta["scenario"]["mass_scale"]) == 0.8
    assert meta["versions"]["mujoco"] == "4.0.1"
    xml = read_attachments(log)["model.xml"].decode()
    assert "<mujoco" in xml and "tip_wall" in xml
    # hfpc plot regenerates the figures from the log alone
    code = main(["plot", str(log), "--out", str(tmp_path / "again")])
    assert code == 0 and len(list((tmp_path / "again").glob("fig*.png"))) == 5


def test_log_equals_episode(tmp_path: Path) -> None:
    """Round trip on a real MuJoCo episode: what is logged equals what the episode computed."""
    res = run_episode(Scenario(duration=0.4), log_path=tmp_path / "e.mcap")
    assert res.log_path == tmp_path / "e.mcap"
    logged = read_states(res.log_path)
    s = res.series
    for key, lkey in (
        ("t", "t"),
        ("q", "q"),
        ("dq", "qd"),
        ("x", "x"),
        ("x_des", "x_des"),
        ("force", "force"),
        ("force_des", "force_des"),
        ("tau", "tau"),
        ("r", "r"),
        ("beta_hat", "beta_hat"),
        ("w_norm", "w_norm"),
        ("zeta_max", "zeta_max"),
    ):
        np.testing.assert_array_equal(logged[lkey], s[key], err_msg=key)
    np.testing.assert_array_equal(logged["contact"].astype(bool), s["contact"].astype(bool))
    events = read_events(res.log_path)
    assert "completed" in events[-1].message


def test_episode_recorded_and_streamed_metrics_match() -> None:
    """The CLI runs with record=False (memory flat); its metrics must equal the recorded run's."""
    a = run_episode(Scenario(duration=0.5, plant="ideal"), record=True).metrics
    b = run_episode(Scenario(duration=0.5, plant="ideal"), record=False).metrics
    assert a == b
