"""The README's cheap deterministic tables equal what their runs give now."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def numbers():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("readme_numbers", ROOT / "scripts" / "readme_numbers.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("section", ["paper", "controllers"])
def test_readme_table_is_what_the_runs_give(numbers, section: str) -> None:  # type: ignore[no-untyped-def]
    table = numbers.SECTIONS[section]()
    assert table in (ROOT / "README.md").read_text(), f"README's {section} table drifted:\n{table}"
