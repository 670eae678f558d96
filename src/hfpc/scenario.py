"""Scenarios: every parameter of an episode, each declared once, in one flat frozen record.

A scenario is flat on purpose: each field is one thing a user may change from
the command line (``--wall-stiffness 2e4``), a TOML file (``wall_stiffness =
2e4``) or a sweep grid, and each is written to the episode's log metadata. A
field's help text, unit and bounds sit beside it (:class:`Param`); the CLI
flags, the TOML loader, the sweep's axis labels and the docs' parameter
table (:func:`markdown_table`) are all made from them, and
:meth:`Scenario.__post_init__` validates every field from them. Named
scenarios are in :mod:`hfpc.presets`.
"""

from __future__ import annotations

import math
from dataclasses import Field, asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Final

from hfpc.control.table import NAMES as CONTROLLERS
from hfpc.errors import ConfigError
from hfpc.model.files import SCENE

PLANTS: Final = ("mujoco", "ideal")
RBF_CENTRES: Final = ("random", "reference", "reference-random")
INTEGRATORS: Final = ("Euler", "RK4", "implicit", "implicitfast")
REDUNDANCY: Final = ("hold", "centre", "orient")
"""The redundancy references dq_s (:mod:`hfpc.control.kernel`), in the compiled law's kind order."""
LIGHTEST_TIP_MASS: Final = 11.36
"""The arm's lightest effective mass along the wall normal [kg], for the contact's stability bound."""
ARM_REACH: Final = 0.864
"""l1 + l2 of the project's arm [m], for the workspace check."""


@dataclass(frozen=True)
class Param:
    """What a scenario field means: help text, unit, and its allowed values.

    lo, hi: inclusive bounds of a number (lo exclusive with ``gt``); or_zero: 0 is allowed
    too (a switch: "0 = use sigma"), below lo; choices: the allowed strings.
    """

    help: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    gt: bool = False
    choices: tuple[str, ...] | None = None
    or_zero: bool = False

    def allowed(self) -> str:
        """The allowed values, as a message fragment."""
        if self.choices is not None:
            return "one of " + ", ".join(self.choices)
        lo = "" if self.lo is None else f"{'>' if self.gt else '>='} {self.lo:g}"
        hi = "" if self.hi is None else f"<= {self.hi:g}"
        unit = f" [{self.unit}]" if self.unit else ""
        bounds = " and ".join(b for b in (lo, hi) if b)
        zero = " or 0" if self.or_zero else ""
        return f"a finite number {bounds}{unit}{zero}" if bounds else f"a finite number{unit}"

    def admits(self, v: float) -> bool:
        """Whether the number ``v`` is within the bounds."""
        if self.or_zero and v == 0.0:
            return True
        below = self.lo is not None and (v <= self.lo if self.gt else v < self.lo)
        return not below and not (self.hi is not None and v > self.hi)


def _p(default: Any, help: str, unit: str = "", lo: float | None = None, hi: float | None = None,
       gt: bool = False, choices: tuple[str, ...] | None = None, or_zero: bool = False) -> Any:
    return field(default=default, metadata={"param": Param(help, unit, lo, hi, gt, choices, or_zero)})


SMALLEST_DIVISOR: Final = 1e-6
"""Lower bound of the RBF input's divisors, width and width factor: far smaller ones make
y or |y - c|^2 / sigma overflow to inf (and inf - inf = nan) in the network's exponent,
whose activations are exactly 0 long before."""


MAX_STEPS: Final = 100_000_000
"""Most physics steps an episode may have (duration / dt): about an hour of computing at the
~30,000 steps/s of the paper episode; a scenario with more is refused before it starts."""

BIG: Final = 1e9
"""Upper bound of gains and amplitudes: far beyond anything a stable episode uses."""
MIN_DT: Final = 1e-6
"""The smallest physics step [s], and of x2_tau: the reference's acceleration x2_final /
x2_tau^2 overflows (ZeroDivisionError) for x2_tau below about 1e-154 s."""


