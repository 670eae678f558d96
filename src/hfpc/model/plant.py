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
    from hfpc.model.arm import TwoLinkArm
    from hfpc.scenario import Scenario

TIP_BODY = "link2"
LINK2_BODY = "link2"
TIP_SITE = "tip"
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
    lengths: (l1, l2) [m] read from the compiled model.
    """

    model: mujoco.MjModel
    xml: str
    tip_site: int
    tip_body: int
    touch_adr: int
    wall_geom: int
    pair: int
    inv_weight: float
    lengths: tuple[float, float]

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


_REQUIRED = (("body", TIP_BODY), ("site", TIP_SITE), ("geom", TIP_GEOM), ("geom", WALL_GEOM),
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
    if len(joints) != 2:
        raise ModelError(f"model file {path} must have 2 hinge joints, got {len(joints)}")
    for joint, c in zip(joints, (s.friction1, s.friction2), strict=True):
        joint.damping = [float(c), 0.0, 0.0]  # MuJoCo 4: (linear, 0, 0)
    wall = spec.geom(WALL_GEOM)
    wall.pos = [s.wall_x + spec.geom(TIP_GEOM).size[0] + wall.size[0], wall.pos[1], wall.pos[2]]
    if s.payload > 0.0:
        tip = spec.site(TIP_SITE)
        body = spec.body(TIP_BODY).add_body(name="payload", pos=list(tip.pos))
        body.mass = s.payload
        body.ipos = [0.0, 0.0, 0.0]  # at the tip (MjSpec's add_body does not reset it)
        body.inertia = [1e-6, 1e-6, 1e-6]
        body.explicitinertial = True
    try:
        model = spec.compile()
    except Exception as exc:
        raise ModelError(f"cannot compile model {path}: {str(exc).strip()}") from None
    tip_body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TIP_BODY)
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
    link2 = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, LINK2_BODY)
    tip_site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, TIP_SITE)
    lengths = (float(np.linalg.norm(model.body_pos[link2])), float(np.linalg.norm(model.site_pos[tip_site])))
    return Plant(
        model=model, xml=spec.to_xml(), tip_site=tip_site, tip_body=tip_body,
        touch_adr=int(model.sensor_adr[sensor]),
        wall_geom=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, WALL_GEOM),
        pair=mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_PAIR, CONTACT_PAIR),
        inv_weight=inv_weight, lengths=lengths,
    )  # fmt: skip


def compiled_arm(plant: Plant) -> TwoLinkArm:
    """The closed-form arm of the COMPILED MuJoCo model, everything it simulates included
    (a tip payload, body inertias, armature): each link's bodies lumped into one rigid
    body (mass, centre of mass, rotational inertia about the hinge axis through it), read
    at q = 0. The plant's truth for the unknown torque; ModelError if it is not the planar
    two-link arm of :class:`~hfpc.model.arm.TwoLinkArm`."""
    from hfpc.model.arm import TwoLinkArm

    m = plant.model
    d = mujoco.MjData(m)
    with no_control_callback():
        mujoco.mj_kinematics(m, d)
    hinges = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    if len(hinges) != 2 or m.nv != 2:
        raise ModelError(f"compiled model must have 2 hinge joints and nv = 2, got {len(hinges)}, {m.nv}")
    b1, b2 = (int(m.jnt_bodyid[j]) for j in hinges)
    for j in hinges:
        if np.abs(m.jnt_pos[j]).max() > 1e-12:
            raise ModelError("hinge joints must sit at their body's origin")

    def subtree(root: int) -> set[int]:
        out = {root}
        for b in range(root + 1, m.nbody):
            if int(m.body_parentid[b]) in out:
                out.add(b)
        return out

    def lump(bodies: set[int], frame: int) -> tuple[float, float, float]:
        R, p = d.xmat[frame].reshape(3, 3), d.xpos[frame]
        mass = float(sum(m.body_mass[b] for b in bodies))
        coms = {b: R.T @ (d.xipos[b] - p) for b in bodies}
        c = sum(m.body_mass[b] * coms[b] for b in bodies) / mass
        inertia = np.zeros((3, 3))
        for b in bodies:
            Rb = R.T @ d.ximat[b].reshape(3, 3)
            dv = coms[b] - c
            inertia += Rb @ np.diag(m.body_inertia[b]) @ Rb.T
            inertia += m.body_mass[b] * (float(dv @ dv) * np.eye(3) - np.outer(dv, dv))
        if abs(c[1]) > 1e-9 or abs(c[2]) > 1e-9:
            raise ModelError(f"link's centre of mass {c.tolist()} is off its x axis")
        return mass, float(c[0]), float(inertia[1, 1])

    link2 = subtree(b2)
    m1, lc1, a1 = lump(subtree(b1) - link2, b1)
    m2, lc2, a2 = lump(link2, b2)
    R1 = d.xmat[b1].reshape(3, 3)
    l1 = float((R1.T @ (d.xpos[b2] - d.xpos[b1]))[0])
    R2 = d.xmat[b2].reshape(3, 3)
    lt = float((R2.T @ (d.site_xpos[plant.tip_site] - d.xpos[b2]))[0])
    dof1, dof2 = (int(m.jnt_dofadr[j]) for j in hinges)
    x0 = d.xpos[b1]
    return TwoLinkArm(m1=m1, m2=m2, lc1=lc1, lc2=lc2, l1=l1, lt=lt, a1=a1, a2=a2,
                      r1=float(m.dof_armature[dof1]), r2=float(m.dof_armature[dof2]),
                      g=float(-m.opt.gravity[2]), x0=(float(x0[0]), float(x0[2])))  # fmt: skip


def joint_damping(plant: Plant) -> tuple[float, float]:
    """The compiled model's viscous joint damping [N m s/rad] (the paper's friction F_e)."""
    dmp = plant.model.dof_damping.tolist()
    return (float(dmp[0]), float(dmp[1]))
