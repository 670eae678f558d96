"""Issue 13: the unknown torque u, the network's coverage and the ``learning`` preset.

u = (h(y) - h^(y)) + F_e dq + T_d with h = M ddq_r + C dq_r + G of the plant's
TRUE arm and h^ the command's. Here the true and nominal terms are computed
independently of the compiled step's :func:`hfpc.sim.stepper.unknown_torque`, as
matrices from :meth:`TwoLinkArm.terms`, with the command's dq_r and ddq_r replayed
through :class:`hfpc.control.controller.Controller` on the rows' inputs.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from helpers import PAPER_ARM
from hfpc.control.controller import Controller, controller_blocks, work_blocks
from hfpc.log.reader import read_events, read_states
from hfpc.model.arm import TwoLinkArm
from hfpc.model.plant import build_plant, compiled_arm
from hfpc.presets import preset
from hfpc.scenario import Scenario
from hfpc.sim import record
from hfpc.sim.blob import Blob
from hfpc.sim.build import initial_q, make_sim, nominal, plant_blocks, true_arm
from hfpc.sim.episode import run_episode
from hfpc.sim.ideal_plant import IdealSim
from hfpc.sim.step import SensorErrors

QUIET = {"friction1": 0.0, "friction2": 0.0, "disturbance": 0.0}
"""No friction, no T_d: with an exact nominal model nothing is unknown."""


def rows_of(s: Scenario, n: int, controller_arm: TwoLinkArm | None = None) -> np.ndarray:
    """The first n step rows of scenario ``s``'s episode; with ``controller_arm`` (the ideal
    plant only) its controller is built on that arm instead of the scenario's nominal one,
    everything else as :func:`hfpc.sim.build.make_sim` builds it."""
    if controller_arm is None:
        sim: Any = make_sim(s)
    else:
        assert s.plant == "ideal"
        plant = build_plant(s)
        blob = Blob({**controller_blocks(s, controller_arm), **work_blocks(),
                     **plant_blocks(s, plant, initial_q(s, plant))})  # fmt: skip
        sim = IdealSim(blob, SensorErrors(s).draw, plant)
    buf, flags = record.empty(n), np.zeros(n)
    with sim.running():
        assert sim.steps(buf, flags, n) == n
    return record.rows(buf).copy()


def replay(s: Scenario, arm: TwoLinkArm, rows: np.ndarray) -> list[dict[str, Any]]:
    """The internals (dq_r, ddq_r, ...) of each row's command: scenario ``s``'s controller on
    the nominal ``arm``, stepped from Python on the rows' inputs; each command is the row's
    (the same compiled law in the same state: the replay is the episode's controller)."""
    c = Controller(s, arm)
    out = []
    for row in rows:
        b = c.command(float(row["t"]), row["q"][:2], row["qd"][:2], float(row["measured"]))
        for name in ("h_hat", "r", "force_used"):  # the row's joint fields: the arm's 2, then 0.0
            want = row[name][:2] if name != "force_used" else row[name]
            np.testing.assert_array_equal(b[name], want, err_msg=f"{name} at t = {row['t']}")
        out.append(c.internals())
        c.advance(b, s.dt)
    return out


def h_terms(arm: TwoLinkArm, row: np.void, d: dict[str, Any]) -> np.ndarray:
    """M ddq_r + C dq_r + G of ``arm`` at the row's state, as matrices, with the command's
    dq_r and ddq_r (``d``, its internals)."""
    (q1, q2), (dq1, dq2) = row["q"][:2], row["qd"][:2]
    e = arm.terms(float(q1), float(q2), float(dq1), float(dq2))
    M = np.array([[e.m11, e.m12], [e.m12, e.m22]])
    C = e.h * np.array([[dq2, dq1 + dq2], [-dq1, 0.0]])
    return M @ d["ddq_r"] + C @ d["dq_r"] + np.array([e.g1, e.g2])


def test_u_is_zero_with_an_exact_model_on_mujoco() -> None:
    # the nominal arm (Pinocchio, arm.xml) and the compiled model describe the same arm
    s = preset("paper").with_overrides({"plant": "mujoco", **QUIET})
    rows = rows_of(s, 3000)
    assert float(np.abs(rows["unknown_torque"]).max()) < 1e-9
    # ... and h^ itself is far from zero, so u = 0 is a cancellation, not an absence
    assert float(np.abs(rows["h_hat"][:, 0]).max()) > 10.0


def test_u_is_zero_with_an_exact_model_on_the_ideal_plant() -> None:
    s = preset("paper").with_overrides({"plant": "ideal", **QUIET})
    rows = rows_of(s, 3000, true_arm(build_plant(s)))  # nominal = the plant's arm
    assert float(np.abs(rows["unknown_torque"]).max()) < 1e-9
    assert float(np.abs(rows["h_hat"][:, 0]).max()) > 10.0


@pytest.mark.parametrize("mass_scale", [0.6, 1.2])
def test_u_on_the_ideal_plant_is_true_minus_nominal(mass_scale: float) -> None:
    s = preset("paper").with_overrides({"plant": "ideal", "mass_scale": mass_scale})
    plant = build_plant(s)
    true, nom = true_arm(plant), nominal(s, plant)
    fr = np.array([s.friction1, s.friction2])
    rows = rows_of(s, 2000)
    internals = replay(s, nom, rows)
    for k in range(0, len(rows), 97):
        row, d = rows[k], internals[k]
        t = float(row["t"])
        td = s.disturbance * np.array([np.cos(s.disturbance_freq * t), np.sin(s.disturbance_freq * t)])
        expected = h_terms(true, row, d) - h_terms(nom, row, d) + fr * row["qd"][:2] + td
        # the command's h^ is the nominal arm's terms
        np.testing.assert_allclose(row["h_hat"][:2], h_terms(nom, row, d), rtol=0, atol=1e-9)
        np.testing.assert_allclose(row["unknown_torque"][:2], expected, rtol=0, atol=1e-9)
    assert float(np.abs(rows["unknown_torque"]).max()) > 50.0


@pytest.mark.parametrize("plant_name", ["mujoco", "ideal"])
def test_payload_adds_its_own_terms(plant_name: str) -> None:
    payload = 3.0
    s = preset("paper").with_overrides({"plant": plant_name, "payload": payload, **QUIET})
    bare = build_plant(s.with_overrides({"payload": 0.0}))
    bare_arm = compiled_arm(bare) if plant_name == "mujoco" else true_arm(bare)
    l1, l2 = bare.lengths
    # the payload alone: a point mass at the tip; MuJoCo's body also has its 1e-6 kg m^2 inertia
    own = 1e-6 if plant_name == "mujoco" else 0.0
    tip_mass = TwoLinkArm(m1=0.0, m2=payload, lc1=l1, lc2=l2, l1=l1, lt=l2, a2=own, g=bare_arm.g)
    rows = rows_of(s, 2000)
    internals = replay(s, nominal(s, build_plant(s)), rows)
    for k in range(0, len(rows), 89):
        row, d = rows[k], internals[k]
        without = h_terms(bare_arm, row, d) - row["h_hat"][:2]
        own_terms = h_terms(tip_mass, row, d)
        np.testing.assert_allclose(row["unknown_torque"][:2] - without, own_terms, rtol=0, atol=1e-9)
    # the payload's gravity alone is payload g l2 at the least: u is not zero any more
    assert float(np.abs(rows["unknown_torque"]).max(axis=1).min()) > 0.5 * payload * 9.8 * l2 * 0.1


def test_the_compiled_arm_is_what_mujoco_simulates() -> None:
    import mujoco

    plant = build_plant(preset("paper").with_overrides({"payload": 4.0}))
    arm = compiled_arm(plant)
    d = mujoco.MjData(plant.model)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = rng.uniform(-2.0, 2.0, 2), rng.uniform(-2.0, 2.0, 2)
        d.qpos[:], d.qvel[:] = q, v
        mujoco.mj_forward(plant.model, d)
        M = np.zeros((2, 2))
        mujoco.mj_fullM(plant.model, d, M)
        e = arm.terms(*q, *v)
        np.testing.assert_allclose(M, [[e.m11, e.m12], [e.m12, e.m22]], rtol=0, atol=1e-12)
        bias = [e.h * v[1] * v[0] + e.h * (v[0] + v[1]) * v[1] + e.g1, -e.h * v[0] * v[0] + e.g2]
        np.testing.assert_allclose(d.qfrc_bias, bias, rtol=0, atol=1e-12)


def test_logged_u_nn_out_and_robust(tmp_path: Path) -> None:
    s = preset("learning").with_overrides({"plant": "ideal", "duration": 0.5})
    result = run_episode(s, log_path=tmp_path / "a.mcap")
    states = read_states(tmp_path / "a.mcap")
    np.testing.assert_array_equal(states["unknown_torque"], result.series["unknown_torque"])
    np.testing.assert_array_equal(states["nn_out"], result.series["nn_out"])
    np.testing.assert_array_equal(states["robust"], result.series["robust"])
    assert np.abs(states["nn_out"]).max() > 1.0


@pytest.mark.parametrize("name, inert", [("paper", True), ("learning", False)])
def test_inert_warning(tmp_path: Path, name: str, inert: bool) -> None:
    s = preset(name).with_overrides({"plant": "ideal"})
    result = run_episode(s, log_path=tmp_path / "a.mcap", record=False)
    warned = [e for e in read_events(tmp_path / "a.mcap") if "RBF network inert" in e.message]
    assert bool(result.warnings) is inert
    assert bool(warned) is inert
    if inert:
        assert warned[0].level == "warning"
        assert result.metrics.coverage < 0.01
    else:
        assert result.metrics.coverage > 0.5


def test_learning_beats_its_network_switched_off_on_the_ideal_plant() -> None:
    base = preset("learning").with_overrides({"plant": "ideal"})
    full = run_episode(base, record=False).metrics
    off = run_episode(base.with_overrides({"controller": "model+bound"}), record=False).metrics
    assert full.status == off.status == "completed"
    assert full.force_rms_late < off.force_rms_late
    assert full.nn_share > off.nn_share  # the network is what cancels u


def test_paper_preset_stays_literal() -> None:
    p = preset("paper")
    assert p == Scenario()
    assert (p.rbf_centres, p.rbf_width, p.n_centres, p.sigma, p.gamma_w) == ("random", 0.0, 10, 0.2, 10.0)


def _centres(**over: object) -> np.ndarray:
    from hfpc.control.law import rbf_of

    s = preset("learning").with_overrides(dict(over))
    return rbf_of(s, PAPER_ARM).centres


def test_reference_centres_lie_on_the_reference_path() -> None:
    """Every centre is the scaled y of the nominal arm tracking the reference exactly at some
    time in [0, rbf_span]: r = 0, F = F_s; the path's ends are the first and last centres."""
    from hfpc.control.law import rbf_input_scale
    from hfpc.control.rbf import reference_inputs
    from hfpc.control.reference import PaperReference

    s = preset("learning")
    c = _centres()
    assert c.shape == (s.n_centres, 7) and np.all(c[:, :2] == 0.0)
    times = np.linspace(0.0, s.rbf_span, 3001)
    scale = np.array(rbf_input_scale(s))  # F by its mean, 20 N
    assert scale.tolist() == [1.0, 1.0, 20.0, 1.0, 1.0, 1.0, 1.0]
    path = reference_inputs(times, PaperReference.of(s), PAPER_ARM, s.nominal_stiffness) / scale
    gaps = np.min(np.linalg.norm(c[:, None, :] - path[None, :, :], axis=2), axis=1)
    assert gaps.max() < 0.02  # on the path (to the grid's resolution)
    np.testing.assert_allclose(c[0], path[0], atol=1e-9)
    np.testing.assert_allclose(c[-1], path[-1], atol=1e-9)
    shorter = _centres(rbf_span=5.0)
    assert not np.allclose(shorter, c) and np.allclose(shorter[0], c[0])


def test_reference_random_centres_follow_the_seed() -> None:
    a, b = _centres(rbf_centres="reference-random"), _centres(rbf_centres="reference-random")
    np.testing.assert_array_equal(a, b)  # same seed, same centres
    other = _centres(rbf_centres="reference-random", seed=1)
    assert not np.allclose(a, other)
    assert not np.allclose(a, _centres())  # not the equally spaced ones
