"""The paper's Figures 1-5 regenerate from a log file alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from helpers import make_command
from hfpc.log.scene import ArmGeometry
from hfpc.log.writer import EpisodeLog
from hfpc.sim.step import Step
from hfpc.view.plots import FIGURES, plot_paper_figures


def _write_log(path: Path, n: int = 300) -> Path:
    steps = []
    for k in range(n):
        t = k * 1e-3
        x2 = 0.5 * (1 - np.exp(-t))
        force = 20.0 + np.sin(50 * t)
        cmd = make_command(x_s1=0.61, x_s2=x2, F_s=20.0 * (1 - 0.5 * np.sin(t)))
        steps.append(Step(t, 0.2 + 0.1 * t, -1.0 + 0.2 * t, 0.1, 0.2, 0.61, x2, force, force, True,
                          0.0, 0.0, cmd))  # fmt: skip
    with EpisodeLog(path, ArmGeometry(), metadata={}, attachments={}) as log:
        log.write(steps)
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
