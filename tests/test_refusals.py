"""What used to end in a traceback, a hang or a late failure is a one-line refusal before any
work: a stdout that cannot be written, a signal while the modules load, a log name that is a
folder, values whose arithmetic breaks (each value at each end of its bounds runs to a
one-line verdict), an MJCF that includes a FIFO, a NUL byte in an API path."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import warnings
from pathlib import Path

import pytest

from hfpc.errors import HfpcError
from hfpc.presets import preset
from hfpc.scenario import FIELDS, PARAMS
from hfpc.sim.episode import run_episode
from rel_helpers import Ran, assert_refused, cmd, env, inproc

QUICK = ("--duration", "0.05", "--no-plot")


def _nothing_in(folder: Path, keep: tuple[str, ...] = ()) -> None:
    assert sorted(p.name for p in folder.iterdir() if p.name not in keep) == []


# --- stdout -----------------------------------------------------------------------------------

def _to_full(tmp_path: Path, *args: str) -> Ran:
    with open("/dev/full", "w") as full:
        p = subprocess.run(cmd(*args), cwd=tmp_path, env=env(), stdout=full, stderr=subprocess.PIPE,
                           text=True, timeout=120)
    return Ran(p.returncode, "", p.stderr)


@pytest.mark.parametrize("command", [("run", "paper", *QUICK, "--out", "o"),
                                     ("sweep", "--grid", "kd=150,250", "--serial", "--duration", "0.02",
                                      "--out", "o")])
def test_a_full_stdout_is_refused_before_any_work(tmp_path: Path, command: tuple[str, ...]) -> None:
    """``hfpc run paper > /dev/full``: the first line of the report is flushed before the
    work, so its failure is a refusal: exit 2, one line, nothing written."""
    r = _to_full(tmp_path, *command)
    assert_refused(r)
    assert "stdout must be writable" in r.err and "No space left on device" in r.err, r.err
    _nothing_in(tmp_path)


def test_a_full_stdout_after_the_work_is_one_line(tmp_path: Path) -> None:
    r = _to_full(tmp_path, "params")
    assert r.code == 1 and len(r.err_lines) == 1 and "Traceback" not in r.err, r.err
    assert "cannot write the report to stdout" in r.err


# --- a signal while the modules load ---------------------------------------------------------

SIGNAL_AT_IMPORT = """
import os, sys

class _SignalAtImport:
    # sends the signal as the module named in HFPC_TEST_SIGNAL_AT starts to load
    def find_spec(self, name, path=None, target=None):
        if name == os.environ["HFPC_TEST_SIGNAL_AT"]:
            sys.meta_path.remove(self)
            os.kill(os.getpid(), int(os.environ["HFPC_TEST_SIGNAL"]))
        return None

