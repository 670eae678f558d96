"""MkDocs hooks (``hooks:`` in mkdocs.yml): the README as the home page, and the tutorial run.

- ``index.md`` is README.md, its links and images in ``docs/`` made relative to docs/; a page's
  link to ``../README.md`` becomes one to ``index.md``. So the README is written once and
  reads the same on the repository's front page and on the site.
- ``tutorial.md`` is executed: every ```` ```python ```` block runs, in order, in one
  namespace, in a fresh folder; what it prints is put under it as a ```` ```text ```` block,
  and the files it writes there (figures, tables) become files of the site beside the
  page. A block that raises fails the build, so the tutorial cannot rot. This replaces a
  notebook and the Jupyter stack (nbconvert, a kernel) with thirty lines: the page is
  plain Markdown, diffs as text, and runs in the builder's own interpreter.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import re
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any

from mkdocs.exceptions import PluginError
from mkdocs.structure.files import File, Files

ROOT = Path(__file__).resolve().parents[1]
log = logging.getLogger("mkdocs.hooks.hfpc")
TUTORIAL = "tutorial.md"
FENCE = re.compile(r"^```python\n(.*?)^```\n", re.S | re.M)
SITE_FILES = (".png", ".csv")
"""What the tutorial writes that becomes part of the site (its logs and Markdown do not)."""
_RUN_DIRS: list[str] = []


def readme_as_index(text: str) -> str:
    """README.md's Markdown with its links into docs/ made relative to docs/."""
    return text.replace("](docs/", "](").replace('src="docs/', 'src="')


def run_tutorial(text: str, folder: Path) -> str:
    """``text`` with the output of each python block, run in ``folder``, under the block."""
    namespace: dict[str, Any] = {"__name__": "__tutorial__"}
    out, pos = [], 0
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        for i, m in enumerate(FENCE.finditer(text), start=1):
            out.append(text[pos : m.end()])
            pos = m.end()
            buf = io.StringIO()
            try:
                with contextlib.redirect_stdout(buf):
                    exec(compile(m[1], f"{TUTORIAL}, block {i}", "exec"), namespace)  # noqa: S102
            except Exception as exc:
                raise PluginError(f"{TUTORIAL}: block {i} raised {type(exc).__name__}: {exc}") from exc
            if buf.getvalue():
                out.append(f"\n```text\n{buf.getvalue().rstrip()}\n```\n")
    finally:
        os.chdir(cwd)
    return "".join(out) + text[pos:]


def on_files(files: Files, config: Any) -> Files:
    readme = readme_as_index((ROOT / "README.md").read_text())
    files.append(File.generated(config, "index.md", content=readme))
    page = files.get_file_from_path(TUTORIAL)
    if page is not None:
        folder = Path(tempfile.mkdtemp(prefix="hfpc-tutorial-"))
        _RUN_DIRS.append(str(folder))
        t0 = time.perf_counter()
        page.content_string = run_tutorial(page.content_string, folder)
        log.info("the tutorial ran in %.1f s", time.perf_counter() - t0)
        for path in sorted(p for p in folder.rglob("*") if p.is_file() and p.suffix in SITE_FILES):
            files.append(File.generated(config, path.relative_to(folder).as_posix(), abs_src_path=str(path)))
    return files


def on_page_markdown(markdown: str, page: Any, config: Any, files: Files) -> str:
    return markdown.replace("](../README.md", "](index.md")


def on_post_build(config: Any) -> None:
    while _RUN_DIRS:
        shutil.rmtree(_RUN_DIRS.pop(), ignore_errors=True)
