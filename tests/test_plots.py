"""The paper's Figures 1-5 regenerate from a log file alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from helpers import make_rows
from hfpc.log.scene import ArmGeometry
from hfpc.log.writer import EpisodeLog
from hfpc.view.plots import FIGURES, plot_paper_figures


def _write_log(path: Path, n: int = 300) -> Path:
    t = np.arange(n) * 1e-3
    x2 = 0.5 * (1 - np.exp(-t))
    force = 20.0 + np.sin(50 * t)
    force_des = 20.0 * (1 - 0.5 * np.sin(t))
    x = np.c_[np.full(n, 0.61), x2]
    rows = make_rows(n, t=t, q=np.c_[0.2 + 0.1 * t, -1.0 + 0.2 * t], qd=(0.1, 0.2), x=x, x_des=x, force=force,
                     measured=force, force_des=force_des, force_error=force - force_des, contact=1.0)
    with EpisodeLog(path, ArmGeometry(), metadata={}, attachments={}) as log:
        log.write(rows)
        return log.close("ok", "done")


def test_six_nonempty_pngs(tmp_path: Path) -> None:
    log = _write_log(tmp_path / "ep.mcap")
    paths = plot_paper_figures(log, tmp_path / "figs")
    assert [p.name for p in paths] == [name for name, _t, _d in FIGURES]
    assert [p.name for p in paths][0] == "fig1_trajectory.png"
    assert paths[-1].name == "fig6_network.png" and len(paths) == 6
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, p


def test_titles_follow_the_paper_captions() -> None:
    titles = [t for _n, t, _d in FIGURES]
    assert titles == [
        "Fig. 1. End-effector trajectory tracking",
        "Fig. 2. Force tracking error",
        "Fig. 3. Desired and actual force tracking",
        "Fig. 4. Joint trajectory with proposed controller",
        "Fig. 5. Joint velocity",
        "Fig. 6. Network output against the unknown torque u, and |W^|",  # not in the paper
    ]
