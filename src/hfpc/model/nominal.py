"""The controller's nominal arm: Pinocchio reads the arm's MJCF, the closed form evaluates it.

Pinocchio's MJCF reader takes bodies, inertials, joints and sites but not
``<option gravity>`` (it keeps 9.81 m/s^2), so gravity is passed in from the
compiled MuJoCo plant. Joint damping (the plant's friction) is read by
Pinocchio but is no part of M, V_m or G: the controller does not know it.
``mass_scale`` s scales every link's mass and rotational inertia: the
controller believes the arm is s times as heavy; the plant is unchanged.

The parameters of the arm model (:class:`~hfpc.model.arm.TwoLinkArm` for two
joints, :class:`~hfpc.model.arm.PlanarArm` for more) are read from the Pinocchio
model, which must be the planar serial arm those describe (anything else is
refused with ModelError, naming what differs):

- n >= 2 revolute joints in a serial chain, every axis (0, -1, 0) in its
  unrotated joint frame (a positive angle lifts the arm in the x-z plane);
- joints 2..n and each link's centre of mass on the x axis of their parent
  frame; joint 1 anywhere in the x-z plane;
- the tip frame on joint n's x axis; gravity (0, 0, -g).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from hfpc.errors import ModelError
from hfpc.model.arm import Arm, planar_arm

TIP_FRAME = "tip"
"""The task point: a site of the arm's MJCF, a frame of its Pinocchio model."""

_AXIS = np.array([0.0, -1.0, 0.0])
_TOL = 1e-12


def load_pinocchio(arm_path: Path, mass_scale: float, gravity: tuple[float, float, float]) -> pin.Model:
    """The Pinocchio model of the arm file, ``mass_scale`` applied, gravity [m/s^2] set."""
    path = Path(arm_path)
    if not path.is_file():
        raise ModelError(f"model file not found: {path}")
    try:
        model = pin.buildModelFromMJCF(str(path))
    except Exception as exc:
        raise ModelError(f"Pinocchio cannot read model file {path}: {exc}") from None
    model.gravity.linear = np.array(gravity, dtype=float)
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        model.inertias[i] = pin.Inertia(
            inertia.mass * mass_scale, inertia.lever, inertia.inertia * mass_scale)
    if not model.existFrame(TIP_FRAME):
        raise ModelError(
            f"frame '{TIP_FRAME}' does not exist in model file {path}. "
            f"Available: {[f.name for f in model.frames]}"
        )
    return model


def nominal_arm(arm_path: Path, mass_scale: float, gravity: tuple[float, float, float]) -> Arm:
    """The closed-form arm the controller believes in (see the module docstring)."""
    return arm_from_pinocchio(load_pinocchio(arm_path, mass_scale, gravity))


def arm_from_pinocchio(model: pin.Model, tip_frame: str = TIP_FRAME) -> Arm:
    """The planar arm (:func:`~hfpc.model.arm.planar_arm`: the closed form for two joints, the
    n-link chain for more) of a Pinocchio model; ModelError if it is not one."""

    def refuse(why: str) -> ModelError:
        return ModelError(f"not a planar serial arm for the closed-form model: {why}")

    n = model.nv
    if n < 2 or model.nq != n or model.njoints != n + 1:
        raise refuse(f"nq={model.nq}, nv={model.nv}, njoints={model.njoints} (want n, n, n + 1 with n >= 2)")
    if list(model.parents) != [0, *range(n)]:
        raise refuse(f"joint parents {list(model.parents)} (want a serial chain {[0, *range(n)]})")
    for i in range(1, n + 1):
        axis = _revolute_axis(model, i)
        if axis is None or not np.allclose(axis, _AXIS, rtol=0.0, atol=_TOL):
            raise refuse(f"joint {i} is {model.joints[i].shortname()} with axis {axis} "
                         f"(want revolute about (0, -1, 0))")  # fmt: skip
        if not np.allclose(model.jointPlacements[i].rotation, np.eye(3), rtol=0.0, atol=_TOL):
            raise refuse(f"joint {i}'s frame is rotated")
        lever = model.inertias[i].lever
        if abs(lever[1]) > _TOL or abs(lever[2]) > _TOL:
            raise refuse(f"link {i}'s centre of mass {lever.tolist()} is off its x axis")
    p1 = model.jointPlacements[1].translation
    if abs(p1[1]) > _TOL:
        raise refuse(f"joint 1 at {p1.tolist()} is out of the x-z plane")
    for i in range(2, n + 1):
        p = model.jointPlacements[i].translation
        if abs(p[1]) > _TOL or abs(p[2]) > _TOL:
            raise refuse(f"joint {i} at {p.tolist()} is off link {i - 1}'s x axis")
    if not model.existFrame(tip_frame):
        raise refuse(f"no frame '{tip_frame}'")
    frame = model.frames[model.getFrameId(tip_frame)]
    tip = frame.placement.translation
    if frame.parentJoint != n or abs(tip[1]) > _TOL or abs(tip[2]) > _TOL:
        raise refuse(f"tip frame on joint {frame.parentJoint} at {tip.tolist()} "
                     f"(want joint {n}, on its x axis)")
    grav = np.asarray(model.gravity.linear, dtype=float)
    if abs(grav[0]) > _TOL or abs(grav[1]) > _TOL:
        raise refuse(f"gravity {grav.tolist()} is not along -z")
    links = [model.inertias[i] for i in range(1, n + 1)]
    lengths = [float(model.jointPlacements[i].translation[0]) for i in range(2, n + 1)] + [float(tip[0])]
    return planar_arm(
        masses=tuple(float(li.mass) for li in links), com=tuple(float(li.lever[0]) for li in links),
        lengths=tuple(lengths),
        # rotational inertia about the centre of mass and the hinge (y) axis
        inertias=tuple(float(li.inertia[1, 1]) for li in links),
        armature=tuple(float(v) for v in np.asarray(model.armature, dtype=float)),
        g=float(-grav[2]), x0=(float(p1[0]), float(p1[2])),
    )  # fmt: skip


def _revolute_axis(model: pin.Model, i: int) -> np.ndarray | None:
    """The unit axis of revolute joint i in its frame, or None if it is not revolute."""
    name = model.joints[i].shortname()
    fixed = {"JointModelRX": (1.0, 0.0, 0.0), "JointModelRY": (0.0, 1.0, 0.0),
             "JointModelRZ": (0.0, 0.0, 1.0)}
    if name in fixed:
        return np.array(fixed[name])
    if name == "JointModelRevoluteUnaligned":
        return np.asarray(model.joints[i].extract().axis, dtype=float)
    return None
