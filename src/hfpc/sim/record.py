"""The step record: one row per physics step, declared once.

Every plant writes one row of :data:`ROW` per physics step: the state at the step's
start and what the step did with it. This declaration is the one source of the
``/hfpc/state`` schema and its encoder (:mod:`hfpc.log.schema`), of the names of
``EpisodeResult.series`` and of the log's columns when it is read back
(:func:`hfpc.log.reader.read_states`), of the compiled step's column indices
(:mod:`hfpc.sim.kernel`) and of the docs' field table. A field's ``number`` is its
protobuf field number: numbers never change, a new field gets the next one.

Every field is float64 in the row (``contact`` and ``singular`` are 0.0 or 1.0; on the
wire they are bools). A joint field holds :data:`JOINTS` values, one per joint: an arm of
n < JOINTS joints fills the first n and its rows hold 0.0 in the rest (so sums and maxima
over a row's joints are those of its n), and the series and the log carry n values
(:func:`series`, :mod:`hfpc.log.schema`). x and x_des hold the two task coordinates.
"""

from __future__ import annotations

from typing import Final, NamedTuple

import numpy as np

JOINTS: Final = 3
"""Values a joint field holds in a row: the most joints an arm may have (two-link and
three-link arms here)."""
J: Final = -1
"""The size of a joint field in :data:`FIELDS` (one value per joint)."""


class Field(NamedTuple):
    """One signal of the step record: name (the log's and the series'), protobuf field
    number, size (1 a scalar, 2 the task's pair, J one per joint), unit, meaning; wire "d"
    double, "?" bool."""

    name: str
    number: int
    size: int
    unit: str
    meaning: str
    wire: str = "d"

    @property
    def per_joint(self) -> bool:
        """One value per joint."""
        return self.size == J

    @property
    def repeated(self) -> bool:
        """More than one value (a protobuf repeated double)."""
        return self.size != 1

    def width(self, n: int = JOINTS) -> int:
        """Values of this field for n joints."""
        return n if self.size == J else self.size


FIELDS: Final[tuple[Field, ...]] = (
    Field("t", 1, 1, "s", "simulation time at the start of the step"),
    Field("q", 2, J, "rad", "joint angles"),
    Field("qd", 3, J, "rad/s", "joint rates"),
    Field("x", 4, 2, "m", "tip position (x1, x2)"),
    Field("x_des", 5, 2, "m", "the tip's reference (x1 reference = x1e, unused by the law; x2s)"),
    Field("force", 6, 1, "N", "contact normal force at this state (the true value; the controller "
          "got it one step later on MuJoCo)"),
    Field("force_des", 7, 1, "N", "the force reference F_s"),
    Field("force_error", 8, 1, "N", "force - force_des (derived, for the Plot panel)"),
    Field("tau", 9, J, "N m", "applied joint torques (after any saturation)"),
    Field("r", 10, J, "rad/s", "filtered error (19)"),
    Field("beta_hat", 11, 1, "N m", "adaptive bound Q^T phi^"),
    Field("w_norm", 12, 1, "-", "Frobenius norm of W^"),
    Field("zeta_max", 13, 1, "-", "largest RBF activation"),
    Field("contact", 14, 1, "-", "tip on the wall", "?"),
    Field("unknown_torque", 15, J, "N m", "u = (h - h^) + F_e dq + T_d, from the plant's truth"),
    Field("nn_out", 16, J, "N m", "W^T zeta, the network's torque"),
    Field("robust", 17, J, "N m", "the bound term -beta r / (|r| + eps), its slope at most robust_gain"),
    Field("measured", 18, 1, "N", "the reading the controller was given (noise, bias, faults, MuJoCo's "
          "one-step delay)"),
    Field("force_used", 19, 1, "N", "what the law used of the reading: its force observer's value, or "
          "the reading itself"),
    Field("kappa", 20, 1, "N/m", "the stiffness in the law's P: nominal_stiffness, or its online estimate"),
    Field("h_hat", 21, J, "N m", "the model term h^ = M^ ddq_r + C^ dq_r + G^ (23)"),
    Field("tau_e", 22, J, "N m", "H^T [F, 0]^T of the force the law used"),
    Field("lyapunov", 23, 1, "J", "the candidate (33) with W* = phi* = 0"),
    Field("sigma_min", 24, 1, "m/rad", "smallest singular value of H"),
    Field("damping", 25, 1, "m/rad", "damping mu of the damped inverse of H (0: H^-1 exact)"),
    Field("singular", 26, 1, "-", "H+ was the damped least-squares inverse", "?"),
    Field("null_error", 27, J, "rad/s", "H- (dq - dq_s), the redundant velocity error of the theorem's third "
          "claim (0 on a square arm, where H- = 0)"),
    Field("dq_s", 28, J, "rad/s", "the redundant velocity reference dq_s of (19): 0 (redundancy hold), or "
          "the descent of the centring or orientation measure (centre, orient)"),
    Field("centring", 29, 1, "rad^2", "the joint-centring measure |q - q_c|^2 / 2 about the starting posture "
          "q_c (redundancy centre descends it)"),
    Field("tool_angle", 30, 1, "rad", "the last link's angle from its starting orientation, 1^T (q - q_c) "
          "(redundancy orient descends its square / 2)"),
)
"""The fields of the step record, in row order (also field-number order)."""

