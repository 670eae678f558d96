"""Helpers shared by tests (not fixtures): the static press on the wall, made-up steps, a
full disk, and what a test needs from the machine (:func:`require`)."""

from __future__ import annotations

import errno
import os
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest

from hfpc.log.scene import ArmGeometry
from hfpc.model.arm import TwoLinkArm
from hfpc.model.plant import Plant, no_control_callback
from hfpc.sim.record import WIDTH, rows

X1E = 0.61
"""Where the tip point touches the wall [m]."""

GEOM = ArmGeometry()
"""The paper's arm, as the log draws it."""

PAPER_ARM = TwoLinkArm.point_masses(15.61, 11.36, 0.432, 0.432, 9.8)
"""The paper's arm (ref. [15]) in closed form."""


def ik(x1: float, x2: float) -> np.ndarray:
    """Joint angles [rad] placing the paper arm's tip at (x1, x2) [m], elbow down."""
    return np.array(PAPER_ARM.inverse_kinematics(x1, x2))


def new_data(plant: Plant) -> mujoco.MjData:
    """A fresh MjData of the plant at its ``home`` keyframe, kinematics computed."""
    data = mujoco.MjData(plant.model)
    key = mujoco.mj_name2id(plant.model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(plant.model, data, key)
    with no_control_callback():
        mujoco.mj_forward(plant.model, data)
    return data


def press(plant: Plant, force: float, height: float, seconds: float = 2.0) -> tuple[float, float]:
    """Hold the tip at x2 = height and push with ``force`` [N] along +x1 until at rest.

    Returns (penetration [m], sensed force [N]) at the end. The push is a pure
    task-space force through qfrc_applied; gravity is compensated exactly.
    """
    m = plant.model
    data = new_data(plant)
    data.qpos[:] = ik(X1E, height)
    mujoco.mj_forward(m, data)
    jac = np.zeros((3, m.nv))
    for _ in range(int(seconds / m.opt.timestep)):
        mujoco.mj_jacSite(m, data, jac, None, plant.tip_site)
        tip = data.site_xpos[plant.tip_site]
        vel = jac @ data.qvel
        fz = 3000.0 * (height - tip[2]) - 150.0 * vel[2]
        fx = force - 150.0 * vel[0]  # damping only: no force at rest
        data.qfrc_applied[:] = jac.T @ np.array([fx, 0.0, fz]) + data.qfrc_bias
        mujoco.mj_step(m, data)
    mujoco.mj_forward(m, data)
    return float(data.site_xpos[plant.tip_site][0] - X1E), float(data.sensordata[plant.touch_adr])


def fk(q: np.ndarray) -> np.ndarray:
    """Tip (x1, x2) [m] of the paper's arm at joint angles q [rad]."""
    l1, l2 = GEOM.lengths
    a, b = q[0], q[0] + q[1]
    return np.array([l1 * np.cos(a) + l2 * np.cos(b), l1 * np.sin(a) + l2 * np.sin(b)])


def make_rows(k: int, **fields: Any) -> np.ndarray:
    """k rows of :data:`hfpc.sim.record.ROW`, every field 0 but the given ones (a value or a
    pair for every row, or an array of k of them); a joint field given fewer values than the
    row holds (a two-link arm's pair) fills its first ones, 0.0 in the rest."""
    out = rows(np.zeros((k, WIDTH)))
    for name, value in fields.items():
        v = np.asarray(value)
        if out[name].ndim == 2 and v.ndim >= 1 and v.shape[-1] < out[name].shape[1]:
            out[name][:, : v.shape[-1]] = v
        else:
            out[name] = value
    return out


def message_class(schema: Any) -> Any:
    """The protobuf class of a schema (name, FileDescriptorSet), as a decoder builds it."""
    from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def synthetic_rows(n: int, seed: int = 0, joints: int = 2) -> np.ndarray:
    """n ROW rows of a made-up episode of an arm of ``joints`` joints: t = k ms, smooth q,
    tip x from the first two joints' q (the paper's arm), contact but for rows 100-149 and
    300-319 (force 0 there), force_error = force - force_des, random other fields (singular
    0 or 1), 0.0 in the joint values the arm does not have (as a plant writes them)."""
    from hfpc.sim.record import FIELDS, JOINTS, empty, rows

    rng = np.random.default_rng(seed)
    out = rows(empty(n))
    for f in FIELDS:
        out[f.name] = rng.standard_normal(out[f.name].shape)
        if f.per_joint:
            out[f.name][:, joints:] = 0.0
    k = np.arange(n)
    out["t"] = t = k * 1e-3
    q = np.stack([0.3 + 0.5 * np.sin(3.0 * t), -1.2 + 0.4 * np.cos(2.0 * t), 0.9 - 0.2 * np.sin(t)], axis=1)
    out["q"] = np.pad(q[:, :joints], ((0, 0), (0, JOINTS - joints)))
    out["x"] = fk(q.T).T
    out["contact"] = contact = ~((100 <= k) & (k < 150) | (300 <= k) & (k < 320))
    out["force"] = np.where(contact, 20.0 + out["force"], 0.0)
    out["force_error"] = out["force"] - out["force_des"]
    out["singular"] = rng.random(n) < 0.1
    return out


def closed_form_terms(arm: TwoLinkArm, q: np.ndarray, dq: np.ndarray) -> Any:
    """The closed form's terms as the oracle's matrices (C = h [[dq2, dq1 + dq2], [-dq1, 0]])."""
    from oracle import Terms

    e = arm.terms(float(q[0]), float(q[1]), float(dq[0]), float(dq[1]))
    return Terms(
        M=np.array([[e.m11, e.m12], [e.m12, e.m22]]),
        C=e.h * np.array([[dq[1], dq[0] + dq[1]], [-dq[0], 0.0]]),
        G=np.array([e.g1, e.g2]), x=np.array([e.x1, e.x2]),
        H=np.array([[e.h11, e.h12], [e.h21, e.h22]]), dH=np.array([[e.dh11, e.dh12], [e.dh21, e.dh22]]),
    )  # fmt: skip


def record_series(states: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The series an episode keeps (:func:`hfpc.sim.record.series` of its rows) holding the
    values of ``states`` (a log read back, its joint fields of its n joints; NaN where it has
    no such field)."""
    from hfpc.sim import record

    n = states["q"].shape[1]
    rows = record.rows(record.empty(len(states["t"]), n))
    for f in record.FIELDS:
        if f.name in states:
            if f.per_joint:
                rows[f.name][:, :n] = states[f.name]
            else:
                rows[f.name] = states[f.name]
    return record.series(rows, n)


def enospc() -> OSError:
    """The error a write to a full disk raises."""
    return OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


def fill_disk_at_close(monkeypatch: pytest.MonkeyPatch) -> None:
    """Every write of the log's end (end event, summary, footer) fails with ENOSPC: the
    disk fills just as an episode closes its log."""
    import hfpc.log.writer as writer

    close = writer.EpisodeLog._close

    def failing_pwrite(fd: int, data: bytes, offset: int) -> int:
        raise enospc()

    def failing_close(self: writer.EpisodeLog, status: str, reason: str, extra: dict[str, str]) -> Path:
        monkeypatch.setattr(writer.os, "pwrite", failing_pwrite)
        return close(self, status, reason, extra)

    monkeypatch.setattr(writer.EpisodeLog, "_close", failing_close)


def on_ci() -> bool:
    """Whether this is CI (``CI=true``): there every test runs, none may skip."""
    return os.environ.get("CI", "").lower() == "true"


def require(missing: str | None) -> None:
    """Go on if ``missing`` is None; else skip with that one-line reason, or, with CI=true,
    fail: CI provides everything the tests need (``.ci/run``), so a missing piece there is a
    broken CI, not a test to leave out."""
    if missing is None:
        return
    if on_ci():
        pytest.fail(f"CI=true but this test cannot run: {missing}")
    pytest.skip(missing)


def require_module(name: str, why: str) -> None:
    """:func:`require` the importable module ``name``; ``why`` says what needs it."""
    import importlib.util

    require(None if importlib.util.find_spec(name) is not None else f"{why}: {name} is not installed")


def capture_sims(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    """The sims run_episode builds, in order (episode.make_sim patched to keep them)."""
    from hfpc.sim import episode
    from hfpc.sim.build import make_sim

    built: list[Any] = []

    def capture(s: Any) -> Any:
        built.append(make_sim(s))
        return built[-1]

    monkeypatch.setattr(episode, "make_sim", capture)
    return built


def poison_reading(monkeypatch: pytest.MonkeyPatch, t_from: float, value: float) -> None:
    """The force reading the controller gets at the first step with t >= t_from [s] is
    ``value`` (NaN, inf), so the compiled controller's torque is non-finite there (either
    controller, either plant): the episode's sim gets a one-off spike of that amplitude in
    its plant block (P)."""
    from hfpc.sim import episode
    from hfpc.sim.build import make_sim
    from hfpc.sim.stepper import P_FAULTS, P_PERIOD, P_SPIKE, PS_NEXT_SPIKE

    def poisoned(s: Any) -> Any:
        sim = make_sim(s)
        P, PS = sim.blob["P"], sim.blob["PS"]
        P[P_FAULTS], P[P_SPIKE], P[P_PERIOD], PS[PS_NEXT_SPIKE] = 1.0, value, 1e9, t_from
        return sim

    monkeypatch.setattr(episode, "make_sim", poisoned)
