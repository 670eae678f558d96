"""With CI=true no test skips silently: the suite's own conftest turns a skip into a failure
(CI provides everything the tests need), while a developer's machine may skip what it lacks."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parent


def test_a_skip_fails_under_ci_and_skips_elsewhere(tmp_path: Path) -> None:
    """A test file that skips, run by pytest with the suite's conftest: one run with CI=true
    (failed, naming the skip's reason); the same test without it skips."""
    probe = tmp_path / "test_probe.py"
    probe.write_text("import pytest\n\n\ndef test_probe():\n    pytest.skip('a missing piece')\n\n\n"
                     "def test_probe_elsewhere(monkeypatch):\n    monkeypatch.delenv('CI')\n"
                     "    pytest.skip('a missing piece')\n")
    e = {**os.environ, "CI": "true", "PYTHONPATH": f"{TESTS}{os.pathsep}{os.environ.get('PYTHONPATH', '')}"}
    pytest_cmd = [sys.executable, "-m", "pytest", "-q", "-rfs", "-p", "no:cacheprovider", "-p", "conftest"]
    p = subprocess.run([*pytest_cmd, str(probe)], cwd=tmp_path, env=e, capture_output=True, text=True,
                       timeout=120)
    assert "1 failed, 1 skipped" in p.stdout, p.stdout + p.stderr
    failed = "FAILED test_probe.py::test_probe - CI=true but test_probe.py::test_probe skipped"
    assert failed in p.stdout, p.stdout
    assert "a missing piece" in p.stdout
