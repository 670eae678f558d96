"""Bad input: one line naming the parameter, exit code 2, no traceback, nothing written."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hfpc.cli import main

SRC = str(Path(__file__).resolve().parents[1] / "src")
ENV = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
"""Subprocesses run this checkout's code (``python -m hfpc``), never an ``hfpc`` from PATH."""

CASES = [
    (["--wall-stiffness", "abc"], "wall_stiffness must be a finite number"),
    (["--wall-stiffness", "nan"], "wall_stiffness must be a finite number"),
    (["--wall-stiffness", "inf"], "wall_stiffness must be a finite number"),
    (["--wall-stiffness", "-5"], "wall_stiffness must be a finite number > 0"),
    (["--wall-stiffness", "0"], "wall_stiffness must be a finite number > 0"),
    (["--duration", "0"], "duration must be a finite number > 0"),
    (["--duration", "1e-5"], "duration must be >= dt"),
    (["--dt", "0.02"], "dt must be a finite number >= 1e-06 and <= 0.01 [s], got 0.02"),
    (["--dt", "0.005", "--wall-stiffness", "1e6"], "wall_stiffness must be <= 1.136e+05 N/m at dt = 0.005 s"),
    (["--dt", "-0.001"], "dt must be a finite number >= 1e-06"),
    (["--controller", "pid"], "controller must be one of"),
    (["--plant", "gazebo"], "plant must be one of"),
    (["--integrator", "euler"], "integrator must be one of"),
    (["--seed", "1.5"], "seed must be an integer"),
    (["--seed", "-1"], "seed must be an integer in [0, 4294967295]"),
    (["--mass-scale", "0"], "mass_scale must be a finite number > 0"),
    (["--payload", "-1"], "payload must be a finite number >= 0"),
    (["--friction1", "-0.1"], "friction1 must be a finite number >= 0"),
    (["--n-centres", "0"], "n_centres must be an integer in [1, 10000]"),
    (["--x2-final", "0.9"], "reachable workspace"),
    (["--x2-start", "-0.7"], "reachable workspace"),
    (["--model", "no/such/model.xml"], "model must be an existing MJCF file"),
    (["--sensor-noise", "-1"], "sensor_noise must be a finite number >= 0"),
    (["--lam", "0"], "lam must be a finite number > 0"),
    (["--wall-stiffness", "1e400"], "wall_stiffness must be a finite number > 0 and <= 1e+07 [N/m], got inf"),
    (["--nominal-stiffness=-1e4"], "nominal_stiffness must be a finite number >= 1"),
    (["--kd=-inf"], "kd must be a finite number"),
    (["--singular-sigma", "-0.01"], "singular_sigma must be a finite number >= 0"),
    (["--dropout-start", "2", "--dropout-end", "1"], "dropout_end must be >= dropout_start = 2 s"),
    (["--spike-amplitude", "50"],
     "spike_period must be >= dt = 0.001 s when spike_amplitude is set, got 0.0"),
    (["--spike-amplitude", "nan", "--spike-period", "1"], "spike_amplitude must be a finite number"),
    (["--retract-distance", "-0.01"], "retract_distance must be a finite number >= 0"),
    (["--tau-limit", "abc"], "tau_limit must be a finite number >= 0 and <= 1e+08 [N m], got 'abc'"),
    (["--stiffness-step", "1e8"], "stiffness_step must be a finite number >= 0 and <= 1e+07 [N/m]"),
    (["--dt", "0.005", "--stiffness-step", "1e6"], "stiffness_step must be <= 1.136e+05 N/m at dt = 0.005 s"),
]