@dataclass(frozen=True)
class Scenario:
    """One episode, fully specified; defaults are the paper's Section 5 values.

    Each field's unit, bounds and meaning: :data:`PARAMS` (``hfpc params`` prints them).
    """

    name: str = _p("paper", "name of the scenario (the preset it came from)")
    plant: str = _p("mujoco", "plant: the MuJoCo model or the paper's analytic arm", choices=PLANTS)
    controller: str = _p("paper", "controller: the paper's law, its ablations or the baseline",
                         choices=CONTROLLERS)
    duration: float = _p(15.0, "episode length", "s", 0.0, 3600.0, gt=True)
    dt: float = _p(0.001, "physics step", "s", MIN_DT, 0.01)
    integrator: str = _p("Euler", "MuJoCo integrator", choices=INTEGRATORS)
    seed: int = _p(0, "seed of the RBF centres and the sensor noise", "", 0, 2**32 - 1)
    model: str = _p(str(SCENE), "MJCF scene file (its first <include> is the arm Pinocchio reads)")
    # plant (the physical arm; unknown to the controller)
    wall_stiffness: float = _p(1.0e4, "true wall stiffness kappa (paper 1e4)", "N/m", 0.0, 1e7, gt=True)
    wall_damping: float = _p(0.0, "true wall damping (paper 0)", "N s/m", 0.0, 1e5)
    wall_x: float = _p(0.61, "x1e, where the tip touches the wall (paper 0.61)", "m", -1.0, 1.0)
    payload: float = _p(0.0, "point mass at the tip, plant only", "kg", 0.0, 1000.0)
    friction1: float = _p(5.3, "viscous friction of joint 1 (paper 5.3)", "N m s/rad", 0.0, 1e4)
    friction2: float = _p(2.4, "viscous friction of joint 2 (paper 2.4)", "N m s/rad", 0.0, 1e4)
    friction3: float = _p(1.2, "viscous friction of joint 3 of a three-link model (models/arm3.xml: 1.2; "
                          "unused by a two-link one)", "N m s/rad", 0.0, 1e4)
    disturbance: float = _p(80.0, "amplitude A of T_d = A [cos wt, sin wt] (paper 80; a third joint gets "
                            "A cos wt)", "N m", 0.0, 1e5)
    disturbance_freq: float = _p(2.0, "w of T_d (paper 2)", "rad/s", 0.0, 1e4)
    sensor_noise: float = _p(0.0, "std of additive force-sensor noise (seeded)", "N", 0.0, 1e4)
    sensor_bias: float = _p(0.0, "force-sensor bias", "N", -1e4, 1e4)
    # the controller's belief
    nominal_stiffness: float = _p(1.0e4, "the controller's kappa in P, P+ (paper 1e4)", "N/m", 1.0, 1e7)
    mass_scale: float = _p(1.0, "controller's link masses and inertias / true ones (1 = exact)", "",
                           0.0, 100.0, gt=True)
    # the paper's controller
    lam: float = _p(100.0, "lambda (paper 100), of the position row, and of the force row unless "
                    "force_damping is set", "1/s", 0.0, 1e5, gt=True)
    kd: float = _p(200.0, "K_d = kd I (paper 200), unless kd_dt derives it", "N m s/rad", 0.0, 1e6)
    gamma_w: float = _p(10.0, "Gamma_W = gamma_w I (paper 10), unless gamma_w_dt derives it", "", 0.0, BIG,
                        gt=True)
    gamma_phi: float = _p(5.0, "Gamma_phi = gamma_phi I (paper 5)", "", 0.0, BIG, gt=True)
    n_centres: int = _p(10, "RBF centres N (paper 10)", "", 1, 10_000)
    centre_range: float = _p(2.0, "centres uniform in [-c, c]^7 (paper 2)", "", 0.0, 1e6, gt=True)
    sigma: float = _p(0.2, "RBF width sigma in exp(-|y - c|^2 / sigma) (paper 0.2)", "", SMALLEST_DIVISOR,
                      1e12)
    # the network sized from the signals (defaults: the literal paper)
    rbf_centres: str = _p("random", "deviation: RBF centres: uniform in [-c, c]^7 (paper), or at the "
                          "scaled y of the nominal arm tracking the reference exactly (r = 0) over "
                          "[0, rbf_span], N points equally spaced along its arc length (reference) or "
                          "N seeded uniform random points along it (reference-random)", choices=RBF_CENTRES)
    rbf_span: float = _p(0.0, "deviation: the reference centres cover its times [0, span]; 0 = duration",
                         "s", 0.0, 3600.0)
    rbf_scale_r: float = _p(1.0, "deviation: divisor of r in the RBF input (paper 1)", "rad/s",
                            SMALLEST_DIVISOR, BIG)
    rbf_scale_force: float = _p(1.0, "deviation: divisor of F in the RBF input; 0 = abs(force_mean) "
                                "(paper 1)", "N", SMALLEST_DIVISOR, BIG, or_zero=True)
    rbf_scale_q: float = _p(1.0, "deviation: divisor of q in the RBF input (paper 1)", "rad",
                            SMALLEST_DIVISOR, BIG)
    rbf_scale_dq: float = _p(1.0, "deviation: divisor of dq in the RBF input (paper 1)", "rad/s",
                             SMALLEST_DIVISOR, BIG)
    rbf_width: float = _p(0.0, "deviation: sigma = (rbf_width d)^2, d the median spacing of consecutive "
                          "scaled centres; 0 = use sigma (paper 0)", "spacings", SMALLEST_DIVISOR, 1e6,
                          or_zero=True)
    # deviations from the paper (defaults: the literal paper)
    input_norm: bool = _p(False, "deviation: scale the RBF input y by [1 rad/s, 1 rad/s, F_mean N, "
                          "1 rad, 1 rad, 1 rad/s, 1 rad/s] (paper false)")
    boundary_layer: float = _p(0.0, "deviation: robust term -beta r/(|r| + eps), eps (paper 0)", "rad/s",
                               0.0, 1e3)
    phi_leakage: float = _p(0.0, "deviation: dphi = Gamma_phi (Q|r| - leak phi), leak (paper 0)", "1/s",
                            0.0, 1e3)
    # the learning law's robust-adaptive modifications (defaults: the literal paper, all off)
    force_damping: float = _p(0.0, "deviation: the force row's lambda = kappa / force_damping, kappa the "
                              "law's stiffness: a force error F~ asks the tip for F~ / force_damping [m/s] "
                              "on any wall (paper 0: lam)", "N s/m", 0.0, BIG)
    lam_force_dt: float = _p(0.0, "deviation: the force row's lambda is at most lam_force_dt / dt "
                             "(paper 0: no limit)", "", 0.0, 10.0)
    kd_dt: float = _p(0.0, "deviation: K_d = kd_dt 2 lambda_min(M^) / dt, lambda_min(M^) the smallest "
                      "eigenvalue of the nominal inertia along the reference path: a fraction of the "
                      "sampled r-loop's stability limit (paper 0: kd)", "", 0.0, 10.0)
    gamma_w_dt: float = _p(0.0, "deviation: Gamma_W = gamma_w_dt K_d / (dt S), S the mean of sum zeta_i^2 "
                           "along the reference path: a fraction of the sampled adaptation loop's "
                           "stability limit (paper 0: gamma_w)", "", 0.0, 10.0)
    robust_gain: float = _p(0.0, "deviation: the robust term's slope is at most this: -beta r / max(|r| + "
                            "eps, beta / robust_gain) (paper 0: no limit)", "N m s/rad", 0.0, 1e6)
    w_leakage: float = _p(0.0, "deviation: W^ leaks at this rate, dW = -Gamma_W zeta r^T - w_leakage W "
                          "(paper 0)", "1/s", 0.0, 1e3)
    force_filter: float = _p(0.0, "deviation: the law's force is an observer's: last step's value moved "
                             "by the wall model (kappa times the tip's motion into the wall), corrected "
                             "towards the reading with this time constant (paper 0: the reading)", "s",
                             0.0, 1.0)
    stiffness_estimate: float = _p(0.0, "deviation: the law's kappa is estimated online, kappa^ = sum F p / "
                                   "sum p^2 over readings F > 1 N with penetration p = x1 - x1e > 0, "
                                   "forgotten with this time constant, nominal_stiffness until the first "
                                   "(paper 0: kappa = nominal_stiffness)", "s", 0.0, 3600.0)
    # the tracking verdict's thresholds (hfpc.sim.verdict; the late window is t >= 2 s)
    verdict_force_degraded: float = _p(0.05, "verdict: tracking is degraded when the late force error RMS "
                                       "exceeds this share of the mean |F_s|", "", 0.0, 100.0, gt=True)
    verdict_force_failed: float = _p(0.25, "verdict: ... and failed beyond this share", "", 0.0, 100.0,
                                     gt=True)
    verdict_losses_degraded: int = _p(1, "verdict: tracking is degraded when the tip leaves the wall this "
                                      "many times after t = 2 s", "", 1, 10**9)
    verdict_losses_failed: int = _p(10, "verdict: ... and failed from this many times", "", 1, 10**9)
    verdict_share_degraded: float = _p(0.5, "verdict: tracking is degraded when the network cancels less "
                                       "than this share of u (failed below 0: it adds error)", "", -1e9, 1.0)
    verdict_chatter_degraded: float = _p(0.3, "verdict: tracking is degraded when the RMS of tau's "
                                         "step-to-step change exceeds this share of tau's RMS", "", 0.0,
                                         10.0, gt=True)
    verdict_chatter_failed: float = _p(1.0, "verdict: ... and failed beyond this share", "", 0.0, 10.0,
                                       gt=True)
    verdict_null_degraded: float = _p(1e-3, "verdict: tracking is degraded when the RMS of the redundant "
                                      "velocity error |H- (dq - dq_s)| exceeds this (arms with more joints "
                                      "than task coordinates)", "rad/s", 0.0, 1e3, gt=True)
    verdict_null_failed: float = _p(0.1, "verdict: ... and failed beyond this", "rad/s", 0.0, 1e3, gt=True)
    verdict_w_growth: float = _p(3.0, "verdict: tracking is degraded when |W^| ends more than this many "
                                 "times its value at t = 2 s", "", 1.0, 1e9)
    # Raibert-Craig baseline
    rc_kp_force: float = _p(3.0, "raibert-craig: proportional force gain", "N/N", 0.0, 1e4)
    rc_ki_force: float = _p(300.0, "raibert-craig: integral force gain", "1/s", 0.0, 1e6)
    rc_kv_force: float = _p(3000.0, "raibert-craig: damping along the wall normal", "N s/m", 0.0, 1e7)
    rc_integral_limit: float = _p(400.0, "raibert-craig: anti-windup bound on ki * integral", "N", 0.0, 1e6)
    rc_kp_pos: float = _p(1.0e5, "raibert-craig: x2 position gain", "N/m", 0.0, 1e8, gt=True)
    rc_kd_pos: float = _p(2500.0, "raibert-craig: x2 velocity gain", "N s/m", 0.0, 1e7)
    # reference
    force_mean: float = _p(20.0, "F_s mean (paper 20)", "N", -1e4, 1e4)
    force_amp: float = _p(0.5, "F_s = mean (1 - amp sin(freq t)) (paper 0.5)", "", 0.0, 100.0)
    force_freq: float = _p(1.0, "F_s frequency (paper 1)", "rad/s", 0.0, 1e4)
    x2_final: float = _p(0.5, "x2s = final (1 - exp(-t / tau)) (paper 0.5)", "m", -1.0, 1.0)
    x2_tau: float = _p(1.0, "x2s time constant (paper 1)", "s", MIN_DT, 1e4)  # ddx2s divides by tau^2
    x2_start: float = _p(0.0, "initial tip height on the wall, at rest, touching with zero force", "m",
                         -1.0, 1.0)
    redundancy: str = _p("hold", "the redundant velocity reference dq_s of (19) on an arm with more joints "
                         "than task coordinates: hold (dq_s = 0, the self-motion held still), centre "
                         "(dq_s = -centring_gain (q - q_c), descending |q - q_c|^2 / 2 about the starting "
                         "posture q_c) or orient (dq_s = -centring_gain 1^T (q - q_c) 1, holding the last "
                         "link's orientation); no effect on a two-link arm (H- = 0)", choices=REDUNDANCY)
    centring_gain: float = _p(1.0, "k_c of redundancy centre's or orient's dq_s", "1/s", 0.0, 1e3, gt=True)
    singular_sigma: float = _p(0.02, "below this sigma_min(H) use the damped least-squares inverse "
                               "(0 = off)", "m/rad", 0.0, 1.0)
    # injected faults (hfpc.sim.faults; all off by default)
    dropout_start: float = _p(0.0, "fault: the force sensor reads 0 N from this time", "s", 0.0, 1e6)
    dropout_end: float = _p(0.0, "fault: ... until this time (window [start, end); end = start: off)", "s",
                            0.0, 1e6)
    spike_amplitude: float = _p(0.0, "fault: force spike added to the reading for one step (0 = off)", "N",
                                -1e6, 1e6)
    spike_period: float = _p(0.0, "fault: a spike every this many seconds, first at t = period", "s",
                             0.0, 1e6)
    retract_distance: float = _p(0.0, "fault: the wall moves away from the arm by this much (0 = off)", "m",
                                 0.0, 10.0)
    retract_start: float = _p(0.0, "fault: wall retraction starts", "s", 0.0, 1e6)
    retract_end: float = _p(0.0, "fault: wall retraction ends, the wall returns", "s", 0.0, 1e6)
    tau_limit: float = _p(0.0, "fault: clip each applied joint torque to +-limit (0 = unlimited)", "N m",
                          0.0, 1e8)
    stiffness_step: float = _p(0.0, "fault: true wall stiffness after the step (0 = no step)", "N/m",
                               0.0, 1e7)
    stiffness_step_time: float = _p(0.0, "fault: time of the wall stiffness step", "s", 0.0, 1e6)

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, check_value(f, getattr(self, f.name)))
        if self.duration < self.dt:
            raise ConfigError(f"duration must be >= dt = {self.dt} s, got {self.duration!r}")
        if self.n_steps > MAX_STEPS:
            raise ConfigError(
                f"duration / dt must be at most {MAX_STEPS:.3g} physics steps, got {self.duration:g} s / "
                f"{self.dt:g} s = {self.duration / self.dt:.3g} steps; shorten the episode or raise dt"
            )
        for name, k in (("wall_stiffness", self.wall_stiffness), ("stiffness_step", self.stiffness_step)):
            # the stiffest wall a step can integrate: omega dt <= 0.5 with the lightest tip mass
            if k > 0.0 and math.sqrt(k / LIGHTEST_TIP_MASS) * self.dt > 0.5:
                limit = 0.25 * LIGHTEST_TIP_MASS / self.dt**2
                raise ConfigError(
                    f"{name} must be <= {limit:.4g} N/m at dt = {self.dt:g} s (omega dt <= 0.5), got {k!r}"
                )
        if self.gamma_w_dt > 0.0 and self.rbf_centres == "random":
            raise ConfigError(
                f"gamma_w_dt derives Gamma_W from the activations along the reference path, which centres "
                f"drawn in [-c, c]^7 do not reach: it needs rbf_centres = reference or reference-random, "
                f"got gamma_w_dt = {self.gamma_w_dt:g} with rbf_centres = random"
            )
        for rule, given in (("kd_dt", "kd"), ("gamma_w_dt", "gamma_w")):
            default = type(self).__dataclass_fields__[given].default
            if getattr(self, rule) > 0.0 and getattr(self, given) != default:
                raise ConfigError(
                    f"{given} must be left at {default:g} when {rule} > 0 derives it (set {rule} = 0 to "
                    f"give {given}), got {given} = {getattr(self, given)!r} with {rule} = "
                    f"{getattr(self, rule):g}"
                )
        for lo, hi in (("verdict_force_degraded", "verdict_force_failed"),
                       ("verdict_losses_degraded", "verdict_losses_failed"),
                       ("verdict_chatter_degraded", "verdict_chatter_failed"),
                       ("verdict_null_degraded", "verdict_null_failed")):
            if getattr(self, hi) < getattr(self, lo):
                raise ConfigError(f"{hi} must be >= {lo} = {getattr(self, lo):g}, got {getattr(self, hi)!r}")
        for a, b in (("dropout_start", "dropout_end"), ("retract_start", "retract_end")):
            if getattr(self, b) < getattr(self, a):
                raise ConfigError(
                    f"{b} must be >= {a} = {getattr(self, a):g} s (window [start, end)), "
                    f"got {getattr(self, b)!r}"
                )
        if self.spike_amplitude != 0.0 and self.spike_period < self.dt:
            raise ConfigError(
                f"spike_period must be >= dt = {self.dt:g} s when spike_amplitude is set, "
                f"got {self.spike_period!r}"
            )
        if not _is_file(self.model):
            raise ConfigError(f"model must be an existing MJCF file, got {self.model!r}")
        for label, x2 in (("x2_start", self.x2_start), ("x2_final", self.x2_final), ("x2s(0)", 0.0)):
            if math.hypot(self.wall_x, x2) > ARM_REACH:
                raise ConfigError(
                    f"{label} must keep the tip (wall_x = {self.wall_x:g} m, x2) within the reachable "
                    f"workspace |x| <= {ARM_REACH:g} m, got x2 = {x2:g} m"
                )

    @property
    def n_steps(self) -> int:
        """Physics steps in the episode."""
        return int(round(self.duration / self.dt))

    @property
    def faults_on(self) -> bool:
        """Whether any injected fault is switched on."""
        return (
            self.dropout_end > self.dropout_start
            or self.spike_amplitude != 0.0
            or (self.retract_distance > 0.0 and self.retract_end > self.retract_start)
            or self.tau_limit > 0.0
            or self.stiffness_step > 0.0
        )

    def to_dict(self) -> dict[str, Any]:
        """Every parameter, by name (what a log's metadata records)."""
        return asdict(self)

    def with_overrides(self, overrides: dict[str, Any]) -> Scenario:
        """A copy with ``overrides`` (field name -> value, text or typed); unknown names refused."""
        for key in overrides:
            if key not in PARAMS:
                raise ConfigError(f"unknown scenario parameter {key!r}; allowed: {', '.join(sorted(PARAMS))}")
        return replace(self, **{k: coerce(FIELDS[k], v) for k, v in overrides.items()})


