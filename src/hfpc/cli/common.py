"""What the subcommands share: the scenario flags (made from the scenario's fields) and
the check of an output folder."""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path
from typing import Any

from hfpc.errors import ConfigError
from hfpc.presets import load_toml, preset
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


def check_out_dir(out: Path) -> None:
    """Refuse an output folder that cannot be created or written, before anything runs.

    Probes with a real temporary file in the nearest existing ancestor (root ignores
    permission bits, so os.access would say yes to a read-only file system).
    """
    probe = out.absolute()
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise ConfigError(f"--out must be a writable folder, got {str(out)!r} ({probe} is a file)")
    try:
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as exc:
        raise ConfigError(f"--out must be a writable folder, got {str(out)!r} ({exc.strerror})") from None