def _run(tmp_path: Path, argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    code = main(["run", "paper", "--out", str(tmp_path / "out"), "--no-plot", *argv])
    err = capsys.readouterr().err
    return code, err


@pytest.mark.parametrize(("argv", "message"), CASES, ids=[" ".join(c[0]) for c in CASES])
def test_bad_flag(tmp_path: Path, capsys: pytest.CaptureFixture[str], argv: list[str], message: str) -> None:
    code, err = _run(tmp_path, argv, capsys)
    assert code == 2
    assert message in err
    assert len(err.strip().splitlines()) == 1, err
    assert "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_unknown_preset(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", "papper", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 2 and "preset must be one of" in err and "'papper'" in err
    assert not (tmp_path / "out").exists()


def test_unknown_flag_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["run", "paper", "--wall-stifness", "1e4"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--wall-stifness" in err


def test_malformed_model(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body name='x'></worldbody></mujoco>")
    code, err = _run(tmp_path, ["--model", str(bad)], capsys)
    assert code == 2 and "bad.xml" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


def test_toml_unknown_key_and_malformed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "s.toml"
    f.write_text("wall_stiffnes = 2e4\n")
    code, err = _run(tmp_path, ["--scenario", str(f)], capsys)
    assert code == 2 and "unknown scenario parameter 'wall_stiffnes'" in err
    f.write_text("wall_stiffness = = 2\n")
    code, err = _run(tmp_path, ["--scenario", str(f)], capsys)
    assert code == 2 and "not valid TOML" in err and len(err.strip().splitlines()) == 1
    f.write_text('wall_stiffness = "stiff"\n')
    code, err = _run(tmp_path, ["--scenario", str(f)], capsys)
    assert code == 2 and "wall_stiffness must be a finite number" in err
    code, err = _run(tmp_path, ["--scenario", str(tmp_path / "missing.toml")], capsys)
    assert code == 2 and "scenario file not found" in err


def test_unwritable_out_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    afile = tmp_path / "afile"
    afile.write_text("")
    code = main(["run", "paper", "--out", str(afile / "sub"), "--no-plot"])
    err = capsys.readouterr().err
    assert code == 2 and "--out must be a writable folder" in err
    code = main(["run", "paper", "--out", "/proc/hfpc-test", "--no-plot"])  # read-only even for root
    err = capsys.readouterr().err
    assert code == 2 and "--out must be a writable folder" in err


def test_existing_log_refused_without_force(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    out.mkdir()
    log = out / "run.mcap"
    log.write_bytes(b"keep me")
    code = main(["run", "paper", "--out", str(out), "--name", "run", "--no-plot"])
    err = capsys.readouterr().err
    assert code == 2 and "already exists" in err and "--force" in err
    assert log.read_bytes() == b"keep me"


def test_no_traceback_from_subprocess(tmp_path: Path) -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "hfpc", "run", "paper", "--dt", "nan", "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=120, env=ENV,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip() == "hfpc: error: dt must be a finite number >= 1e-06 and <= 0.01 [s], got nan"
    assert not (tmp_path / "o").exists()


def _nothing_left(out: Path) -> None:
    assert not out.exists() or sorted(p.name for p in out.iterdir()) == [], list(out.iterdir())


def test_bad_input_leaves_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Model, TOML and workspace errors: exit 2, one line, no output folder created."""
    out = tmp_path / "out"
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><body name='x'></worldbody></mujoco>")
    nopair = tmp_path / "nopair.xml"
    nopair.write_text("<mujoco><worldbody><geom name='g' size='1 1 1' type='box'/></worldbody></mujoco>")
    toml = tmp_path / "s.toml"
    toml.write_text("x2_final = 0.95\n")
    nan_toml = tmp_path / "n.toml"
    nan_toml.write_text("wall_stiffness = nan\n")
    for argv, message in (
        (["--model", str(bad)], "cannot parse model file"),
        (["--model", str(nopair)], "does not exist in model file"),
        (["--scenario", str(toml)], "x2_final must keep the tip"),
        (["--scenario", str(nan_toml)],
         "wall_stiffness must be a finite number > 0 and <= 1e+07 [N/m], got nan"),
        (["--wall-x", "0.9", "--x2-final", "0.5"], "reachable workspace"),
    ):
        code = main(["run", "paper", "--out", str(out), "--name", "r", "--no-plot", *argv])
        err = capsys.readouterr().err
        assert code == 2 and message in err, (argv, err)
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
        assert not out.exists()


def test_existing_log_and_stale_part(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Refused without --force (nothing touched, no .part); --force really overwrites."""
    from hfpc.log.reader import read_metadata, read_states
    from hfpc.log.writer import part_path

    out = tmp_path / "out"
    out.mkdir()
    log = out / "run.mcap"
    log.write_bytes(b"keep me")
    argv = ["run", "paper", "--out", str(out), "--name", "run", "--no-plot", "--duration", "0.05"]
    assert main(argv) == 2
    assert log.read_bytes() == b"keep me" and sorted(p.name for p in out.iterdir()) == ["run.mcap"]
    capsys.readouterr()
    assert main([*argv, "--force"]) == 0
    assert not part_path(log).exists()
    assert read_metadata(log)["result"]["status"] == "completed"
    assert len(read_states(log)["t"]) == 50
    # a stale .part of a killed run, without the log: refused, left alone
    log.unlink()
    part_path(log).write_bytes(b"stale")
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--force" in err and ".part" in err and len(err.strip().splitlines()) == 1
    assert part_path(log).read_bytes() == b"stale" and not log.exists()
    assert main([*argv, "--force"]) == 0 and log.exists() and not part_path(log).exists()
