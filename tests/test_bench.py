"""scripts/bench.py runs and reports every case (a smoke test: no timing is asserted)."""

from __future__ import annotations

import importlib.util
import json
import math
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "scripts" / "bench.py"


@pytest.mark.slow
def test_bench_quick_reports_every_case(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    spec = importlib.util.spec_from_file_location("hfpc_bench", BENCH)
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, spec.name, bench)  # its dataclasses look themselves up there
    spec.loader.exec_module(bench)
    out = tmp_path / "bench.json"
    argv = ["--quick", "--repeat", "1", "--no-sweep", "--no-rss", "--no-video", "--no-cli",
            "--json", str(out)]
    assert bench.main(argv) == 0
    res = json.loads(out.read_text())
    cases = [r["case"][:4] for r in res["rows"]]
    assert cases == ["(a) ", "(a')", "(b) ", "(c) ", "(d) ", "(f) ", "(g) ", "(h) "]
    steps = [r["steps"] for r in res["rows"]]
    assert steps == [bench.BLOCKS_FLOOR * 3000, bench.BLOCKS_REPLAY * 3000, *[3000] * 6]
    for r in res["rows"]:
        assert math.isfinite(r["us_per_step"]) and r["us_per_step"] > 0
        assert "status" not in r["note"]  # every episode completed
    assert res["rows"][0]["ratio_to_floor"] == 1.0
    # the breakdown is wired to the table and to the replay (its sum equals (c) by
    # construction, so that is not what is checked here)
    parts = list(res["breakdown_us"].values())
    by_case = {r["case"][:4]: r["us_per_step"] for r in res["rows"]}
    assert parts[0] == by_case["(a')"] and parts[1] == by_case["(b) "] - by_case["(a')"]
    assert parts[2] == by_case["(c) "] - by_case["(b) "]
    assert res["ratios"]["(f)/(b)"] == pytest.approx(by_case["(f) "] / by_case["(b) "], rel=1e-12)
    printed = capsys.readouterr().out
    assert "| (c) paper episode, full MCAP logging |" in printed and "where a logged step's" in printed
    assert "| logged paper episode <= 3x the bare loop (stretch 2x) |" in printed
