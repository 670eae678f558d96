"""Every table of README.md and docs/ is made by scripts/tables.py, and what it checks fails.

The tables whose numbers come from episodes are compared by ``scripts/tables.py --check``
(``--cost cheap`` in CI, the full check by hand); here only the ones read from declarations
are compared, and the check itself is tested on a copy.
"""

from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]
FENCED = re.compile(r"^```.*?^```", re.S | re.M)
TABLE_ROW = re.compile(r"^\s*\|.*\|\s*$", re.M)


@pytest.fixture(scope="module")
def tables() -> Any:
    spec = importlib.util.spec_from_file_location("tables", ROOT / "scripts" / "tables.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclass looks itself up there
    spec.loader.exec_module(module)
    return module


def test_every_markdown_table_is_inside_a_generated_block(tables: Any) -> None:
    outside = []
    for path in tables.markdown_files():
        text = FENCED.sub("", tables.BLOCK.sub("", path.read_text()))
        outside += [f"{path.relative_to(ROOT)}: {row.strip()[:60]}" for row in TABLE_ROW.findall(text)]
    assert not outside, "tables not made by scripts/tables.py:\n" + "\n".join(outside)


def test_every_block_is_a_registered_table_and_every_table_stands_somewhere(tables: Any) -> None:
    places = tables.where()  # exits on a block of an unknown name
    assert set(places) == {t.name for t in tables.TABLES}
    assert [name for name, files in places.items() if not files] == []


def test_each_block_names_the_command_that_writes_it(tables: Any) -> None:
    for path in tables.markdown_files():
        for name, body in tables.blocks(path.read_text()):
            assert f"`python scripts/tables.py --write {name}`" in body, (path, name)


@pytest.mark.parametrize("name", ["params", "state-fields", "learning-deviations"])
def test_static_tables_are_what_their_declarations_give(tables: Any, name: str) -> None:
    table = tables.BY_NAME[name]
    assert table.cost == "static"
    for path in tables.where()[name]:
        assert [b for n, b in tables.blocks(path.read_text()) if n == name] == [table.block()], path


def test_state_field_table_lists_every_field(tables: Any) -> None:
    from hfpc.sim.record import FIELDS

    rows = TABLE_ROW.findall(tables.BY_NAME["state-fields"].make())[2:]  # after the head and the rule
    assert len(rows) == len(FIELDS)
    for row, f in zip(rows, FIELDS, strict=True):
        assert row.startswith(f"| {f.number} | `{f.name}`") and f.meaning.replace("|", "\\|") in row, row


def test_check_fails_on_a_changed_cell_and_write_repairs_it(
    tables: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    good = tables.BY_NAME["params"].block()
    (tmp_path / "docs").mkdir()
    page = tmp_path / "docs" / "page.md"
    page.write_text(f"text\n\n<!-- table: params -->\n{good}<!-- /table -->\n\nmore text\n")
    (tmp_path / "README.md").write_text("# readme\n")
    monkeypatch.setattr(tables, "ROOT", tmp_path)
    assert tables.main(["--check", "params"]) == 0
    page.write_text(page.read_text().replace("| `dt` | 0.001 |", "| `dt` | 0.002 |"))
    assert tables.main(["--check", "params"]) == 1
    assert "-| `dt` | 0.002 |" in capsys.readouterr().out  # the diff names the drifted row
    assert tables.main(["--write", "params"]) == 0
    assert page.read_text() == f"text\n\n<!-- table: params -->\n{good}<!-- /table -->\n\nmore text\n"
    assert tables.main(["--check", "params"]) == 0


def test_replace_changes_only_the_named_blocks(tables: Any) -> None:
    text = "a\n<!-- table: x -->\nold x\n<!-- /table -->\nb\n<!-- table: y -->\nold y\n<!-- /table -->\n"
    new = tables.replace(text, "x", "new x\n")
    assert tables.blocks(new) == [("x", "new x\n"), ("y", "old y\n")]
    assert new.startswith("a\n") and "\nb\n" in new


def test_cost_classes_select_the_cheaper_ones_and_never_the_uncompared(tables: Any) -> None:
    cheap = {t.cost for t in tables.selected([], "cheap", checking=True)}
    assert cheap == {"static", "cheap"}
    full = {t.cost for t in tables.selected([], None, checking=True)}
    assert full == {"static", "cheap", "full"}
    assert {t.name for t in tables.selected([], "bench", checking=False)} == {"bench"}