def _is_file(path: str) -> bool:
    """Whether ``path`` names a regular file (False for a NUL byte or an over-long name)."""
    try:
        return Path(path).is_file()
    except (OSError, ValueError):
        return False


FIELDS: Final[dict[str, Field[Any]]] = {f.name: f for f in fields(Scenario)}
PARAMS: Final[dict[str, Param]] = {name: f.metadata["param"] for name, f in FIELDS.items()}
"""Every scenario field's :class:`Param`, by name, in declaration order."""

_TRUE = ("true", "1", "yes", "on")
_FALSE = ("false", "0", "no", "off")


def coerce(f: Field[Any], value: Any) -> Any:
    """A CLI string or TOML value as the field's type, with a one-line error naming the field."""
    name, kind = f.name, f.type
    if kind == "float":
        if isinstance(value, bool):
            raise ConfigError(f"{name} must be {PARAMS[name].allowed()}, got {_short(value)}")
        try:
            return float(value)
        except (TypeError, ValueError, OverflowError):
            raise ConfigError(f"{name} must be {PARAMS[name].allowed()}, got {_short(value)}") from None
    if kind == "int":
        if isinstance(value, bool):
            raise ConfigError(f"{name} must be an integer, got {_short(value)}")
        if isinstance(value, int):
            return value
        try:
            return int(str(value), 10)
        except ValueError:
            raise ConfigError(f"{name} must be an integer, got {_short(value)}") from None
    if kind == "bool":
        if isinstance(value, bool):
            return value
        text = str(value).strip().lower() if isinstance(value, (str, int)) else None
        if text in _TRUE:
            return True
        if text in _FALSE:
            return False
        raise ConfigError(f"{name} must be true or false (also 1/0, yes/no, on/off), got {_short(value)}")
    if not isinstance(value, str):
        raise ConfigError(f"{name} must be a string, got {_short(value)}")
    return value


