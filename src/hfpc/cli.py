"""hfpc command line: run the paper's scenario and its variants, plot a log.

  hfpc run paper                         the paper scenario in MuJoCo, log + figures
  hfpc run paper --plant ideal           on the paper's own analytic plant
  hfpc run paper --wall-stiffness 2e4 --mass-scale 0.8
  hfpc plot runs/paper/NAME.mcap         Figures 1-5 from a log
  hfpc info                              the compiled model

Exit codes: 0 the episode completed, 1 it diverged or failed, 2 bad input,
130 interrupted.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import fields
from datetime import datetime
from pathlib import Path
from typing import Any, NoReturn

from hfpc.errors import ConfigError, HfpcError
from hfpc.live import add_output_flags
from hfpc.scenario import CONTROLLERS, PLANTS, PRESETS, Scenario, load_toml, preset
from hfpc.sweep_cli import add_sweep_parser

FIELD_HELP: dict[str, str] = {
    "plant": f"plant: {' | '.join(PLANTS)} (default mujoco)",
    "controller": f"controller: {' | '.join(CONTROLLERS)}",
    "duration": "episode length [s]",
    "dt": "physics step [s] (default 0.001)",
    "integrator": "MuJoCo integrator: Euler | RK4 | implicit | implicitfast",
    "seed": "seed of the RBF centres and the sensor noise",
    "model": "MJCF file of the arm",
    "wall_stiffness": "true wall stiffness kappa [N/m] (paper 1e4)",
    "wall_damping": "true wall damping [N s/m] (paper 0)",
    "wall_x": "x1e, where the tip touches the wall [m] (paper 0.61)",
    "payload": "point mass at the tip, plant only [kg]",
    "friction1": "viscous friction of joint 1 [N m s/rad] (paper 5.3)",
    "friction2": "viscous friction of joint 2 [N m s/rad] (paper 2.4)",
    "disturbance": "amplitude of T_d = A [cos wt, sin wt] [N m] (paper 80)",
    "disturbance_freq": "w of T_d [rad/s] (paper 2)",
    "sensor_noise": "std of force-sensor noise [N]",
    "sensor_bias": "force-sensor bias [N]",
    "nominal_stiffness": "the controller's kappa in P, P+ [N/m] (paper 1e4)",
    "mass_scale": "controller's link masses / true ones (1 = exact)",
    "lam": "lambda [1/s] (paper 100)",
    "kd": "K_d = kd I [N m s/rad] (paper 200)",
    "gamma_w": "Gamma_W = gamma_w I (paper 10)",
    "gamma_phi": "Gamma_phi = gamma_phi I (paper 5)",
    "n_centres": "RBF centres N (paper 10)",
    "centre_range": "centres uniform in [-c, c]^7 (paper 2)",
    "sigma": "RBF width sigma (paper 0.2)",
    "force_mean": "F_s mean [N] (paper 20)",
    "force_amp": "F_s = mean (1 - amp sin(freq t)) (paper 0.5)",
    "force_freq": "F_s frequency [rad/s] (paper 1)",
    "x2_final": "x2s = final (1 - exp(-t / tau)) [m] (paper 0.5)",
    "x2_tau": "x2s time constant [s] (paper 1)",
    "x2_start": "initial tip height on the wall, at rest [m] (0)",
    "input_norm": "deviation: scale RBF input y by [1 rad/s, 1 rad/s, F_mean N, 1 rad, 1 rad, "
    "1 rad/s, 1 rad/s]: true | false (paper false)",
    "boundary_layer": "deviation: robust term -beta r/(|r| + eps), eps [rad/s] (paper 0)",
    "phi_leakage": "deviation: dphi = Gamma_phi (Q|r| - leak phi), leak [1/s] (paper 0)",
    "rc_kp_force": "raibert-craig: proportional force gain [N/N]",
    "rc_ki_force": "raibert-craig: integral force gain [1/s]",
    "rc_kv_force": "raibert-craig: damping along the wall normal [N s/m]",
    "rc_integral_limit": "raibert-craig: anti-windup bound on ki * integral [N]",
    "rc_kp_pos": "raibert-craig: x2 position gain [N/m]",
    "rc_kd_pos": "raibert-craig: x2 velocity gain [N s/m]",
    "singular_sigma": "below this sigma_min(H) [m/rad] use the damped least-squares inverse "
    "(0 = off; default 0.02)",
    "dropout_start": "fault: force sensor reads 0 N from this time [s]",
    "dropout_end": "fault: ... until this time [s] (window [start, end); end = start: off)",
    "spike_amplitude": "fault: force spike added to the reading for one step [N] (0 = off)",
    "spike_period": "fault: a spike every this many seconds, first at t = period [s]",
    "retract_distance": "fault: the wall moves away from the arm by this much [m] (0 = off)",
    "retract_start": "fault: wall retraction starts [s]",
    "retract_end": "fault: wall retraction ends, the wall returns [s]",
    "tau_limit": "fault: clip each applied joint torque to +-limit [N m] (0 = unlimited)",
    "stiffness_step": "fault: true wall stiffness after the step [N/m] (0 = no step)",
    "stiffness_step_time": "fault: time of the wall stiffness step [s]",
}


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}\n")


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def add_scenario_flags(p: argparse.ArgumentParser) -> None:
    """One flag per scenario field, parsed as text and validated by Scenario."""
    g = p.add_argument_group("scenario parameters (override the preset)")
    for f in fields(Scenario):
        if f.name == "name":
            continue
        g.add_argument(
            _flag(f.name),
            dest=f"sc_{f.name}",
            metavar="X" if f.type != "str" else "S",
            default=None,
            help=FIELD_HELP.get(f.name, f.name),
        )
    g.add_argument(
        "--scenario",
        type=Path,
        default=None,
        metavar="FILE.toml",
        help="TOML file of scenario parameters (unknown keys are refused); flags win over it",
    )


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """Preset, then TOML file, then flags; every value validated."""
    base = preset(args.preset)
    if getattr(args, "scenario", None) is not None:
        base = load_toml(args.scenario, base)
    overrides: dict[str, Any] = {
        f.name: getattr(args, f"sc_{f.name}")
        for f in fields(Scenario)
        if f.name != "name" and getattr(args, f"sc_{f.name}", None) is not None
    }
    return base.with_overrides(overrides)


def _default_name(s: Scenario) -> str:
    return f"{datetime.now():%Y%m%d-%H%M%S}-{s.plant}-{s.controller.replace('+', '_')}-seed{s.seed}"


def _check_out_dir(out: Path) -> None:
    """Refuse an output folder that cannot be created or written, before anything runs.

    Probes with a real temporary file in the nearest existing ancestor (root ignores
    permission bits, so os.access would say yes to a read-only file system).
    """
    import tempfile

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


def cmd_run(args: argparse.Namespace) -> int:
    from hfpc.sim.episode import run_episode

    scenario = scenario_from_args(args)
    out = Path(args.out) if args.out is not None else Path("runs") / args.preset
    name = args.name or _default_name(scenario)
    if "/" in name or name in ("", ".", ".."):
        raise ConfigError(f"--name must be a plain file name, got {name!r}")
    log_path = out / f"{name}.mcap"
    _check_out_dir(out)
    if log_path.exists() and not args.force:
        raise ConfigError(f"log {log_path} already exists; pass --force to overwrite it")
    from hfpc.sim.factory import make_sim

    make_sim(scenario)  # the model compiles and the controller builds, before any output
    from hfpc.live import open_outputs

    outputs = open_outputs(args, scenario)  # --live / --viewer / --video: refused here, before any output
    try:
        out.mkdir(parents=True, exist_ok=True)
        print(
            f"hfpc: {scenario.name} on {scenario.plant}, controller {scenario.controller}, "
            f"{scenario.duration:g} s at dt = {scenario.dt:g} s -> {log_path}"
        )
        kw = outputs.episode_kwargs()
        result = run_episode(scenario, log_path=log_path, overwrite=args.force, record=False, **kw)
    finally:
        outputs.close()  # the live server stops when the episode ends, on error too
    print(result.metrics.table())
    if result.log_path is not None:
        print(f"log: {result.log_path}")
    if not args.no_plot and result.log_path is not None:
        from hfpc.plots import plot_paper_figures

        figs = plot_paper_figures(result.log_path, out / name)
        print(f"figures: {out / name}/ ({len(figs)} PNG)")
    if not result.ok:
        print(f"hfpc: episode {result.metrics.status}: {result.metrics.reason}", file=sys.stderr)
        return 130 if result.metrics.status == "interrupted" else 1
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from hfpc.plots import plot_paper_figures

    log = Path(args.log)
    if not log.is_file():
        raise ConfigError(f"LOG must be an existing .mcap file, got {str(log)!r}")
    out = Path(args.out) if args.out else log.with_suffix("")
    figs = plot_paper_figures(log, out)
    for f in figs:
        print(f)
    return 0


def cmd_info(_: argparse.Namespace) -> int:
    from hfpc.plant import build_plant

    plant = build_plant()
    m = plant.model
    print(f"model: {plant.params.model_path}")
    print(f"nq={m.nq} nv={m.nv} nu={m.nu} bodies={m.nbody} dt={m.opt.timestep} s")
    print(f"link masses [kg]: {list(m.body_mass[1:])}, joint damping [N m s/rad]: {list(m.dof_damping)}")
    print(f"wall stiffness {plant.params.contact.stiffness:g} N/m, solref {list(m.pair_solref[0])}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="hfpc", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser(
        "run",
        help="run an episode, log it to MCAP and plot it",
        description="Run one episode of a preset; write runs/<preset>/<name>.mcap "
        "and Figures 1-5 beside it; print the metrics.",
    )
    run.add_argument("preset", help=f"scenario preset: {' | '.join(sorted(PRESETS))}")
    run.add_argument("--out", default=None, metavar="DIR", help="output folder (default runs/<preset>)")
    run.add_argument(
        "--name", default=None, help="log name without .mcap (default: time-plant-controller-seed)"
    )
    run.add_argument("--force", action="store_true", help="overwrite an existing log of that name")
    run.add_argument("--no-plot", action="store_true", help="skip the figures")
    add_scenario_flags(run)
    add_output_flags(run)
    run.set_defaults(func=cmd_run)
    plot = sub.add_parser("plot", help="regenerate the paper's Figures 1-5 from a log")
    plot.add_argument("log", metavar="LOG.mcap")
    plot.add_argument(
        "--out", default=None, metavar="DIR", help="folder for the PNGs (default: LOG without .mcap)"
    )
    plot.set_defaults(func=cmd_plot)
    info = sub.add_parser("info", help="print the compiled model's summary")
    info.set_defaults(func=cmd_info)
    add_sweep_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except HfpcError as exc:
        print(f"hfpc: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("hfpc: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
