"""The controller's nominal model: Pinocchio built from the same MJCF as the plant.

Pinocchio's MJCF reader takes bodies, inertials, joints and sites but not
``<option gravity>`` (it keeps 9.81 m/s^2), so gravity is copied from MuJoCo.
Joint damping (the plant's friction) is read by Pinocchio but used by none of
the terms below: the controller does not know it.

``mass_scale`` s scales every link's mass and rotational inertia: the
controller believes the arm is s times as heavy; the plant is unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

from hfpc.dynamics import Array, Terms
from hfpc.errors import ConfigError, ModelError, check_positive
from hfpc.plant.model import DEFAULT_MODEL, TIP_SITE, no_control_callback

_WORLD_ALIGNED = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
TASK_ROWS = (0, 2)
"""World x (the paper's x1) and world z (x2) rows of a 6-D Jacobian."""


@dataclass(frozen=True)
class NominalParams:
    """model_path: the MJCF. mass_scale: the controller's belief of link masses
    and inertias, relative to the file (1 = exact). tip_frame: the task point.
    gravity: the gravity vector [m/s^2]; None compiles ``model_path`` with MuJoCo
    to read its ``<option gravity>`` (a caller that has compiled the same file
    already, :func:`hfpc.sim.factory.make_sim`, passes the plant's)."""

    model_path: Path = DEFAULT_MODEL
    mass_scale: float = 1.0
    tip_frame: str = TIP_SITE
    gravity: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        check_positive("mass_scale", self.mass_scale)
        if self.gravity is not None:
            g = tuple(float(v) for v in self.gravity)
            if len(g) != 3 or not all(np.isfinite(g)):
                raise ConfigError(f"gravity must be 3 finite numbers [m/s^2] or None, got {self.gravity!r}")
            object.__setattr__(self, "gravity", g)


class PinocchioArm:
    """:class:`hfpc.dynamics.Dynamics` from Pinocchio: M, V_m, G, x, H and dH at (q, dq)."""

    def __init__(self, params: NominalParams | None = None) -> None:
        self.params = params or NominalParams()
        path = Path(self.params.model_path)
        if not path.is_file():
            raise ModelError(f"model file not found: {path}")
        try:
            model = pin.buildModelFromMJCF(str(path))
        except Exception as exc:
            raise ModelError(f"Pinocchio cannot read model file {path}: {exc}") from None
        g = self.params.gravity
        model.gravity.linear = _mujoco_gravity(path) if g is None else np.array(g)
        s = self.params.mass_scale
        for i in range(1, model.njoints):
            inertia = model.inertias[i]
            model.inertias[i] = pin.Inertia(inertia.mass * s, inertia.lever, inertia.inertia * s)
        if not model.existFrame(self.params.tip_frame):
            raise ModelError(
                f"frame '{self.params.tip_frame}' does not exist in model file {path}. "
                f"Available: {[f.name for f in model.frames]}"
            )
        self.model = model
        self.data = model.createData()
        self.tip_id = model.getFrameId(self.params.tip_frame)

    @property
    def n(self) -> int:
        return int(self.model.nv)

    @property
    def m(self) -> int:
        return len(TASK_ROWS)

    def terms(self, q: Array, dq: Array) -> Terms:
        model, data = self.model, self.data
        M = pin.crba(model, data, q).copy()
        M = np.triu(M) + np.triu(M, 1).T  # crba may fill only the upper triangle
        C = pin.computeCoriolisMatrix(model, data, q, dq).copy()
        G = pin.computeGeneralizedGravity(model, data, q).copy()
        pin.computeJointJacobiansTimeVariation(model, data, q, dq)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, self.tip_id, _WORLD_ALIGNED)
        dJ = pin.getFrameJacobianTimeVariation(model, data, self.tip_id, _WORLD_ALIGNED)
        x = data.oMf[self.tip_id].translation
        rows = list(TASK_ROWS)
        return Terms(M=M, C=C, G=G, x=x[rows].copy(), H=J[rows].copy(), dH=dJ[rows].copy())


def _mujoco_gravity(path: Path) -> Array:
    try:
        with no_control_callback():
            return np.array(mujoco.MjModel.from_xml_path(str(path)).opt.gravity, dtype=float)
    except Exception as exc:
        raise ModelError(f"cannot compile model file {path}: {str(exc).strip()}") from None
