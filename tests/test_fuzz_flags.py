"""Random strings and numbers to every flag of ``run``, ``plot`` and ``sweep`` and to TOML
values: the exit code is 0, 1 (only for an episode that diverged, with its reason) or 2;
never a traceback, an exception inside an episode or a warning; at most one stderr line
for exit 2; nothing left in the output folder or the current folder after a refusal.

In-process through hfpc.cli.main (a refusal takes about 2 ms, a 10-step episode about
35 ms). HFPC_FUZZ_EXAMPLES sets the examples per flag (default 24).
"""

from __future__ import annotations

import csv
import json
import math
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from hfpc.cli import build_parser
from hfpc.scenario import PARAMS
from hfpc.sim.sweep import check_dask_address
from rel_helpers import Ran, inproc

EXAMPLES = int(os.environ.get("HFPC_FUZZ_EXAMPLES", "24"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def _flags(command: str) -> list[str]:
    """Every value-taking option of a subcommand, read from the parser itself."""
    parser = build_parser()
    sub = next(a for a in parser._actions if type(a).__name__ == "_SubParsersAction")
    return [a.option_strings[0] for a in sub.choices[command]._actions  # type: ignore[attr-defined]
            if a.option_strings and type(a).__name__ in ("_StoreAction", "_AppendAction")]


SPECIAL = ["", " ", "-", "--", "0", "-0", "-1", "1e308", "-1e308", "1e-320", "nan", "inf", "-inf", "1_000",
           " 1", "0x10", "1e", "true", "false", "paper", "mujoco", "RK4", ".", "a" * 300, "\t", "é",
           "9" * 5000, "1" + "0" * 400, "/dev/zero", "/dev/null", "/proc/self/mem", "/etc/passwd"]
VALUES = st.one_of(
    st.text(alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=30),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.floats(min_value=-1e4, max_value=1e4).map(repr),
    st.integers(min_value=-(10**25), max_value=10**25).map(str),
    st.sampled_from(SPECIAL),
)
PATH_FLAGS = ("--out", "--name", "--mp4")


@contextmanager
def _cwd() -> Iterator[Path]:
    """A fresh, empty current folder for one example."""
    old = os.getcwd()
    with tempfile.TemporaryDirectory() as d:
        os.chdir(d)
        try:
            yield Path(d)
        finally:
            os.chdir(old)


def _check(r: Ran, here: Path, before: set[str]) -> None:
    """Exit 0 with nothing on stderr (a warning is a line there); 1 only for episodes that
    diverged, each with its one-line reason (an exception inside an episode, status "error",
    is an internal error, not a verdict); 2 with at most one line and nothing left behind."""
    assert r.code in (0, 1, 2), (r.code, r.err)
    assert "Traceback" not in r.err, r.err
    assert "MUJOCO_LOG.TXT" not in {p.name for p in here.iterdir()}
    if r.code == 0:
        assert r.err_lines == [], r.err
    if r.code == 1:
        tables = list(here.rglob("results.csv"))
        if tables:  # a sweep: exit 1 when an episode did not complete, the table says why
            assert r.err_lines == [], r.err
            with open(tables[0], newline="") as f:
                rows = list(csv.DictReader(f))
            reasons = [row["reason"] for row in rows]
            assert {row["status"] for row in rows} <= {"completed", "diverged"}, reasons
        else:
            assert len(r.err_lines) == 1 and r.err_lines[0].startswith("hfpc: episode diverged: "), r.err
    if r.code == 2:
        assert len(r.err_lines) <= 1, r.err
        assert {p.name for p in here.iterdir()} == before, (r.err, sorted(p.name for p in here.iterdir()))


def _as_float(text: str) -> float | None:
    try:
        v = float(text)
    except (ValueError, OverflowError):
        return None
    return v if math.isfinite(v) else None


def _writes_outside(flag: str, value: str) -> bool:
    """A path value that could create files outside the example's folder."""
    return flag in PATH_FLAGS and (value.startswith("/") or ".." in value or value.startswith("~"))


def _long(flag: str, value: str) -> bool:
    """A value hfpc would accept that makes the example slow (a long episode, slow pacing)."""
    v = _as_float(value.strip().replace("_", "")) if value.strip() else None
    if v is None:
        return False
    if flag == "--duration":
        return 0.05 < v <= 3600
    if flag == "--rate":
        return 0.01 <= v < 0.5
    return False


RUN = ("run", "paper", "--duration", "0.01", "--no-plot", "--out", "out", "--name", "n")


@pytest.mark.parametrize("flag", _flags("run"))
@FUZZ
@given(value=VALUES)
@example(value="5e-324")  # the smallest positive number and a tiny normal one: every flag
@example(value="1e-300")  # that takes a divisor, a width or a time constant meets them
def test_run_flag(flag: str, value: str) -> None:
    assume(not _writes_outside(flag, value) and not _long(flag, value))
    with _cwd() as here:
        _check(inproc(*RUN, f"{flag}={value}"), here, set())


@pytest.mark.parametrize("flag", _flags("sweep"))
@FUZZ
@given(value=VALUES)
def test_sweep_flag(flag: str, value: str) -> None:
    assume(not _writes_outside(flag, value) and not _long(flag, value))
    if flag == "--dask":
        try:
            check_dask_address(value)
        except Exception:
            pass
        else:
            assume(False)  # a well-formed address waits for its scheduler (10 s timeout)
    serial = () if flag in ("--dask", "--workers") else ("--serial",)
    if flag == "--workers":
        try:
            n = int(value, 10)
        except ValueError:
            n = 0
        assume(n < 1)  # a real pool takes seconds to start: tested in test_signals and test_hostile_input
    with _cwd() as here:
        _check(inproc("sweep", *serial, "--duration", "0.01", "--out", "sw", "--quiet", f"{flag}={value}"),
               here, set())


@pytest.fixture(scope="module")
def small_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("log")
    r = inproc("run", "paper", "--duration", "0.01", "--out", str(d), "--name", "s", "--no-plot")
    assert r.code == 0, r.err
    return d / "s.mcap"


@settings(FUZZ, max_examples=min(EXAMPLES, 40))
@given(value=VALUES)
def test_plot_log_argument(value: str) -> None:
    assume(value != "" and not value.startswith("-") and not _writes_outside("--out", value))
    with _cwd() as here:
        _check(inproc("plot", value, "--out", "figs"), here, set())


@settings(FUZZ, max_examples=min(EXAMPLES, 8))  # an accepted --out draws 5 figures (~0.5 s)
@given(value=VALUES)
def test_plot_out_flag(small_log: Path, value: str) -> None:
    assume(not _writes_outside("--out", value))
    with _cwd() as here:
        _check(inproc("plot", str(small_log), f"--out={value}"), here, set())


TOML_VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(lambda v: repr(v).replace("inf", "inf")),
    st.integers(min_value=-(10**30), max_value=10**30).map(str),
    st.text(max_size=30).map(json.dumps),
    st.booleans().map(lambda b: str(b).lower()),
    st.sampled_from(["[1, 2]", "{a = 1}", "1979-05-27T07:32:00Z", "07:32:00", "1e999", "\"\"\"x\"\"\"",
                     "'lit'", "0x7fffffffffffffff", "-0.0", "+inf", "-nan", "[]", "\"/dev/zero\""]),
)


@settings(FUZZ, max_examples=EXAMPLES * 4)
@given(key=st.sampled_from([*PARAMS, "preset", "unknown_key"]), value=TOML_VALUES)
def test_toml_values(key: str, value: str) -> None:
    with _cwd() as here:
        (here / "s.toml").write_text(f"{key} = {value}\n")
        _check(inproc(*RUN, "--scenario", "s.toml"), here, {"s.toml"})


@settings(FUZZ, max_examples=EXAMPLES)
@given(text=st.text(max_size=200))
def test_toml_files(text: str) -> None:
    with _cwd() as here:
        (here / "s.toml").write_text(text, errors="surrogatepass")
        _check(inproc(*RUN, "--scenario", "s.toml"), here, {"s.toml"})
