"""Scenarios: every parameter of an episode in one flat, frozen, validated record.

A scenario is flat on purpose: each field is one thing a user may change from
the command line (``--wall-stiffness 2e4``), a TOML file (``wall_stiffness =
2e4``) or a sweep grid, and each is written to the episode's log metadata.
Presets are named scenarios; ``paper`` holds the paper's Section 5 values
literally.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from hfpc.control.raibert_craig import RaibertCraigParams
from hfpc.errors import ConfigError, check_finite, check_nonnegative, check_positive
from hfpc.plant.model import DEFAULT_MODEL, INTEGRATORS

PLANTS = ("mujoco", "ideal")
_RC = RaibertCraigParams()
CONTROLLERS = ("paper", "model", "model+nn", "model+bound", "raibert-craig")


@dataclass(frozen=True)
class Scenario:
    """One episode, fully specified. Units in brackets; paper values as defaults.

    Plant (the physical arm; unknown to the controller):
      wall_stiffness [N/m], wall_damping [N s/m], wall_x: x1e [m];
      payload: point mass at the tip [kg]; friction1, friction2: viscous joint
      friction [N m s/rad]; disturbance: amplitude A of T_d = A [cos wt, sin wt]
      [N m], disturbance_freq: w [rad/s]; sensor_noise: std of additive force
      noise [N] (seeded), sensor_bias [N].
    Controller's belief: nominal_stiffness: the kappa in P and P+ [N/m];
      mass_scale: nominal link masses and inertias relative to the plant's.
    Controller: controller (one of CONTROLLERS); lam [1/s]; kd [N m s/rad];
      gamma_w, gamma_phi; n_centres, centre_range, sigma; seed (RBF centres and
      sensor noise).
    Deviations from the paper (0 / False = literal paper): input_norm: divide the
      RBF input y = [r, F, q, dq] by [1 rad/s, 1 rad/s, |force_mean| N, 1 rad,
      1 rad, 1 rad/s, 1 rad/s] so every entry is O(1); boundary_layer: eps of the
      robust term -beta r / (|r| + eps) [rad/s]; phi_leakage: sigma_phi of
      dphi = Gamma_phi (Q |r| - sigma_phi phi) [1/s-like].
    Raibert-Craig baseline (controller "raibert-craig", see
      hfpc.control.raibert_craig): rc_kp_force [-], rc_ki_force [1/s],
      rc_kv_force [N s/m], rc_integral_limit [N], rc_kp_pos [N/m], rc_kd_pos [N s/m].
    Reference: force_mean [N], force_amp (relative), force_freq [rad/s];
      x2_final [m], x2_tau [s].
    Singularity: singular_sigma [m/rad] (0 = off): below this sigma_min(H) the
      controller uses a damped least-squares inverse (HfpcParams.singular_sigma).
    Faults (hfpc.sim.faults; all off by default): dropout_start, dropout_end [s]
      (the force reading is 0 N in [start, end)); spike_amplitude [N] added to the
      reading for one step every spike_period [s]; retract_distance [m]: the wall
      moves away for retract_start <= t < retract_end [s]; tau_limit [N m]: applied
      torque clipped to +-limit (0 = none); stiffness_step [N/m]: the true wall
      stiffness from stiffness_step_time [s] on (0 = none).
    Run: plant (one of PLANTS), duration [s], dt [s], integrator (MuJoCo),
      x2_start: initial tip height on the wall [m] (at rest, touching with zero
      force), model: the MJCF path.
    """

    name: str = "paper"
    plant: str = "mujoco"
    controller: str = "paper"
    duration: float = 15.0
    dt: float = 0.001
    integrator: str = "Euler"
    seed: int = 0
    model: str = str(DEFAULT_MODEL)
    # plant
    wall_stiffness: float = 1.0e4
    wall_damping: float = 0.0
    wall_x: float = 0.61
    payload: float = 0.0
    friction1: float = 5.3
    friction2: float = 2.4
    disturbance: float = 80.0
    disturbance_freq: float = 2.0
    sensor_noise: float = 0.0
    sensor_bias: float = 0.0
    # controller's belief
    nominal_stiffness: float = 1.0e4
    mass_scale: float = 1.0
    # controller
    lam: float = 100.0
    kd: float = 200.0
    gamma_w: float = 10.0
    gamma_phi: float = 5.0
    n_centres: int = 10
    centre_range: float = 2.0
    sigma: float = 0.2
    # deviations from the paper (defaults: literal paper)
    input_norm: bool = False
    boundary_layer: float = 0.0
    phi_leakage: float = 0.0
    # Raibert-Craig baseline gains
    rc_kp_force: float = _RC.kp_force
    rc_ki_force: float = _RC.ki_force
    rc_kv_force: float = _RC.kv_force
    rc_integral_limit: float = _RC.integral_limit
    rc_kp_pos: float = _RC.kp_pos
    rc_kd_pos: float = _RC.kd_pos
    # reference
    force_mean: float = 20.0
    force_amp: float = 0.5
    force_freq: float = 1.0
    x2_final: float = 0.5
    x2_tau: float = 1.0
    # initial state
    x2_start: float = 0.0
    # near-singular H: damped least-squares inverse below this sigma_min [m/rad] (0 = off)
    singular_sigma: float = 0.02
    # injected faults (hfpc.sim.faults; all off by default)
    dropout_start: float = 0.0
    dropout_end: float = 0.0
    spike_amplitude: float = 0.0
    spike_period: float = 0.0
    retract_distance: float = 0.0
    retract_start: float = 0.0
    retract_end: float = 0.0
    tau_limit: float = 0.0
    stiffness_step: float = 0.0
    stiffness_step_time: float = 0.0

    def __post_init__(self) -> None:
        _choice("plant", self.plant, PLANTS)
        _choice("controller", self.controller, CONTROLLERS)
        _choice("integrator", self.integrator, tuple(INTEGRATORS))
        for f in fields(self):
            v = getattr(self, f.name)
            if f.type == "float":
                object.__setattr__(self, f.name, check_finite(f.name, v))
            elif f.type == "int" and (isinstance(v, bool) or not isinstance(v, int)):
                raise ConfigError(f"{f.name} must be an integer, got {v!r}")
            elif f.type == "bool" and not isinstance(v, bool):
                raise ConfigError(f"{f.name} must be true or false, got {v!r}")
        for name in (
            "duration",
            "dt",
            "wall_stiffness",
            "nominal_stiffness",
            "mass_scale",
            "lam",
            "gamma_w",
            "gamma_phi",
            "centre_range",
            "sigma",
            "x2_tau",
            "rc_kp_pos",
        ):
            check_positive(name, getattr(self, name))
        for name in (
            "wall_damping",
            "payload",
            "friction1",
            "friction2",
            "disturbance",
            "sensor_noise",
            "kd",
            "force_amp",
            "force_freq",
            "disturbance_freq",
            "boundary_layer",
            "phi_leakage",
            "rc_kp_force",
            "rc_ki_force",
            "rc_kv_force",
            "rc_integral_limit",
            "rc_kd_pos",
        ):
            check_nonnegative(name, getattr(self, name))
        if self.n_centres < 1:
            raise ConfigError(f"n_centres must be an integer >= 1, got {self.n_centres!r}")
        if self.seed < 0:
            raise ConfigError(f"seed must be an integer >= 0, got {self.seed!r}")
        if self.dt > MAX_DT:
            raise ConfigError(f"dt must be in (0, {MAX_DT}] s for a stable contact, got {self.dt!r}")
        if self.duration < self.dt:
            raise ConfigError(f"duration must be >= dt = {self.dt} s, got {self.duration!r}")
        # the stiffest wall a step can integrate: omega dt <= 0.5 with the arm's lightest
        # effective mass along the normal (about 11 kg at the tip)
        omega = math.sqrt(self.wall_stiffness / 11.36)
        if omega * self.dt > 0.5:
            raise ConfigError(
                f"dt must be <= {0.5 / omega:.3g} s for wall_stiffness {self.wall_stiffness:g} N/m "
                f"(omega dt <= 0.5), got {self.dt!r}"
            )
        if not Path(self.model).is_file():
            raise ConfigError(f"model must be an existing MJCF file, got {self.model!r}")
        self._check_reachable()
        self._check_faults()

    def _check_faults(self) -> None:
        """The fault fields (hfpc.sim.faults.FaultParams) and the singularity threshold."""
        from hfpc.sim.faults import FAULT_FIELDS, FaultParams

        check_nonnegative("singular_sigma", self.singular_sigma)
        FaultParams(**{k: getattr(self, k) for k in FAULT_FIELDS})
        if self.stiffness_step > 0.0:
            omega = math.sqrt(self.stiffness_step / 11.36)
            if omega * self.dt > 0.5:
                raise ConfigError(
                    f"stiffness_step must be <= {0.25 * 11.36 / self.dt**2:.4g} N/m at dt = {self.dt:g} s "
                    f"(omega dt <= 0.5), got {self.stiffness_step!r}"
                )

    def _check_reachable(self) -> None:
        """x2s runs monotonically from 0 to x2_final along the wall: both ends and the
        start must be inside the two-link workspace (the paper arm: |x| <= 0.864 m)."""
        from hfpc.dynamics import two_link_ik

        for label, x2 in (("x2_start", self.x2_start), ("x2_final", self.x2_final), ("x2s(0)", 0.0)):
            try:
                two_link_ik((self.wall_x, x2), ARM_LENGTHS)
            except ConfigError:
                reach = ARM_LENGTHS[0] + ARM_LENGTHS[1]
                raise ConfigError(
                    f"{label} must keep the tip (wall_x = {self.wall_x:g} m, x2) within the reachable "
                    f"workspace |x| <= {reach:g} m, got x2 = {x2:g} m"
                ) from None

    @property
    def n_steps(self) -> int:
        """Physics steps in the episode."""
        return int(round(self.duration / self.dt))

    def to_dict(self) -> dict[str, Any]:
        """Every parameter, by name (what a log's metadata records)."""
        return asdict(self)

    def with_overrides(self, overrides: dict[str, Any]) -> Scenario:
        """A copy with ``overrides`` (field name -> value); unknown names are refused."""
        known = {f.name: f for f in fields(self)}
        for key in overrides:
            if key not in known:
                raise ConfigError(f"unknown scenario parameter {key!r}; allowed: {', '.join(sorted(known))}")
        coerced = {k: coerce(known[k].type, k, v) for k, v in overrides.items()}
        return replace(self, **coerced)


ARM_LENGTHS = (0.432, 0.432)
"""Link lengths of the project's arm [m], for the workspace check."""

MAX_DT = 0.01
"""Largest physics step accepted [s]."""


def _choice(name: str, value: str, allowed: tuple[str, ...]) -> None:
    if value not in allowed:
        raise ConfigError(f"{name} must be one of {', '.join(allowed)}, got {value!r}")


def coerce(kind: object, name: str, value: Any) -> Any:
    """Convert a CLI string or TOML value to a field's type, with a one-line error."""
    if kind == "float":
        if isinstance(value, bool):
            raise ConfigError(f"{name} must be a finite number, got {value!r}")
        try:
            return float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{name} must be a finite number, got {value!r}") from None
    if kind == "int":
        if isinstance(value, bool):
            raise ConfigError(f"{name} must be an integer, got {value!r}")
        if isinstance(value, int):
            return value
        try:
            return int(str(value), 10)
        except ValueError:
            raise ConfigError(f"{name} must be an integer, got {value!r}") from None
    if kind == "bool":
        if isinstance(value, bool):
            return value
        text = str(value).strip().lower() if isinstance(value, (str, int)) else None
        if text in _TRUE:
            return True
        if text in _FALSE:
            return False
        raise ConfigError(f"{name} must be true or false (also 1/0, yes/no, on/off), got {value!r}")
    if not isinstance(value, str):
        raise ConfigError(f"{name} must be a string, got {value!r}")
    return value


_TRUE = ("true", "1", "yes", "on")
_FALSE = ("false", "0", "no", "off")


IMPROVED: dict[str, Any] = {
    "gamma_phi": 50.0,
    "lam": 200.0,
    "boundary_layer": 0.1,
    "phi_leakage": 0.001,
}
"""The ``improved`` preset's deviations from ``paper`` (each measured on its own, see README)."""

PRESETS: dict[str, Scenario] = {
    "paper": Scenario(),
    "improved": Scenario(name="improved", **IMPROVED),
}
"""Named scenarios. ``paper``: Section 5 literally (15 s, kappa = 1e4 N/m,
lambda = 100, K_d = 200 I, Gamma_W = 10 I, Gamma_phi = 5 I, N = 10, sigma = 0.2,
T_d amplitude 80 N m, friction 5.3 / 2.4 N m s/rad), starting at rest with
the tip touching the wall at x2 = 0 with zero force (the paper does not give
an initial state)."""


def preset(name: str) -> Scenario:
    """The named preset, or a ConfigError listing the names."""
    if name not in PRESETS:
        raise ConfigError(f"preset must be one of {', '.join(sorted(PRESETS))}, got {name!r}")
    return PRESETS[name]


def load_toml(path: Path, base: Scenario | None = None) -> Scenario:
    """A scenario from a TOML file of ``key = value`` lines; ``preset = "name"`` picks the base."""
    import tomllib

    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"scenario file not found: {path}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"scenario file {path} is not valid TOML: {exc}") from None
    base_name = data.pop("preset", None)
    scenario = preset(str(base_name)) if base_name is not None else (base or Scenario())
    for key, value in data.items():
        if isinstance(value, dict):
            raise ConfigError(f"scenario file {path}: tables are not allowed, got [{key}]")
    return scenario.with_overrides(data)
