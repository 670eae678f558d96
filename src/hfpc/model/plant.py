"""The MuJoCo plant of a scenario: the scene's MJCF with the wall set in N/m, friction and payload.

The physical arm is what the scenario says it is, independent of what the
controller believes (:mod:`hfpc.model.nominal`).
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import mujoco
import numpy as np

from hfpc.errors import ModelError
from hfpc.model.contact import solref_solimp
from hfpc.model.inputs import check_model_files

if TYPE_CHECKING:
    from hfpc.model.arm import Arm
    from hfpc.scenario import Scenario

TIP_SITE = "tip"
MAX_JOINTS = 3
"""Hinge joints a model may have: the scenario sets the friction of joints 1-3, and the step
record holds three values per joint signal (:data:`hfpc.sim.record.JOINTS`)."""
TOUCH_SENSOR = "tip_force"
CONTACT_PAIR = "tip_wall"
WALL_GEOM = "wall"
TIP_GEOM = "tip"

INTEGRATORS = {
    "Euler": mujoco.mjtIntegrator.mjINT_EULER,
    "RK4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicit": mujoco.mjtIntegrator.mjINT_IMPLICIT,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}


@dataclass(frozen=True)
class Plant:
    """A compiled plant and the ids hfpc uses.

    xml: the exact MJCF of this plant (after the stiffness, friction and payload
    edits), enough to re-run or inspect an episode on its own. inv_weight: A,
    the tip body's translational inverse weight [1/kg] (see hfpc.model.contact).
    lengths: per link, joint i -> joint i + 1 and the last joint -> tip [m], read from
    the compiled model (n = len(lengths) joints). tip_body: the body holding the tip site.
    """

    model: mujoco.MjModel
    xml: str
    tip_site: int
    tip_body: int
    touch_adr: int
    wall_geom: int
    pair: int
    inv_weight: float
    lengths: tuple[float, ...]

    @property
    def n(self) -> int:
        """Joints."""
        return len(self.lengths)

    @property
    def gravity(self) -> tuple[float, float, float]:
        """The model's gravity vector [m/s^2]."""
        gx, gy, gz = self.model.opt.gravity.tolist()
        return (gx, gy, gz)


@contextmanager
def no_control_callback() -> Iterator[None]:
    """Clear MuJoCo's process-global control callback for a block, then restore it.

    Compiling a spec and ``mj_forward`` run whatever callback is installed;
    building a plant must not call someone else's controller.
    """
    previous = mujoco.get_mjcb_control()
    mujoco.set_mjcb_control(None)
    try:
        with collected_warnings():
            yield
    finally:
        mujoco.set_mjcb_control(previous)


WARNINGS: list[str] = []
"""MuJoCo's warnings while a model was last parsed or compiled (see :func:`collected_warnings`)."""


@contextmanager
def collected_warnings() -> Iterator[list[str]]:
    """Keep MuJoCo's warnings of a block in :data:`WARNINGS` instead of letting its default
    handler print them and append them to ``MUJOCO_LOG.TXT`` in the current folder (e.g.
    "Must provide extension or content_type" for a model file without ``.xml``)."""
    previous = mujoco.get_mju_user_warning()
    WARNINGS.clear()
    mujoco.set_mju_user_warning(lambda text: WARNINGS.append(" ".join(str(text).split())))
    try:
        yield WARNINGS
    finally:
        mujoco.set_mju_user_warning(previous)


def load_spec(path: Path) -> mujoco.MjSpec:
    """Parse an MJCF into an MjSpec, with a one-line error if it is missing or malformed."""
    path = Path(path)
    if not path.is_file():
        raise ModelError(f"model file not found: {path}")
    check_model_files(path)  # a FIFO or a device among its files would hang MuJoCo
    try:
        return mujoco.MjSpec.from_file(str(path))
    except Exception as exc:  # MuJoCo raises ValueError with a multi-line text
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ModelError(f"cannot parse model file {path}: {first}") from None


_REQUIRED = (("site", TIP_SITE), ("geom", TIP_GEOM), ("geom", WALL_GEOM),
             ("sensor", TOUCH_SENSOR), ("pair", CONTACT_PAIR))  # fmt: skip


def build_plant(s: Scenario) -> Plant:
    """Compile the plant of ``s``: the wall's stiffness and damping set from N/m and N s/m,
    its face at ``wall_x``, joint friction, the integrator and step, and the tip payload."""
    with no_control_callback():
        return _build(s)