sys.meta_path.insert(0, _SignalAtImport())
"""


@pytest.mark.parametrize(("module", "sig"), [
    ("numpy", signal.SIGINT), ("mujoco", signal.SIGINT), ("pinocchio", signal.SIGINT),
    ("hfpc.cli.run", signal.SIGINT), ("foxglove", signal.SIGTERM),
])
def test_a_signal_while_the_modules_load_is_one_line(tmp_path: Path, module: str, sig: int) -> None:
    """Ctrl-C (or SIGTERM) in the first half second, while ``hfpc run`` loads its modules:
    exit 130 (143), its one line, no traceback, nothing written. The signal is sent by an
    import hook as the named module starts to load, so it lands there on any machine."""
    site = tmp_path / "site"
    site.mkdir()
    (site / "sitecustomize.py").write_text(SIGNAL_AT_IMPORT)
    e = env()
    e.update(PYTHONPATH=f"{site}{os.pathsep}{e['PYTHONPATH']}", HFPC_TEST_SIGNAL_AT=module,
             HFPC_TEST_SIGNAL=str(int(sig)))
    work = tmp_path / "work"
    work.mkdir()
    p = subprocess.run(cmd("run", "paper", *QUICK, "--out", "o"), cwd=work, env=e, capture_output=True,
                       text=True, timeout=120)
    line = "hfpc: interrupted" if sig == signal.SIGINT else "hfpc: terminated (SIGTERM)"
    assert (p.returncode, p.stderr) == (128 + sig, line + "\n"), (p.returncode, p.stderr)
    assert p.stdout == ""
    _nothing_in(work)


# --- names and values ------------------------------------------------------------------------

def test_force_with_a_log_name_that_is_a_folder_is_refused_before_the_episode(tmp_path: Path) -> None:
    out = tmp_path / "o"
    (out / "x.mcap").mkdir(parents=True)
    (out / "x.mcap" / "inside").write_text("kept")
    r = inproc("run", "paper", "--out", str(out), "--name", "x", "--force", *QUICK)
    assert_refused(r)
    assert "a folder" in r.err and r.out == "", r.err
    assert sorted(p.name for p in out.iterdir()) == ["x.mcap"] and (out / "x.mcap" / "inside").exists()


BREAKING = [
    ("--x2-tau", "1e-300", "x2_tau must be a finite number >= 1e-06"),
    ("--sigma", "5e-324", "sigma must be a finite number >= 1e-06"),
    ("--rbf-width", "1e-160", "rbf_width must be a finite number >= 1e-06 and <= 1e+06 [spacings] or 0"),
    ("--rbf-scale-force", "5e-324", "rbf_scale_force must be a finite number >= 1e-06 and <= 1e+09 [N] or 0"),
]


@pytest.mark.parametrize(("flag", "value", "bound"), BREAKING)
def test_values_whose_arithmetic_breaks_are_refused_naming_the_bound(tmp_path: Path, flag: str, value: str,
                                                                     bound: str) -> None:
    """``--x2-tau 1e-300`` ended in ZeroDivisionError at the first step, ``--sigma 5e-324`` in
    numpy overflow warnings: refused, naming the bound that ``hfpc params`` states."""
    r = inproc("run", "paper", "--out", str(tmp_path / "o"), flag, value, *QUICK)
    assert_refused(r)
    assert bound in r.err, r.err
    assert "Warning" not in r.err
    params = inproc("params").out
    name = flag.removeprefix("--").replace("-", "_")
    row = next(line for line in params.splitlines() if line.startswith(f"| `{name}` "))
    assert "1e-06" in row, row


def _ends(name: str) -> list[float]:
    """The smallest and the largest value the bounds of a float field allow."""
    p = PARAMS[name]
    assert p.lo is not None and p.hi is not None, name
    low = math.nextafter(p.lo, math.inf) if p.gt else p.lo
    values = [low, p.hi]
    if p.or_zero:
        values.append(0.0)
    if low == 0.0:
        values.append(5e-324)  # the smallest positive number, where a divisor breaks
    return values


FLOATS = [name for name, f in FIELDS.items() if f.type == "float" and PARAMS[name].lo is not None]


@pytest.mark.parametrize("name", FLOATS)
def test_every_value_at_the_ends_of_its_bounds_runs_to_a_one_line_verdict(name: str) -> None:
    """Each float parameter at each end of its bounds, alone (the paper preset otherwise, 10
    steps, the network's controller and the baseline): refused as a scenario (a cross-field
    rule), or run to "completed" or "diverged" with a reason; never an exception inside the
    episode (status "error") and never a numpy warning."""
    controller = "raibert-craig" if name.startswith("rc_") else "paper"
    for value in _ends(name):
        try:
            s = preset("paper").with_overrides({name: value, "duration": 0.01, "controller": controller})
        except HfpcError:
            continue  # e.g. wall_stiffness 1e7 with dt = 1 ms: refused before anything runs
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            r = run_episode(s, record=False)
        assert r.metrics.status in ("completed", "diverged"), (name, value, r.metrics.reason)


# --- model files ------------------------------------------------------------------------------

def _scene_including(tmp_path: Path, what: str) -> Path:
    """A copy of the shipped scene whose <include> names ``what`` instead of the arm."""
    from hfpc.model.files import SCENE

    text = SCENE.read_text()
    assert '<include file="arm.xml"/>' in text
    scene = tmp_path / "scene.xml"
    scene.write_text(text.replace('<include file="arm.xml"/>', f'<include file="{what}"/>'))
    return scene


def test_an_mjcf_that_includes_a_fifo_is_refused_at_once(tmp_path: Path) -> None:
    """MuJoCo would block for ever opening it (a subprocess, so the old hang is a timeout)."""
    os.mkfifo(tmp_path / "fifo.xml")
    r = _run_model(tmp_path, _scene_including(tmp_path, "fifo.xml"))
    assert_refused(r)
    assert "must be a regular file" in r.err and "a FIFO" in r.err, r.err
    _nothing_in(tmp_path, keep=("fifo.xml", "scene.xml"))


def _run_model(tmp_path: Path, scene: Path) -> Ran:
    """``hfpc run --model SCENE`` in a subprocess: MuJoCo would block on a FIFO or read a
    device for ever, so a regression is a timeout, never a hung suite."""
    p = subprocess.run(cmd("run", "paper", "--model", str(scene), *QUICK, "--out", "o"), cwd=tmp_path,
                       env=env(), capture_output=True, text=True, timeout=60)
    return Ran(p.returncode, p.stdout, p.stderr)


@pytest.mark.parametrize("what", ["/dev/zero", "adir"])
def test_an_mjcf_that_includes_a_device_or_a_folder_is_refused(tmp_path: Path, what: str) -> None:
    (tmp_path / "adir").mkdir()
    r = _run_model(tmp_path, _scene_including(tmp_path, what))
    assert_refused(r)
    assert "must be a regular file" in r.err, r.err


def test_a_mesh_that_is_a_fifo_is_refused(tmp_path: Path) -> None:
    from hfpc.model.files import SCENE

    os.mkfifo(tmp_path / "m.stl")
    (tmp_path / "arm.xml").write_text((SCENE.parent / "arm.xml").read_text())
    mesh = '<asset><mesh name="m" file="m.stl"/></asset>\n<worldbody>'
    (tmp_path / "scene.xml").write_text(SCENE.read_text().replace("<worldbody>", mesh, 1))
    r = _run_model(tmp_path, tmp_path / "scene.xml")
    assert_refused(r)
    assert "<mesh file='m.stl'>" in r.err and "a FIFO" in r.err, r.err