def _short(value: Any, limit: int = 80) -> str:
    """repr(value), cut to ``limit`` characters (a message stays one short line)."""
    try:
        text = repr(value)
    except ValueError:  # an int too long for str()
        return f"an integer of {value.bit_length()} bits"
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def check_value(f: Field[Any], value: Any) -> Any:
    """``value`` checked against the field's type and :class:`Param` (ConfigError naming it)."""
    p: Param = f.metadata["param"]
    name = f.name
    if f.type == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ConfigError(f"{name} must be {p.allowed()}, got {_short(value)}")
        v = float(value)
        if not p.admits(v):
            raise ConfigError(f"{name} must be {p.allowed()}, got {_short(value)}")
        return v
    if f.type == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{name} must be an integer, got {_short(value)}")
        if (p.lo is not None and value < p.lo) or (p.hi is not None and value > p.hi):
            raise ConfigError(f"{name} must be an integer in [{p.lo:.0f}, {p.hi:.0f}], got {_short(value)}")
        return value
    if f.type == "bool":
        if not isinstance(value, bool):
            raise ConfigError(f"{name} must be true or false, got {_short(value)}")
        return value
    if not isinstance(value, str):
        raise ConfigError(f"{name} must be a string, got {_short(value)}")
    if p.choices is not None and value not in p.choices:
        raise ConfigError(f"{name} must be {p.allowed()}, got {_short(value)}")
    return value


