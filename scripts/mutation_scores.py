"""The mutation score of each core module, as docs/development.md shows it.

Run after ``mutmut run`` (see docs/development.md), in the folder mutmut ran in:

    .mutvenv/bin/python scripts/mutation_scores.py

It reads ``mutmut results --all true``. A mutant counts as killed when a test failed or timed
out with it; the score is killed / checked. ``--survivors`` also lists each surviving
mutant's name.
"""

from __future__ import annotations

import argparse
import collections
import shutil
import subprocess
import sys
from pathlib import Path

KILLED = ("killed", "timeout")
MUTMUT = str(Path(sys.executable).with_name("mutmut"))
"""The mutmut beside this Python (the venv mutmut runs in)."""


def results(mutmut: str) -> list[tuple[str, str]]:
    """(mutant name, status) of every mutant mutmut knows."""
    out = subprocess.run([mutmut, "results", "--all", "true"], capture_output=True, text=True, check=True)
    rows = []
    for line in out.stdout.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep and "__mutmut_" in name:
            rows.append((name, status))
    return rows


def module_of(name: str) -> str:
    """hfpc.log.writer.xǁEpisodeLogǁclose__mutmut_3 -> hfpc.log.writer"""
    return name[: name.index(".x")]


def table(rows: list[tuple[str, str]]) -> str:
    by: dict[str, collections.Counter[str]] = collections.defaultdict(collections.Counter)
    for name, status in rows:
        by[module_of(name)][status] += 1
    lines = ["| module | mutants | killed | survived | no tests | score |", "|---|---:|---:|---:|---:|---:|"]
    total: collections.Counter[str] = collections.Counter()
    for module in sorted(by):
        total.update(by[module])
        lines.append(_row(f"`{module.removeprefix('hfpc.').replace('.', '/')}.py`", by[module]))
    lines.append(_row("all", total))
    return "\n".join(lines)


def _row(label: str, c: collections.Counter[str]) -> str:
    n = sum(c.values())
    killed = sum(c[s] for s in KILLED)
    checked = n - c["not checked"]
    score = f"{100.0 * killed / checked:.1f} %" if checked else "-"
    unchecked = f" ({c['not checked']} not checked)" if c["not checked"] else ""
    return f"| {label} | {n}{unchecked} | {killed} | {c['survived']} | {c['no tests']} | {score} |"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--survivors", action="store_true", help="also list every surviving mutant")
    ap.add_argument("--mutmut", default=MUTMUT,
                    help="the mutmut executable (default: the one beside this Python)")
    args = ap.parse_args()
    if shutil.which(args.mutmut) is None:
        print(f"mutation_scores: --mutmut must be a mutmut executable, got {args.mutmut!r}", file=sys.stderr)
        return 2
    rows = results(args.mutmut)
    if not rows:
        print("mutation_scores: no mutmut results here (run `mutmut run` in this folder first)",
              file=sys.stderr)
        return 1
    print(table(rows))
    if args.survivors:
        for name, status in rows:
            if status not in KILLED:
                print(f"{status}: {name}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