ROW: Final = np.dtype([(f.name, "<f8") if f.size == 1 else (f.name, "<f8", (f.width(),)) for f in FIELDS])
"""The record's numpy dtype: float64 fields, a pair or a joint field as a subarray, packed."""

WIDTH: Final = ROW.itemsize // 8
"""float64 values in a row."""

COLUMN: Final[dict[str, int]] = {f.name: ROW.fields[f.name][1] // 8 for f in FIELDS}  # type: ignore[index]
"""The first float64 column of each field in a row (a (k, WIDTH) float64 buffer)."""

BYTES_PER_STEP: Final = ROW.itemsize
"""Memory of one kept row [bytes]."""

NAMES: Final = tuple(f.name for f in FIELDS)


def _padding(n: int) -> np.ndarray:
    """The columns of the joint values an n-joint arm does not have."""
    return np.array([COLUMN[f.name] + j for f in FIELDS if f.per_joint for j in range(n, JOINTS)], np.intp)


def empty(k: int, n: int = 2) -> np.ndarray:
    """A (k, WIDTH) float64 buffer for the rows the compiled step writes on an n-joint arm
    (2: the paper's): NaN, and 0.0 in the joint values the arm does not have."""
    if not 1 <= n <= JOINTS:
        raise ValueError(f"n must be 1 to {JOINTS} joints, got {n}")
    out = np.full((k, WIDTH), np.nan)
    out[:, _padding(n)] = 0.0
    return out


def rows(buffer: np.ndarray) -> np.ndarray:
    """The (k,) ROW view of a (k, WIDTH) float64 buffer (no copy)."""
    return np.ascontiguousarray(buffer).view(ROW).reshape(-1)


def series(kept: np.ndarray, n: int = 2) -> dict[str, np.ndarray]:
    """Name -> array (k,), (k, 2) or, for a joint field, (k, n) of the ROW rows of an n-joint
    arm, each a copy (contact and singular as 0/1)."""
    return {f.name: np.array(kept[f.name][:, :n] if f.per_joint else kept[f.name]) for f in FIELDS}



def row_dtype(n: int) -> np.dtype:
    """The dtype of one step's record of an n-joint arm as a Python caller sees it: ROW's fields,
    a joint field with n values (:func:`trim`)."""
    return np.dtype([(f.name, "<f8") if f.size == 1 else (f.name, "<f8", (f.width(n),)) for f in FIELDS])


def trim(row: np.ndarray, n: int) -> np.void:
    """A ROW row (WIDTH,) float64 of an n-joint arm as one record of :func:`row_dtype` (n)."""
    full = np.ascontiguousarray(row).view(ROW)[0]
    out = np.zeros(1, row_dtype(n))
    for f in FIELDS:
        out[f.name] = full[f.name][:n] if f.per_joint else full[f.name]
    first: np.void = out[0]
    return first


def pad(record: np.void, n: int) -> np.ndarray:
    """The ROW row (WIDTH,) float64 of a record of :func:`row_dtype` (n), 0.0 in the joint values
    the arm lacks (:func:`trim`'s inverse); a ROW record as it is."""
    if record.dtype == ROW:
        return np.frombuffer(record.tobytes()).copy()
    out = empty(1, n)[0]
    full = out.view(ROW)[0]
    for f in FIELDS:
        if f.per_joint:
            full[f.name][:n] = record[f.name]
        else:
            full[f.name] = record[f.name]
    return out
