"""What the subcommands share: the scenario flags (made from the scenario's fields) and
the check of an output folder."""

from __future__ import annotations

import argparse
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Final

from hfpc.errors import ConfigError
from hfpc.presets import load_toml, preset
from hfpc.safe_files import check_path
from hfpc.scenario import PARAMS, Scenario


def flag(name: str) -> str:
    """The CLI flag of a scenario field: ``wall_stiffness`` -> ``--wall-stiffness``."""
    return "--" + name.replace("_", "-")


def add_scenario_flags(p: argparse.ArgumentParser) -> None:
    """One flag per scenario field (its help, unit and allowed values from the field),
    parsed as text and validated by Scenario; and --scenario FILE.toml."""
    g = p.add_argument_group("scenario parameters (override the preset)")
    for name, param in PARAMS.items():
        if name == "name":
            continue
        unit = f" [{param.unit}]" if param.unit else ""
        choices = f": {' | '.join(param.choices)}" if param.choices else ""
        g.add_argument(flag(name), dest=f"sc_{name}", metavar="X", default=None,
                       help=f"{param.help}{unit}{choices}")
    g.add_argument("--scenario", type=Path, default=None, metavar="FILE.toml",
                   help="TOML file of scenario parameters (unknown keys are refused); flags win over it")


def scenario_from_args(args: argparse.Namespace, preset_name: str) -> Scenario:
    """Preset, then TOML file, then flags; every value validated."""
    base = preset(preset_name)
    if getattr(args, "scenario", None) is not None:
        base = load_toml(args.scenario, base)
    overrides: dict[str, Any] = {
        name: getattr(args, f"sc_{name}")
        for name in PARAMS
        if name != "name" and getattr(args, f"sc_{name}", None) is not None
    }
    return base.with_overrides(overrides)


MAX_NAME: Final = 200
"""Longest log name [bytes of UTF-8]: ``.<name>.mcap.lock`` must fit the 255 bytes of a file name."""


def check_name(text: str) -> str:
    """A ``--name``: a plain, non-empty file name of at most MAX_NAME bytes, no leading dot."""
    raw = os.fsencode(text) if _encodable(text) else None
    if raw is None or text.strip() == "" or "/" in text or "\0" in text or text.startswith("."):
        raise ConfigError(
            f"--name must be a plain file name (not empty, no '/', no leading '.'), got {text!r}"
        )
    if len(raw) > MAX_NAME:
        raise ConfigError(f"--name must be at most {MAX_NAME} bytes, got {len(raw)}")
    return text


def _encodable(text: str) -> bool:
    try:
        os.fsencode(text)
    except UnicodeError:
        return False
    return True


def say(line: str) -> None:
    """Print the first line of a command's report and flush it at once: a stdout that
    cannot take it (a full device) is refused in one line before the work it announces."""
    try:
        print(line, flush=True)
    except BrokenPipeError:
        raise
    except OSError as exc:
        from hfpc.cli import quiet_stdout

        quiet_stdout()
        raise ConfigError(f"stdout must be writable (hfpc prints its report there), got {exc.strerror}") \
            from None


def check_out_dir(out: Path) -> None:
    """Refuse an output folder that cannot be created or written, before anything runs.

    Probes with a real temporary file in the nearest existing ancestor (root ignores
    permission bits, so os.access would say yes to a read-only file system).
    """
    check_path("--out", str(out))
    try:
        probe = out.absolute()
        while not probe.exists():
            probe = probe.parent
        if not probe.is_dir():
            raise ConfigError(f"--out must be a writable folder, got {str(out)!r} ({probe} is a file)")
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as exc:
        raise ConfigError(f"--out must be a writable folder, got {str(out)!r} ({exc.strerror})") from None


@contextmanager
def made_dirs(out: Path) -> Iterator[None]:
    """Create ``out`` (and its missing parents) for the block; if the block raises, remove
    again those of them that are still empty, so a refused or failed run leaves no empty folder."""
    missing = []
    p = out.absolute()
    while not p.exists():
        missing.append(p)
        p = p.parent
    out.mkdir(parents=True, exist_ok=True)
    try:
        yield
    except BaseException:
        remove_empty(missing)
        raise


def remove_empty(folders: list[Path]) -> None:
    """Remove each of ``folders`` that holds no file, with the empty folders inside it
    (deepest first; rmdir never removes a folder with anything left in it)."""
    for d in sorted(folders, key=lambda q: len(q.parts), reverse=True):
        for root, _dirs, _files in os.walk(d, topdown=False):
            try:
                os.rmdir(root)
            except OSError:
                pass