def _build(s: Scenario) -> Plant:
    path = Path(s.model)
    spec = load_spec(path)
    for kind, name in _REQUIRED:
        if getattr(spec, kind)(name) is None:
            raise ModelError(f"{kind} '{name}' does not exist in model file {path}")
    spec.option.timestep = s.dt
    spec.option.integrator = INTEGRATORS[s.integrator]
    joints = [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE]
    if not 2 <= len(joints) <= MAX_JOINTS:
        raise ModelError(f"model file {path} must have 2 to {MAX_JOINTS} hinge joints, got {len(joints)}")
    for joint, c in zip(joints, (s.friction1, s.friction2, s.friction3)[:len(joints)], strict=True):
        joint.damping = [float(c), 0.0, 0.0]  # MuJoCo 4: (linear, 0, 0)
    tip_body_name = spec.site(TIP_SITE).parent.name
    wall = spec.geom(WALL_GEOM)
    wall.pos = [s.wall_x + spec.geom(TIP_GEOM).size[0] + wall.size[0], wall.pos[1], wall.pos[2]]
    if s.payload > 0.0:
        tip = spec.site(TIP_SITE)
        body = spec.body(tip_body_name).add_body(name="payload", pos=list(tip.pos))
        body.mass = s.payload
        body.ipos = [0.0, 0.0, 0.0]  # at the tip (MjSpec's add_body does not reset it)
        body.inertia = [1e-6, 1e-6, 1e-6]
        body.explicitinertial = True
    try:
        model = spec.compile()
    except Exception as exc:
        raise ModelError(f"cannot compile model {path}: {str(exc).strip()}") from None
    tip_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tip_body_name)
    # A depends on the payload (the tip body's inverse weight with all its children),
    # so it is read from this compiled model and the spec recompiled with the contact set
    inv_weight = float(model.body_invweight0[tip_body, 0])
    solref, solimp = solref_solimp(s.wall_stiffness, s.wall_damping, inv_weight)
    pair = spec.pair(CONTACT_PAIR)
    pair.solref = solref
    pair.solimp = solimp
    pair.margin = 0.0
    pair.gap = 0.0
    model = spec.compile()
    if not np.isclose(model.body_invweight0[tip_body, 0], inv_weight, rtol=1e-12):
        raise ModelError("tip inverse weight changed on recompilation")
    sensor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, TOUCH_SENSOR)
    tip_site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, TIP_SITE)
    bodies = [int(model.jnt_bodyid[j]) for j in range(model.njnt)
              if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    lengths = (*(float(np.linalg.norm(model.body_pos[b])) for b in bodies[1:]),
               float(np.linalg.norm(model.site_pos[tip_site])))
    return Plant(
        model=model, xml=spec.to_xml(), tip_site=tip_site, tip_body=tip_body,
        touch_adr=int(model.sensor_adr[sensor]),
        wall_geom=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, WALL_GEOM),
        pair=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PAIR, CONTACT_PAIR),
        inv_weight=inv_weight, lengths=lengths,
    )  # fmt: skip


def compiled_arm(plant: Plant) -> Arm:
    """The arm model of the COMPILED MuJoCo model, everything it simulates included (a tip
    payload, body inertias, armature): each link's bodies lumped into one rigid body (mass,
    centre of mass, rotational inertia about the hinge axis through it), read at q = 0. The
    plant's truth for the unknown torque; ModelError if it is not a planar serial arm of
    :mod:`hfpc.model.arm` (the closed form for two joints, the n-link chain for more)."""
    from hfpc.model.arm import planar_arm

    m = plant.model
    d = mujoco.MjData(m)
    with no_control_callback():
        mujoco.mj_kinematics(m, d)
    hinges = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    if len(hinges) != m.nv or not 2 <= m.nv <= MAX_JOINTS:
        raise ModelError(f"compiled model must have 2 to {MAX_JOINTS} hinge joints and nv equal to them, "
                         f"got {len(hinges)}, {m.nv}")
    bodies = [int(m.jnt_bodyid[j]) for j in hinges]
    for j in hinges:
        if np.abs(m.jnt_pos[j]).max() > 1e-12:
            raise ModelError("hinge joints must sit at their body's origin")

    def subtree(root: int) -> set[int]:
        out = {root}
        for b in range(root + 1, m.nbody):
            if int(m.body_parentid[b]) in out:
                out.add(b)
        return out

    def lump(group: set[int], frame: int) -> tuple[float, float, float]:
        R, p = d.xmat[frame].reshape(3, 3), d.xpos[frame]
        mass = float(sum(m.body_mass[b] for b in group))
        coms = {b: R.T @ (d.xipos[b] - p) for b in group}
        c = sum(m.body_mass[b] * coms[b] for b in group) / mass
        inertia = np.zeros((3, 3))
        for b in group:
            Rb = R.T @ d.ximat[b].reshape(3, 3)
            dv = coms[b] - c
            inertia += Rb @ np.diag(m.body_inertia[b]) @ Rb.T
            inertia += m.body_mass[b] * (float(dv @ dv) * np.eye(3) - np.outer(dv, dv))
        if abs(c[1]) > 1e-9 or abs(c[2]) > 1e-9:
            raise ModelError(f"link's centre of mass {c.tolist()} is off its x axis")
        return mass, float(c[0]), float(inertia[1, 1])

    # link i: the bodies of joint i's subtree that joint i + 1 does not move
    links = [lump(subtree(b) - (subtree(bodies[i + 1]) if i + 1 < len(bodies) else set()), b)
             for i, b in enumerate(bodies)]
    ends = [d.xpos[b] for b in bodies[1:]] + [d.site_xpos[plant.tip_site]]
    lengths = tuple(float((d.xmat[b].reshape(3, 3).T @ (e - d.xpos[b]))[0])
                    for b, e in zip(bodies, ends, strict=True))
    x0 = d.xpos[bodies[0]]
    return planar_arm(
        masses=tuple(v[0] for v in links), com=tuple(v[1] for v in links), lengths=lengths,
        inertias=tuple(v[2] for v in links),
        armature=tuple(float(m.dof_armature[int(m.jnt_dofadr[j])]) for j in hinges),
        g=float(-m.opt.gravity[2]), x0=(float(x0[0]), float(x0[2])),
    )  # fmt: skip


def joint_damping(plant: Plant) -> tuple[float, ...]:
    """The compiled model's viscous joint damping [N m s/rad] per joint (the paper's friction F_e)."""
    return tuple(float(v) for v in plant.model.dof_damping.tolist())
