"""Build the MuJoCo plant from the MJCF: wall contact set from N/m, optional tip payload."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

from hfpc.errors import ConfigError, ModelError, check_finite, check_nonnegative, check_positive
from hfpc.plant.contact import ContactParams, solref_solimp

DEFAULT_MODEL = Path(__file__).resolve().parents[3] / "models" / "two_link_arm.xml"
"""The project's arm (models/two_link_arm.xml)."""

TIP_BODY = "link2"
TIP_SITE = "tip"
TOUCH_SENSOR = "tip_force"
CONTACT_PAIR = "tip_wall"
WALL_GEOM = "wall"
TIP_GEOM = "tip"


@dataclass(frozen=True)
class PlantParams:
    """What the physical arm is, independent of what the controller believes.

    model_path: the MJCF. contact: the wall's spring-damper. payload: a point
    mass [kg] at the tip, in the plant only. dt: physics step [s].
    integrator: MuJoCo integrator name ("Euler", "RK4", "implicitfast", "implicit").
    friction: viscous joint friction per joint [N m s/rad], set as MuJoCo
    joint damping; None keeps the MJCF's (the paper's 5.3 and 2.4).
    wall_x: x1e, where the tip point touches the wall [m]; None keeps the MJCF's
    (0.61 m). The wall geom is moved so that its face is at wall_x + tip radius.
    """

    model_path: Path = DEFAULT_MODEL
    contact: ContactParams = field(default_factory=ContactParams)
    payload: float = 0.0
    dt: float = 0.001
    integrator: str = "Euler"
    friction: tuple[float, ...] | None = None
    wall_x: float | None = None

    def __post_init__(self) -> None:
        check_nonnegative("payload", self.payload, "kg")
        check_positive("dt", self.dt, "s")
        for i, c in enumerate(self.friction or ()):
            check_nonnegative(f"friction{i + 1}", c, "N m s/rad")
        if self.wall_x is not None:
            check_finite("wall_x", self.wall_x, "m")
        if self.integrator not in INTEGRATORS:
            raise ConfigError(f"integrator must be one of {sorted(INTEGRATORS)}, got {self.integrator!r}")


INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}


@dataclass(frozen=True)
class Plant:
    """A compiled plant and the ids hfpc uses.

    xml: the exact MJCF of this plant (after stiffness, payload and friction
    edits), enough to re-run or inspect an episode on its own.
    """

    model: mujoco.MjModel
    params: PlantParams
    xml: str
    tip_site: int
    tip_body: int
    touch_adr: int
    inv_weight: float

    def new_data(self) -> mujoco.MjData:
        """A fresh MjData at the ``home`` keyframe if there is one."""
        data = mujoco.MjData(self.model)
        key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, "home")
        if key >= 0:
            mujoco.mj_resetDataKeyframe(self.model, data, key)
        with no_control_callback():
            mujoco.mj_forward(self.model, data)
        return data


@contextmanager
def no_control_callback() -> Iterator[None]:
    """Clear MuJoCo's process-global control callback for a block, then restore it.

    Compiling a spec and ``mj_forward`` run whatever callback is installed;
    building a plant must not call someone else's controller.
    """
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(None)
    try:
        yield
    finally:
        mujoco.set_mjcb_control(previous)


def load_spec(path: Path) -> mujoco.MjSpec:
    """Parse an MJCF into an MjSpec, with a one-line error if it is missing or malformed."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"model file not found: {path}")
    try:
        return mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # MuJoCo raises ValueError with a multi-line text
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ModelError(f"cannot parse model file {path}: {first}") from None


def _require(spec: mujoco.MjSpec, kind: str, name: str, path: Path) -> None:
    found = {
        "body": spec.body,
        "site": spec.site,
        "geom": spec.geom,
        "sensor": spec.sensor,
        "pair": spec.pair,
    }[kind](name)
    if found is None:
        raise ModelError(f"{kind} '{name}' does not exist in model file {path}")


def build_plant(params: PlantParams | None = None) -> Plant:
    """Compile the plant of ``params``: contact set from N/m, payload and friction edited in the spec."""
    with no_control_callback():
        return _build(params or PlantParams())


def _build(params: PlantParams) -> Plant:
    spec = load_spec(params.model_path)
    for kind, name in (
        ("body", TIP_BODY),
        ("site", TIP_SITE),
        ("geom", TIP_GEOM),
        ("geom", WALL_GEOM),
        ("sensor", TOUCH_SENSOR),
        ("pair", CONTACT_PAIR),
    ):
        _require(spec, kind, name, params.model_path)
    spec.option.timestep = params.dt
    spec.option.integrator = INTEGRATORS[params.integrator]
    if params.friction is not None:
        joints = [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE]
        if len(joints) != len(params.friction):
            raise ConfigError(
                f"friction must give one value per joint ({len(joints)}), got {len(params.friction)}"
            )
        for joint, c in zip(joints, params.friction, strict=True):
            joint.damping = [float(c), 0.0, 0.0]  # MuJoCo 4: (linear, 0, 0)
    if params.wall_x is not None:
        wall = spec.geom(WALL_GEOM)
        wall.pos = [params.wall_x + spec.geom(TIP_GEOM).size[0] + wall.size[0], wall.pos[1], wall.pos[2]]
    if params.payload > 0.0:
        tip = spec.site(TIP_SITE)
        body = spec.body(TIP_BODY).add_body(name="payload", pos=list(tip.pos))
        body.mass = params.payload
        body.inertia = [1e-6, 1e-6, 1e-6]
        body.explicitinertial = True
    try:
        model = spec.compile()
    except Exception as exc:
        raise ModelError(f"cannot compile model {params.model_path}: {str(exc).strip()}") from None
    tip_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TIP_BODY)
    # A depends on the payload (it is the tip body's inverse weight with all its
    # children), so it is read from this compiled model and the spec recompiled.
    inv_weight = float(model.body_invweight0[tip_body, 0])
    solref, solimp = solref_solimp(params.contact, inv_weight)
    pair = spec.pair(CONTACT_PAIR)
    pair.solref = solref
    pair.solimp = solimp
    pair.margin = 0.0
    pair.gap = 0.0
    model = spec.compile()
    if not np.isclose(model.body_invweight0[tip_body, 0], inv_weight, rtol=1e-12):
        raise ModelError("tip inverse weight changed on recompilation")
    sensor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, TOUCH_SENSOR)
    return Plant(
        model=model,
        params=params,
        xml=spec.to_xml(),
        tip_site=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, TIP_SITE),
        tip_body=tip_body,
        touch_adr=int(model.sensor_adr[sensor]),
        inv_weight=inv_weight,
    )
