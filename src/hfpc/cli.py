"""Command line: ``hfpc run``, ``hfpc plot``, ``hfpc info``."""

from __future__ import annotations

import argparse
import sys

from hfpc.errors import HfpcError


def _info(_: argparse.Namespace) -> int:
    from hfpc.plant import build_plant

    plant = build_plant()
    m = plant.model
    print(f"model: {plant.params.model_path}")
    print(f"nq={m.nq} nv={m.nv} nu={m.nu} bodies={m.nbody} dt={m.opt.timestep} s")
    print(f"link masses [kg]: {list(m.body_mass[1:])}, joint damping [N m s/rad]: {list(m.dof_damping)}")
    print(f"wall stiffness {plant.params.contact.stiffness:g} N/m, solref {list(m.pair_solref[0])}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="hfpc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="print the compiled model's summary")
    info.set_defaults(func=_info)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except HfpcError as exc:
        print(f"hfpc: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
