"""Sweeps: validation before running, identical tables serial / parallel / dask, files written."""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import pytest

from helpers import require_module
from hfpc.cli import main
from hfpc.errors import ConfigError
from hfpc.presets import LEARNING, preset
from hfpc.scenario import label
from hfpc.sim.sweep import (
    build_episodes,
    columns,
    make_axes,
    parse_controllers,
    parse_grid,
    parse_presets,
    run_sweep,
)

OVER = {"duration": 0.3}
"""The base scenario's overrides (``--set``): every preset at 0.3 s."""
BASE = preset("paper").with_overrides(OVER)
PAPER = ("paper",)
GRID = [("wall_stiffness", ["5e3", "2e4"]), ("mass_scale", ["0.8", "1.2"])]
CTRLS = ("paper", "raibert-craig")


def _read(path: Path) -> list[dict[str, str]]:
    with path.open() as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def serial(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("serial")
    res = run_sweep(OVER, GRID, PAPER, CTRLS, out=out, serial=True, quiet=True)
    assert res.n_failed == 0
    return out


def test_serial_sweep_writes_table_and_heatmap(serial: Path) -> None:
    rows = _read(serial / "results.csv")
    assert len(rows) == 2 * 2 * 2
    assert [(r["wall_stiffness"], r["mass_scale"], r["preset"], r["controller"]) for r in rows[:3]] == [
        ("5000.0", "0.8", "paper", "paper"), ("5000.0", "0.8", "paper", "raibert-craig"),
        ("5000.0", "1.2", "paper", "paper"),
    ]
    assert {"force_rms_late", "x2_rms", "contact_fraction", "tau_peak", "status", "zeta_max"} <= set(rows[0])
    assert all(r["status"] == "completed" and r["steps"] == "300" for r in rows)
    md = (serial / "results.md").read_text().splitlines()
    assert md[0].startswith("| wall_stiffness | mass_scale | preset | controller | tracking | status |")
    assert len(md) == 2 + 8
    png = (serial / "heatmap.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 5000
    # different grid points give different results: the grid reaches the episodes
    forces = {r["force_rms"] for r in rows if r["controller"] == "raibert-craig"}
    assert len(forces) == 4


def test_parallel_sweep_gives_the_identical_table(serial: Path, tmp_path: Path) -> None:
    res = run_sweep(OVER, GRID, PAPER, CTRLS, out=tmp_path, workers=2, quiet=True)
    assert res.n_failed == 0
    assert (tmp_path / "results.csv").read_text() == (serial / "results.csv").read_text()
    assert (tmp_path / "results.md").read_text() == (serial / "results.md").read_text()


def test_dask_sweep_gives_the_identical_table(serial: Path, tmp_path: Path) -> None:
    require_module("distributed", "--dask needs dask.distributed (extra 'test')")
    import distributed
    # the scheduler's HTTP server on a free loopback port: dashboard_address=None falls back to
    # port 8787, and when another run holds that port the retry leaks a socket (ResourceWarning)
    with distributed.LocalCluster(
        n_workers=2, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0"
    ) as cluster:
        res = run_sweep(OVER, GRID, PAPER, CTRLS, out=tmp_path, dask_address=cluster.scheduler_address,
                        quiet=True)
    assert res.n_failed == 0
    assert (tmp_path / "results.csv").read_text() == (serial / "results.csv").read_text()


def test_one_axis_sweep_and_mcap_logs(tmp_path: Path) -> None:
    res = run_sweep(
        {"duration": 0.1}, [("kd", ["150", "250"])], PAPER, ["model"], out=tmp_path, serial=True, mcap=True,
        quiet=True,
    )
    assert [r["kd"] for r in res.table] == [150.0, 250.0]
    assert (tmp_path / "heatmap.png").is_file()
    logs = sorted((tmp_path / "mcap").glob("*.mcap"))
    assert len(logs) == 2 and all(f.stat().st_size > 0 for f in logs)


def test_episodes_are_validated_and_ordered() -> None:
    """Grid points in row-major order, then presets, then controllers; ``learning`` is a
    preset (its deviations under every controller), no longer a controller label."""
    axes = make_axes(BASE, GRID)
    eps = build_episodes(OVER, axes, ("paper", "learning"), ("paper", "model"))
    assert [e.index for e in eps] == list(range(16))
    assert [(e.preset, e.controller) for e in eps[:4]] == [
        ("paper", "paper"), ("paper", "model"), ("learning", "paper"), ("learning", "model")
    ]
    assert eps[0].scenario.controller == "paper" and eps[0].scenario.gamma_w_dt == 0.0
    assert eps[1].scenario.controller == "model" and eps[1].scenario.gamma_w_dt == 0.0
    assert eps[2].scenario.controller == "paper" and eps[2].scenario.gamma_w_dt > 0.0  # learning
    assert eps[3].scenario.controller == "model" and eps[3].scenario.gamma_w_dt > 0.0
    for e in eps[2:4]:
        assert e.scenario.name == "learning"
        assert {k: getattr(e.scenario, k) for k in LEARNING} == LEARNING
    assert all(e.scenario.duration == 0.3 for e in eps)  # --set reaches every preset
    assert eps[-1].scenario.wall_stiffness == 2e4 and eps[-1].scenario.mass_scale == 1.2
    assert (eps[-1].preset, eps[-1].controller) == ("learning", "model")
    assert columns(axes)[:4] == ["wall_stiffness", "mass_scale", "preset", "controller"]
    assert label("wall_stiffness") == "wall_stiffness [N/m]"
    assert label("mass_scale") == "mass_scale [-]"


@pytest.mark.parametrize(
    ("grid", "msg"),
    [
        ([("wall_stifness", ["1e4"])], "unknown sweep parameter 'wall_stifness'; allowed: "),
        ([("wall_stiffness", ["abc"])],
         "wall_stiffness must be a finite number > 0 and <= 1e+07 [N/m], got 'abc'"),
        ([("wall_stiffness", ["-5"])], "wall_stiffness must be a finite number > 0"),
        ([("wall_stiffness", [])], "--grid wall_stiffness must list one or more values"),
        ([("seed", ["1.5"])], "seed must be an integer, got '1.5'"),
        ([("controller", ["paper"])], "--grid controller is not allowed"),
        ([("kd", ["1"]), ("kd", ["2"])], "--grid kd is given twice"),
        ([("wall_stiffness", ["1e4", "1e6"]), ("dt", ["0.005"])],
         "grid point wall_stiffness=1000000.0, dt=0.005 with paper/paper: wall_stiffness must be <="),
    ],
)
def test_bad_grid_is_refused_before_running(grid: list[tuple[str, list[str]]], msg: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(msg)) as info:
        run_sweep(OVER, grid, PAPER, ["paper"], serial=True, quiet=True)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("text", "msg"),
    [("wall_stiffness", "--grid must look like name=v1,v2"), ("kd=", "must list one or more"),
     ("kd=1,,2", "must list one or more")],
)
def test_parse_grid_errors(text: str, msg: str) -> None:
    with pytest.raises(ConfigError, match=msg):
        parse_grid(text)
    assert parse_grid("wall-stiffness=1e4, 2e4") == ("wall_stiffness", ["1e4", "2e4"])


def test_parse_controllers_and_presets() -> None:
    assert parse_controllers("paper,raibert-craig,model") == ("paper", "raibert-craig", "model")
    for bad, msg in (("pid", "--controllers must list names from"), ("", "must list one or more"),
                     ("paper,paper", "twice"), ("paper,learning", "got 'learning'")):  # learning: a preset
        with pytest.raises(ConfigError, match=msg):
            parse_controllers(bad)
    assert parse_presets("paper,learning") == ("paper", "learning")
    for bad, msg in (("nope", "--preset must list names from learning, paper, redundant, got 'nope'"),
                     ("", "must list one or more"), ("paper,paper", "twice"), ("model", "got 'model'")):
        with pytest.raises(ConfigError, match=msg) as info:
            parse_presets(bad)
        assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("argv", "msg"),
    [
        (["--grid", "bogus=1,2"], "unknown sweep parameter 'bogus'"),
        (["--grid", "mass_scale=0.8,x"], "mass_scale must be a finite number > 0 and <= 100, got 'x'"),
        (["--grid", "mass_scale="], "--grid mass_scale must list one or more"),
        (["--controllers", "paper,pid"], "--controllers must list names from"),
        (["--controllers", "learning"], "--controllers must list names from paper, model"),
        (["--set", "wall_stiffness=-1"], "wall_stiffness must be a finite number > 0"),
        (["--workers", "0"], "--workers must be an integer >= 1"),
        (["--preset", "nope"], "--preset must list names from learning, paper, redundant, got 'nope'"),
        (["--preset", "paper,model"],
         "--preset must list names from learning, paper, redundant, got 'model'"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(
    argv: list[str], msg: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "sw"
    code = main(["sweep", "--out", str(out), "--duration", "0.1", *argv])
    err = capsys.readouterr().err
    assert code == 2
    assert msg in err and err.count("\n") == 1, err
    assert not out.exists()  # nothing ran, nothing written


def test_cli_sweep_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["sweep", "--grid", "wall_stiffness=5e3,1e4", "--controllers", "model", "--serial",
                 "--duration", "0.1", "--set", "disturbance=0", "--out", str(tmp_path), "--quiet"])
    assert code == 0
    assert "2 episodes serially; 0 did not complete" in capsys.readouterr().out
    rows = _read(tmp_path / "results.csv")
    assert [r["wall_stiffness"] for r in rows] == ["5000.0", "10000.0"]
    assert all(math.isfinite(float(r["force_rms"])) for r in rows)


def test_cli_sweep_presets_times_controllers(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """--preset paper,learning --controllers paper,model: four episodes per grid point, in
    preset-then-controller order, with a preset column; the learning preset's deviations
    reach its episodes (different results than paper's under the same controller)."""
    code = main(["sweep", "--grid", "wall_stiffness=5e3,2e4", "--preset", "paper,learning",
                 "--controllers", "paper,model", "--serial", "--duration", "0.2", "--out", str(tmp_path),
                 "--quiet"])  # fmt: skip
    out = capsys.readouterr().out
    assert code == 0, out
    assert "8 episodes serially; 0 did not complete" in out
    rows = _read(tmp_path / "results.csv")
    assert list(rows[0])[:3] == ["wall_stiffness", "preset", "controller"]
    assert [(r["wall_stiffness"], r["preset"], r["controller"]) for r in rows] == [
        (k, p, c) for k in ("5000.0", "20000.0") for p in ("paper", "learning") for c in ("paper", "model")
    ]
    assert all(r["status"] == "completed" and r["steps"] == "200" for r in rows)
    by = {(r["wall_stiffness"], r["preset"], r["controller"]): r["force_rms"] for r in rows}
    assert by[("5000.0", "paper", "paper")] != by[("5000.0", "learning", "paper")]
    md = (tmp_path / "results.md").read_text().splitlines()
    assert md[0].startswith("| wall_stiffness | preset | controller | tracking | status |")
    assert len(md) == 2 + 8
    assert (tmp_path / "heatmap.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