def label(name: str) -> str:
    """``wall_stiffness [N/m]``: a field's name and unit, for axes and tables."""
    unit = PARAMS[name].unit
    return f"{name} [{unit or '-'}]"


def markdown_table() -> str:
    """Every parameter as a Markdown table: name, default, unit, allowed values, meaning."""
    defaults = Scenario()
    lines = ["| parameter | default | unit | allowed | meaning |", "|---|---|---|---|---|"]
    for name, p in PARAMS.items():
        if name in ("name", "model"):
            continue
        f = FIELDS[name]
        default = getattr(defaults, name)
        if f.type == "float":
            allowed = (f"{'(' if p.gt else '['}{p.lo:g}, {p.hi:g}]{' or 0' if p.or_zero else ''}"
                       if p.lo is not None and p.hi is not None else p.allowed())
        elif f.type == "int":
            allowed = f"integer in [{p.lo:.0f}, {p.hi:.0f}]"
        elif f.type == "bool":
            allowed = "true, false"
        else:
            allowed = ", ".join(p.choices or ())
        shown = str(default).lower() if isinstance(default, bool) else f"{default:g}" if isinstance(
            default, float) else str(default)
        meaning = p.help.replace("|", "\\|")  # a bare | would end the cell
        lines.append(f"| `{name}` | {shown} | {p.unit or '-'} | {allowed} | {meaning} |")
    return "\n".join(lines) + "\n"
