"""The site's hooks: the README as the home page, and the tutorial run block by block."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def hooks() -> Any:
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "scripts" / "docs_hooks.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_links_into_docs_become_site_links(hooks: Any) -> None:
    text = ('[a](docs/paper.md#x) ![f](docs/figures/f.png) <img src="docs/figures/g.png"> `docs/` '
            '[b](src/x.py)')
    assert hooks.readme_as_index(text) == (
        '[a](paper.md#x) ![f](figures/f.png) <img src="figures/g.png"> `docs/` [b](src/x.py)')


def test_every_link_of_the_readme_resolves_on_the_site(hooks: Any) -> None:
    """A README link to a docs page or figure names a file that exists in docs/."""
    import re

    for target in re.findall(r'(?:\]\(|src=")docs/([^)#"]+)', (ROOT / "README.md").read_text()):
        assert (ROOT / "docs" / target).is_file(), target


def test_tutorial_blocks_run_in_order_in_one_namespace_and_print_under_each(
    hooks: Any, tmp_path: Path
) -> None:
    first = "```python\nfrom pathlib import Path\nx = 2\n```\n"
    second = "```python\nprint(x * 21)\nPath('out.csv').write_text('a')\n```\n"
    out = hooks.run_tutorial(f"# t\n\n{first}\ntext\n\n{second}\nend\n", tmp_path)
    assert out == f"# t\n\n{first}\ntext\n\n{second}\n```text\n42\n```\n\nend\n"
    assert (tmp_path / "out.csv").read_text() == "a"  # run in the folder given


def test_a_failing_tutorial_block_fails_the_build(hooks: Any, tmp_path: Path) -> None:
    from mkdocs.exceptions import PluginError

    with pytest.raises(PluginError, match="block 2 raised ZeroDivisionError"):
        hooks.run_tutorial("```python\na = 1\n```\n```python\n1 / 0\n```\n", tmp_path)
