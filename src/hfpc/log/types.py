"""What the episode log is given: the arm's drawn geometry and one sample per physics step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hfpc.errors import ConfigError, check_finite, check_positive

Array = NDArray[np.float64]


@dataclass(frozen=True)
class ArmGeometry:
    """What the 3-D scene needs to draw the arm and the wall.

    lengths: link lengths (l1, l2) [m]. tip_radius: radius of the drawn tip sphere [m].
    wall_x: x1e, the face of the wall seen by the tip point [m].
    wall_height: (bottom, top) z range of the drawn wall [m].
    """

    lengths: tuple[float, float] = (0.432, 0.432)
    tip_radius: float = 0.01
    wall_x: float = 0.61
    wall_height: tuple[float, float] = (-0.9, 0.9)

    def __post_init__(self) -> None:
        if len(self.lengths) != 2:
            raise ConfigError(f"lengths must be 2 link lengths [m], got {self.lengths!r}")
        for i, v in enumerate(self.lengths):
            check_positive(f"lengths[{i}]", v, "m")
        check_positive("tip_radius", self.tip_radius, "m")
        check_finite("wall_x", self.wall_x, "m")
        if len(self.wall_height) != 2:
            raise ConfigError(f"wall_height must be (bottom, top) [m], got {self.wall_height!r}")
        lo = check_finite("wall_height[0]", self.wall_height[0], "m")
        hi = check_finite("wall_height[1]", self.wall_height[1], "m")
        if not hi > lo:
            raise ConfigError(f"wall_height must have bottom < top [m], got {self.wall_height!r}")


@dataclass(frozen=True)
class StepSample:
    """One physics step, as logged on /hfpc/state. Arrays are float64, shape (2,).

    t: simulation time [s]. q: joint angles [rad]. qd: joint rates [rad/s].
    x, x_des: tip position (x1, x2) and its reference [m].
    force, force_des: contact normal force and its reference [N].
    tau: joint torques [N m]. r: filtered error [rad/s].
    beta_hat: adaptive robust bound [N m]. w_norm: Frobenius norm of the RBF weights.
    zeta_max: largest RBF activation [-]. contact: whether the tip touches the wall.
    """

    t: float
    q: Array
    qd: Array
    x: Array
    x_des: Array
    force: float
    force_des: float
    tau: Array
    r: Array
    beta_hat: float
    w_norm: float
    zeta_max: float
    contact: bool


ARRAY_FIELDS: tuple[str, ...] = ("q", "qd", "x", "x_des", "tau", "r")
"""StepSample fields that hold a (2,) array."""


def check_sample_shapes(s: StepSample) -> None:
    """Raise ConfigError unless every array field of ``s`` is a float64 ndarray of shape (2,)."""
    for name in ARRAY_FIELDS:
        a = getattr(s, name)
        if not isinstance(a, np.ndarray) or a.shape != (2,) or a.dtype != _F8:
            got = f"{a.dtype} {a.shape}" if isinstance(a, np.ndarray) else type(a).__name__
            raise ConfigError(f"StepSample.{name} must be a float64 ndarray of shape (2,), got {got}")


_F8 = np.dtype("<f8")


def check_metadata(metadata: dict[str, dict[str, str]], reserved: tuple[str, ...]) -> None:
    """Raise ConfigError unless metadata maps names (not in ``reserved``) to str -> str maps."""
    for name, record in metadata.items():
        if not isinstance(name, str) or name in reserved:
            raise ConfigError(f"metadata names must be str other than {reserved}, got {name!r}")
        if not isinstance(record, dict):
            raise ConfigError(f"metadata[{name!r}] must be a dict of str to str, got {type(record).__name__}")
        for k, v in record.items():
            if not isinstance(k, str) or not isinstance(v, str):
                raise ConfigError(f"metadata[{name!r}] must map str to str, got {k!r}: {type(v).__name__}")


def check_attachments(attachments: dict[str, bytes]) -> None:
    """Raise ConfigError unless attachments maps non-empty names to bytes."""
    for name, data in attachments.items():
        if not isinstance(name, str) or not name:
            raise ConfigError(f"attachment names must be non-empty str, got {name!r}")
        if not isinstance(data, (bytes, bytearray, memoryview)):
            raise ConfigError(f"attachments[{name!r}] must be bytes, got {type(data).__name__}")
