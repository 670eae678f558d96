"""With CI=true no test skips silently: the suite's own conftest turns a skip into a failure
(CI provides everything the tests need), while a developer's machine may skip what it lacks."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def test_a_skip_fails_under_ci_and_skips_elsewhere(tmp_path: Path) -> None:
    probe = tmp_path / "test_probe.py"
    probe.write_text("import pytest\n\n\ndef test_probe():\n    pytest.skip('a missing piece')\n")
    for ci, summary in (("true", "1 failed"), ("", "1 skipped")):
        e = {**os.environ, "CI": ci, "PYTHONPATH": f"{TESTS}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
        p = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "conftest",
                            str(probe)], cwd=tmp_path, env=e, capture_output=True, text=True, timeout=120)
        assert summary in p.stdout, p.stdout + p.stderr
        if ci:
            assert "CI=true but" in p.stdout and "a missing piece" in p.stdout, p.stdout
