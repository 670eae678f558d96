"""Each figure plots the log's own series, signs included (read back from the matplotlib lines)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from helpers import GEOM, record_series, synthetic_rows
from hfpc.log.reader import read_states
from hfpc.log.writer import EpisodeLog
from hfpc.view.plots import FIGURES, draw_figures, plot_paper_figures, plot_states


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("fig") / "synthetic.mcap"
    with EpisodeLog(path, GEOM, metadata={}, attachments={}) as log:
        log.write(synthetic_rows(400, seed=3))
        log.close("completed", "test")
    return path


def lines(fig) -> list[np.ndarray]:  # type: ignore[no-untyped-def]
    """(x, y) data of every data line of every axes, in drawing order (axhline excluded)."""
    out = []
    for ax in fig.axes:
        for line in ax.get_lines():
            xy = np.asarray(line.get_xydata())
            if len(xy) > 2:
                out.append(xy)
    return out


def test_each_figure_plots_the_logged_series(log: Path) -> None:
    s = read_states(log)
    t = s["t"]
    expected = {
        "fig1_trajectory.png": [s["x"][:, 1], s["x_des"][:, 1], s["x"][:, 0], s["x_des"][:, 0]],
        "fig2_force_error.png": [s["force"] - s["force_des"]],
        "fig3_force.png": [s["force"], s["force_des"]],
        "fig4_joint_trajectory.png": [s["q"][:, 0], s["q"][:, 1]],
        "fig5_joint_velocity.png": [s["qd"][:, 0], s["qd"][:, 1]],
        "fig6_network.png": [s["unknown_torque"][:, 0], s["nn_out"][:, 0], s["unknown_torque"][:, 1],
                             s["nn_out"][:, 1], s["w_norm"]],
    }
    drawn = dict(draw_figures(s))
    assert list(drawn) == [name for name, _title, _draw in FIGURES] == list(expected)
    for name, ys in expected.items():
        got = lines(drawn[name])
        assert len(got) == len(ys), name
        for xy, y in zip(got, ys, strict=True):
            np.testing.assert_array_equal(xy[:, 0], t, err_msg=name)
            np.testing.assert_array_equal(xy[:, 1], y, err_msg=name)


def test_force_error_is_force_minus_reference(log: Path) -> None:
    """Fig. 2 plots F - F_s: positive when the arm pushes harder than asked."""
    s = read_states(log)
    fig = dict(draw_figures(s))["fig2_force_error.png"]
    y = lines(fig)[0][:, 1]
    harder = s["force"] > s["force_des"]
    assert harder.any() and (~harder).any()
    assert np.all(y[harder] > 0) and np.all(y[~harder] <= 0)
    np.testing.assert_array_equal(y, s["force_error"])  # the logged field, computed by the writer


def test_plot_writes_the_pngs(log: Path, tmp_path: Path) -> None:
    paths = plot_paper_figures(log, tmp_path / "figs")
    assert [p.name for p in paths] == [name for name, _t, _d in FIGURES]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000


def test_figures_from_the_kept_rows_equal_those_from_the_log(log: Path, tmp_path: Path) -> None:
    """``hfpc run`` draws from the rows the episode kept, ``hfpc plot`` from its log: the same
    values give the same PNGs, byte for byte."""
    from_log = plot_paper_figures(log, tmp_path / "log")
    from_rows = plot_states(record_series(read_states(log)), tmp_path / "rows")
    for a, b in zip(from_rows, from_log, strict=True):
        assert a.name == b.name and a.read_bytes() == b.read_bytes(), a.name
