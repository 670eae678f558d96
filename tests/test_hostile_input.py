"""Unbounded values, hostile files and careless flags: each refused in one line with exit 2
before anything runs, quickly, leaving nothing behind; and the messages that say what
actually happens."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from hfpc.errors import ConfigError
from hfpc.presets import preset
from hfpc.sim.build import make_sim
from hfpc.sim.episode import run_episode
from hfpc.sim.stepper import P_FAULTS, P_PERIOD, P_SPIKE, PS_NEXT_SPIKE, plant_size, plant_state_size, sense
from rel_helpers import HANG_S, assert_refused, hfpc, inproc

QUICK = ("--duration", "0.05", "--no-plot")


@pytest.fixture(autouse=True)
def _in_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)


def _nothing_left(tmp_path: Path, keep: tuple[str, ...] = ()) -> None:
    assert sorted(p.name for p in tmp_path.iterdir() if p.name not in keep) == []


# -- bounds and the resource check ------------------------------------------------------------

@pytest.mark.parametrize("flags", [
    ("--dt", "1e-9", "--duration", "15"),          # 1.5e10 steps
    ("--dt", "1e-5", "--duration", "3600"),        # 3.6e8 steps, beyond MAX_STEPS
    ("--duration", "1.7976931348623157e308"),
    ("--duration", "1e999"),
    ("--n-centres", "1" + "0" * 400),
    ("--n-centres", "1e300"),
    ("--centre-range", "1.7e308"),
    ("--sigma", "1e308"),
    ("--seed", "99999999999999999999999"),
    ("--spike-amplitude", "5", "--spike-period", "1e-9"),
    ("--spike-amplitude", "5", "--spike-period", "5e-324"),
])
def test_unbounded_values_refused_fast(tmp_path: Path, flags: tuple[str, ...]) -> None:
    t0 = time.monotonic()
    r = inproc("run", "paper", "--out", "o", "--no-plot", *flags)
    assert_refused(r)
    assert time.monotonic() - t0 < HANG_S
    _nothing_left(tmp_path)


def test_fault_period_below_dt_returns_within_seconds(tmp_path: Path) -> None:
    """As a user runs it: a subprocess, timed."""
    t0 = time.monotonic()
    r = hfpc("run", "paper", "--spike-amplitude", "5", "--spike-period", "1e-7", "--out", "o", "--no-plot",
             cwd=tmp_path, timeout=2 * HANG_S)
    assert_refused(r)
    assert "spike_period" in r.err
    assert time.monotonic() - t0 < HANG_S
    _nothing_left(tmp_path)


def _spike_reader(P: np.ndarray, PS: np.ndarray) -> Callable[[float], float]:
    """The force reading the compiled step's sensor gives at t [s] for a true 0 N (the fault
    schedule in P, its state in PS)."""
    def read(t: float) -> float:
        return float(sense(P, PS, t, 0.0, 0.0)[0])
    return read


def test_spike_schedule_cannot_loop_for_ever() -> None:
    """The sensor computes the next spike in one step: a period below the spacing of floats
    near t (which a loop adding the period would never pass) fires once per step, its next
    spike after t and no later than the next step. (The scenario refuses such a period: the
    schedule is set directly, as a caller of the compiled step could.)"""
    P, PS = np.zeros(plant_size(2)), np.zeros(plant_state_size(2))
    P[P_FAULTS], P[P_SPIKE], P[P_PERIOD] = 1.0, 1.0, 1e-20
    PS[PS_NEXT_SPIKE] = 1e-20  # as the plant's blocks start it: one period
    read = _spike_reader(P, PS)
    assert read(1000.0) == 1.0
    assert 1000.0 < PS[PS_NEXT_SPIKE] <= 1000.001
    assert read(1000.001) == 1.0
    assert 1000.001 < PS[PS_NEXT_SPIKE] <= 1000.002


def test_spike_schedule_unchanged() -> None:
    s = preset("paper").with_overrides({"spike_amplitude": 5.0, "spike_period": 0.25})
    blob = make_sim(s).blob
    read = _spike_reader(blob["P"].copy(), blob["PS"].copy())
    hits = [k for k in range(2000) if read(k * 1e-3) == 5.0]
    assert hits == [250, 500, 750, 1000, 1250, 1500, 1750]


def test_record_memory_checked_before_start() -> None:
    s = preset("paper").with_overrides({"duration": 3600.0, "dt": 1e-4})  # 3.6e7 steps
    t0 = time.monotonic()
    with pytest.raises(ConfigError, match="record=True would keep about"):
        run_episode(s, record=True)
    assert time.monotonic() - t0 < HANG_S


def test_step_count_is_part_of_scenario_validation() -> None:
    with pytest.raises(ConfigError, match="physics steps"):
        preset("paper").with_overrides({"duration": 3600.0, "dt": 1e-6})


# -- --scenario files -------------------------------------------------------------------------

def test_scenario_directory_dev_zero_and_huge_file(tmp_path: Path) -> None:
    (tmp_path / "adir").mkdir()
    huge = tmp_path / "huge.toml"
    with open(huge, "wb") as f:
        f.truncate(4 * 1024**3)  # sparse: 4 GiB that would take minutes to read
    fifo = tmp_path / "fifo.toml"
    os.mkfifo(fifo)
    for target in ("adir", "/dev/zero", str(huge), str(fifo), "missing.toml"):
        t0 = time.monotonic()
        r = inproc("run", "paper", "--scenario", target, "--out", "o", *QUICK)
        assert_refused(r)
        assert "scenario file" in r.err
        assert time.monotonic() - t0 < HANG_S
    _nothing_left(tmp_path, keep=("adir", "huge.toml", "fifo.toml"))


@pytest.mark.parametrize("text", ["duration = [1, 2]", "preset = 5", "x = \"\"\"", "[a]\nb = 1",
                                  "duration = 1e999999", "seed = 99999999999999999999",
                                  "duration = 1979-05-27T07:32:00Z", "a = " + "[" * 5000 + "]" * 5000])
def test_scenario_bad_values(tmp_path: Path, text: str) -> None:
    (tmp_path / "s.toml").write_text(text)
    r = inproc("run", "paper", "--scenario", "s.toml", "--out", "o", *QUICK)
    assert_refused(r)
    _nothing_left(tmp_path, keep=("s.toml",))


# -- names and paths --------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["", " ", "a" * 201, "a" * 250, "é" * 150, "a/b", ".", "..", ".hidden"])
def test_bad_names_refused(tmp_path: Path, name: str) -> None:
    r = inproc("run", "paper", "--name", name, "--out", "o", *QUICK)
    assert_refused(r)
    assert "--name" in r.err
    _nothing_left(tmp_path)


def test_long_name_that_fits_runs(tmp_path: Path) -> None:
    r = inproc("run", "paper", "--name", "a" * 200, "--out", "o", *QUICK)
    assert r.code == 0, r.err
    assert (tmp_path / "o" / ("a" * 200 + ".mcap")).exists()


@pytest.mark.parametrize("out", ["x" * 300, "a/" * 1600, "o\x00x"])
def test_bad_out_refused(tmp_path: Path, out: str) -> None:
    assert_refused(inproc("run", "paper", "--out", out, *QUICK))
    _nothing_left(tmp_path)


# -- nothing left behind ----------------------------------------------------------------------

def test_bad_model_leaves_no_mujoco_log(tmp_path: Path) -> None:
    (tmp_path / "noext").write_text("<mujoco/>")
    (tmp_path / "bad.xml").write_text("<mujoco><worldbody>")
    for model in ("noext", "bad.xml", "/etc/hostname"):
        r = hfpc("run", "paper", "--model", model, "--out", "o", "--duration", "0.05", cwd=tmp_path)
        assert_refused(r)
        assert r.out == ""
    _nothing_left(tmp_path, keep=("noext", "bad.xml"))


@pytest.mark.parametrize("flags", [("--lam", "-1"), ("--rate", "1e-9"), ("--model", "nope.xml"),
                                   ("--port", "1"), ("--mp4", "x.mp4")])
def test_refused_run_makes_no_folder(tmp_path: Path, flags: tuple[str, ...]) -> None:
    assert_refused(inproc("run", "paper", "--out", "deep/er/out", *QUICK, *flags))
    _nothing_left(tmp_path)


@pytest.mark.parametrize("flags", [("--grid", "lam=-1"), ("--dask", "nonsense"), ("--workers", "0"),
                                   ("--grid", "mass_scale=" + ",".join(["1"] * 10_001))])
def test_refused_sweep_makes_no_folder(tmp_path: Path, flags: tuple[str, ...]) -> None:
    assert_refused(inproc("sweep", "--out", "deep/er/sw", "--mcap", "--duration", "0.05", *flags))
    _nothing_left(tmp_path)


@pytest.mark.slow  # the dask client waits 10 s for a scheduler
def test_unreachable_dask_makes_no_folder(tmp_path: Path) -> None:
    r = inproc("sweep", "--out", "deep/sw", "--mcap", "--duration", "0.05", "--dask", "tcp://127.0.0.1:9")
    assert_refused(r)
    assert "cannot reach a scheduler" in r.err
    _nothing_left(tmp_path)


# -- messages and exit codes ------------------------------------------------------------------

def test_empty_name_refused_not_defaulted(tmp_path: Path) -> None:
    r = inproc("run", "paper", "--name", "", "--out", "o", *QUICK)
    assert_refused(r)
    assert "--name" in r.err


def test_stale_part_names_force(tmp_path: Path) -> None:
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "x.mcap.part").write_bytes(b"\x89MCAP0\r\n")
    r = inproc("run", "paper", "--name", "x", "--out", "o", *QUICK)
    assert_refused(r)
    assert "--force" in r.err and "overwrite=True" not in r.err
    assert inproc("run", "paper", "--name", "x", "--out", "o", "--force", *QUICK).code == 0


def test_short_episode_says_no_late_window(tmp_path: Path) -> None:
    r = inproc("run", "paper", "--name", "s", "--out", "o", "--duration", "1", "--no-plot")
    assert r.code == 0
    assert "nan" not in r.out
    assert r.out.count("no late window") == 2


def test_workers_above_core_count_capped_with_a_note(tmp_path: Path) -> None:
    cores = os.cpu_count() or 1
    r = inproc("sweep", "--grid", f"mass_scale={','.join(['1'] * (cores + 2))}", "--duration", "0.05",
               "--workers", str(cores + 50), "--out", "sw", "--quiet")
    assert r.code == 0, r.err
    assert f"--workers {cores + 50} is more than the {cores} cores" in r.out
    assert f"on {cores} process" in r.out


@pytest.mark.parametrize("rate", ["1e-9", "0.001", "0", "-1", "nan", "1e300"])
def test_tiny_rate_refused_before_anything_runs(tmp_path: Path, rate: str) -> None:
    t0 = time.monotonic()
    r = inproc("run", "paper", "--rate", rate, "--out", "o", *QUICK)
    assert_refused(r)
    assert "--rate" in r.err and r.out == ""
    assert time.monotonic() - t0 < HANG_S
    _nothing_left(tmp_path)


@pytest.mark.parametrize("address", ["nonsense", "tcp://", "tcp://host:99999", "::::", "tcp://a b:1",
                                     "http://x:1", "", "tcp://[zz]:1"])
def test_malformed_dask_address_refused(tmp_path: Path, address: str) -> None:
    r = inproc("sweep", "--dask", address, "--duration", "0.05", "--out", "sw")
    assert_refused(r)
    assert "--dask" in r.err
    _nothing_left(tmp_path)


@pytest.mark.parametrize("flags", [("--name", "\udcff\udcfe"), ("--out", "o\udcff"),
                                   ("--model", "\udcff.xml"), ("--scenario", "\udcff.toml"),
                                   ("--wall-x", "\udcff")])
def test_undecodable_bytes_in_arguments(tmp_path: Path, flags: tuple[str, ...]) -> None:
    """Bytes that are not UTF-8 (a file name from another system): run or refuse, no traceback;
    the log's metadata keeps them escaped."""
    r = hfpc("run", "paper", "--duration", "0.05", "--no-plot", "--out", "o", *flags, cwd=tmp_path)
    assert r.code in (0, 2), r.err
    assert "Traceback" not in r.err
    if r.code == 2:
        assert len(r.err_lines) == 1
        _nothing_left(tmp_path)


def test_stdout_closed_early(tmp_path: Path) -> None:
    """``hfpc run ... | head -1``: the reader goes away; no BrokenPipeError traceback."""
    import subprocess

    from rel_helpers import cmd, env

    p = subprocess.Popen(cmd("run", "paper", "--duration", "0.2", "--out", "o", "--name", "p"), cwd=tmp_path,
                         env=env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert p.stdout is not None and p.stderr is not None
    p.stdout.close()  # nobody reads what hfpc prints
    err = p.stderr.read().decode(errors="replace")
    p.stderr.close()
    assert p.wait(timeout=120) in (0, 1)
    assert "Traceback" not in err and "BrokenPipe" not in err, err
