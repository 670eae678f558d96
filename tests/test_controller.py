"""The control law: (19)-(22) identities, purity, adaptation, switches, validation; for the
general n-joint law (the oracle, paper and redundant arms) and for the product's paper law."""

from __future__ import annotations

import dataclasses
import math
import pathlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

import hfpc.control
import oracle
from helpers import PAPER_ARM
from hfpc.control import reference as product_reference
from hfpc.control.controller import Controller
from hfpc.control.kernel import S_PHI, S_WSQ
from hfpc.control.kernel import reference as compiled_reference
from hfpc.control.law import make_law
from hfpc.control.rbf import random_centres, rbf_layer
from hfpc.errors import ConfigError
from hfpc.scenario import Scenario
from oracle import (
    AdaptiveBound,
    HfpcParams,
    HybridForcePositionController,
    Observation,
    PaperReference,
    PlanarArm,
    PointMassArm,
    RbfNetwork,
    Reference,
    jacobian_projections,
)

KAPPA = 1e4
X1E = 0.61
ARM2 = PointMassArm()
ARM3 = PointMassArm(masses=(4.0, 3.0, 2.0), lengths=(0.4, 0.35, 0.3))
Q2 = np.array([-0.7837, 1.5673])  # tip at (0.612, 0.0): 20 N into the wall
Q3 = np.array([-0.17, 1.0, 0.8])  # tip near (0.61, 0.49)


@dataclass(frozen=True)
class WavyReference:
    """A smooth reference exercising every input, including q_s (for H-)."""

    n: int

    def __call__(self, t: float) -> Reference:
        k = np.arange(self.n, dtype=float)
        return Reference(
            x_s=np.array([0.6 + 0.05 * math.sin(t), 0.3 * math.cos(2 * t)]),
            dx_s=np.array([0.05 * math.cos(t), -0.6 * math.sin(2 * t)]),
            ddx_s=np.array([-0.05 * math.sin(t), -1.2 * math.cos(2 * t)]),
            F_s=np.array([15.0 + 3.0 * math.sin(3 * t)]),
            dF_s=np.array([9.0 * math.cos(3 * t)]),
            ddF_s=np.array([-27.0 * math.sin(3 * t)]),
            q_s=0.2 * np.sin(t + k),
            dq_s=0.2 * np.cos(t + k),
            ddq_s=-0.2 * np.sin(t + k),
        )


Case = tuple[PlanarArm, Callable[[float], Reference], np.ndarray]
CASES = [
    pytest.param(ARM2, PaperReference(), Q2, id="paper-2link"),
    pytest.param(ARM3, WavyReference(3), Q3, id="redundant-3link"),
]


def state(arm: PlanarArm, q0: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth joint trajectory with the force F = kappa (x1 - x1e) it implies."""
    k = np.arange(arm.n, dtype=float)
    w = 1.0 + 0.5 * k
    q = q0 + 0.002 * np.sin(w * t + k)  # ~1 mm of tip motion, ~10 N of force swing
    dq = 0.002 * w * np.cos(w * t + k)
    x = arm.positions(q)[-1]
    return q, dq, np.array([KAPPA * (x[0] - X1E)])


def make(arm: PlanarArm, ref: Callable[[float], Reference], **kw: object) -> HybridForcePositionController:
    return HybridForcePositionController(HfpcParams(stiffness=KAPPA, **kw), arm, ref)  # type: ignore[arg-type]


def obs_at(arm: PlanarArm, q0: np.ndarray, t: float) -> Observation:
    q, dq, F = state(arm, q0, t)
    return Observation(t, q, dq, F)


@pytest.mark.parametrize(("arm", "ref", "q0"), CASES)
def test_r_equals_dq_minus_dq_r(arm: PlanarArm, ref: Callable[[float], Reference], q0: np.ndarray) -> None:
    c = make(arm, ref)
    for t in (0.0, 0.7, 3.1):
        o = obs_at(arm, q0, t)
        d = c.command(o).diagnostics
        np.testing.assert_allclose(d.r, o.dq - d.dq_r, rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize(("arm", "ref", "q0"), CASES)
def test_ddq_r_is_time_derivative_of_dq_r(
    arm: PlanarArm, ref: Callable[[float], Reference], q0: np.ndarray
) -> None:
    """ddq_r against the central difference of dq_r(t) along a consistent trajectory.

    F(t) = kappa (x1(t) - x1e) with the controller's kappa, so dF = P dx holds
    and ddq_r is the exact derivative. Central difference, eps = 1e-5 s:
    truncation eps^2 |d^3 dq_r| / 6; dq_r carries lam = 100 times the errors, so
    |d^3 dq_r| / |ddq_r| is O(10), giving ~1e-9 relative; round-off is
    |dq_r| 1e-16 / eps ~ 1e-9 relative. rtol = 1e-6 leaves a wide margin while
    catching any missing term (each is O(1) relative).
    """
    c = make(arm, ref)
    eps = 1e-5
    for t in (0.3, 1.9):
        ddq_r = c.command(obs_at(arm, q0, t)).diagnostics.ddq_r
        fd = (c.command(obs_at(arm, q0, t + eps)).diagnostics.dq_r
              - c.command(obs_at(arm, q0, t - eps)).diagnostics.dq_r) / (2 * eps)
        np.testing.assert_allclose(ddq_r, fd, rtol=1e-6, atol=1e-6 * np.abs(ddq_r).max())


def test_h_hat_paper_square_case_independent() -> None:
    """For square H: dq_r = H^-1 u, ddq_r = H^-1 (du - dH H^-1 u), h = M ddq_r + C dq_r + G."""
    ref = PaperReference()
    c = make(ARM2, ref)
    lam = 100.0
    t = 0.8
    q, dq, F = state(ARM2, Q2, t)
    T = ARM2.terms(q, dq)
    Hi = np.linalg.inv(T.H)
    dx = T.H @ dq
    Fs = 20 * (1 - 0.5 * math.sin(t))
    dFs = -10 * math.cos(t)
    ddFs = 10 * math.sin(t)
    x2s, dx2s, ddx2s = 0.5 * (1 - math.exp(-t)), 0.5 * math.exp(-t), -0.5 * math.exp(-t)
    v_f = dFs - lam * (F[0] - Fs)
    v_x2 = dx2s - lam * (T.x[1] - x2s)
    u = np.array([v_f / KAPPA, v_x2])
    dF = KAPPA * dx[0]
    du = np.array([(ddFs - lam * (dF - dFs)) / KAPPA, ddx2s - lam * (dx[1] - dx2s)])
    dq_r = Hi @ u
    ddq_r = Hi @ (du - T.dH @ Hi @ u)
    d = c.command(Observation(t, q, dq, F)).diagnostics
    np.testing.assert_allclose(d.dq_r, dq_r, rtol=1e-10)
    np.testing.assert_allclose(d.ddq_r, ddq_r, rtol=1e-10)
    np.testing.assert_allclose(d.h_hat, T.M @ ddq_r + T.C @ dq_r + T.G, rtol=1e-10)
    np.testing.assert_allclose(d.tau_e, T.H.T @ np.array([F[0], 0.0]), rtol=1e-12)


def test_h_hat_equals_paper_form_with_z_term() -> None:
    """The paper's h^ with Z = d(H+)(P+(dF - v_f) + P-(dx - v_x)) + d(H-)(dq - dq_s)
    equals M ddq_r + C dq_r + G (redundant arm, nonzero q_s)."""
    ref = WavyReference(3)
    c = make(ARM3, ref)
    t, lam = 1.3, 100.0
    q, dq, F = state(ARM3, Q3, t)
    T = ARM3.terms(q, dq)
    R = ref(t)
    Hp, Hm, dHp, dHm = jacobian_projections(T.H, T.dH)
    Pp, Pm = np.array([[1 / KAPPA], [0.0]]), np.diag([0.0, 1.0])
    dx = T.H @ dq
    dF = np.array([KAPPA * dx[0]])
    v_f = R.dF_s - lam * (F - R.F_s)
    v_x = R.dx_s - lam * (T.x - R.x_s)
    dv_f = R.ddF_s - lam * (dF - R.dF_s)
    dv_x = R.ddx_s - lam * (dx - R.dx_s)
    Z = dHp @ (Pp @ (dF - v_f) + Pm @ (dx - v_x)) + dHm @ (dq - R.dq_s)
    acc = Hp @ (Pp @ dv_f + Pm @ dv_x - T.dH @ dq) + Hm @ R.ddq_s - Z
    vel = Hp @ (Pp @ v_f + Pm @ v_x) + Hm @ R.dq_s
    h_paper = T.M @ acc + T.C @ vel + T.G
    d = c.command(Observation(t, q, dq, F)).diagnostics
    np.testing.assert_allclose(d.h_hat, h_paper, rtol=1e-9, atol=1e-9 * np.abs(h_paper).max())


def _scaled(arm: PlanarArm) -> HybridForcePositionController:
    """A controller whose RBF activations are not all zero (scaled inputs)."""
    n = arm.n
    scale = np.concatenate([np.full(n, 50.0), [10.0], np.ones(n), np.ones(n)])
    c = make(arm, PaperReference(n_joints=n), input_scale=scale, sigma=20.0)
    rng = np.random.default_rng(3)
    c.load_state({"W": rng.normal(size=c.W.shape), "phi": np.array([1.0, 2.0, 3.0, 4.0])})
    return c


def test_command_is_pure_and_advance_is_euler() -> None:
    c = _scaled(ARM2)
    o = obs_at(ARM2, Q2, 0.4)
    W0, phi0 = c.W, c.phi
    a, b = c.command(o), c.command(o)
    assert a.diagnostics.zeta_max > 1e-3  # the network really is active here
    for name in ("tau", "dW", "dphi"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for f in dataclasses.fields(a.diagnostics):
        np.testing.assert_array_equal(getattr(a.diagnostics, f.name), getattr(b.diagnostics, f.name))
    np.testing.assert_array_equal(c.W, W0)
    np.testing.assert_array_equal(c.phi, phi0)
    assert not a.tau.flags.writeable and not a.diagnostics.r.flags.writeable
    dt = 1e-3
    c.advance(a, dt)
    np.testing.assert_array_equal(c.W, W0 + dt * a.dW)
    np.testing.assert_array_equal(c.phi, phi0 + dt * a.dphi)
    np.testing.assert_allclose(a.dW, -10.0 * np.outer(
        c.network.activations(np.concatenate([a.diagnostics.r, o.force, o.q, o.dq])), a.diagnostics.r))
    np.testing.assert_allclose(a.dphi, 5.0 * np.array([1, np.linalg.norm(o.dq), 1, 1])
                               * np.linalg.norm(a.diagnostics.r))
    c.reset()
    np.testing.assert_array_equal(c.W, 0.0)
    np.testing.assert_array_equal(c.phi, np.zeros(4))


def test_tau_is_sum_of_terms_and_lyapunov() -> None:
    c = _scaled(ARM2)
    o = obs_at(ARM2, Q2, 0.4)
    cmd = c.command(o)
    d = cmd.diagnostics
    np.testing.assert_allclose(cmd.tau, d.tau_e + d.h_hat - 200.0 * d.r + d.nn_out + d.robust, rtol=1e-12)
    assert d.beta_hat == pytest.approx(1.0 + 2.0 * np.linalg.norm(o.dq) + 3.0 + 4.0)
    np.testing.assert_allclose(d.robust, -d.beta_hat * d.r / np.linalg.norm(d.r), rtol=1e-12)
    M = ARM2.terms(o.q, o.dq).M
    W, phi = c.W, c.phi
    L = 0.5 * d.r @ M @ d.r + 0.5 * np.sum(W * W) / 10.0 + 0.5 * phi @ phi / 5.0
    assert d.lyapunov == pytest.approx(L, rel=1e-12)
    assert d.w_norm == pytest.approx(np.linalg.norm(W), rel=1e-12)


@pytest.mark.parametrize(
    ("switch", "term", "rate"),
    [("use_model", "h_hat", None), ("use_network", "nn_out", "dW"), ("use_bound", "robust", "dphi"),
     ("use_force_feedforward", "tau_e", None)],
)
def test_switches_zero_their_term(switch: str, term: str, rate: str | None) -> None:
    on = _scaled(ARM2)
    off = HybridForcePositionController(dataclasses.replace(on.params, **{switch: False}), ARM2, on.reference)  # type: ignore[arg-type]
    off.load_state(on.state_dict())
    o = obs_at(ARM2, Q2, 0.4)
    a, b = on.command(o), off.command(o)
    assert np.abs(getattr(a.diagnostics, term)).max() > 1e-6
    np.testing.assert_array_equal(getattr(b.diagnostics, term), 0.0)
    np.testing.assert_allclose(b.tau, a.tau - getattr(a.diagnostics, term), rtol=1e-12, atol=1e-9)
    if rate is not None:
        assert np.abs(getattr(a, rate)).max() > 0
        np.testing.assert_array_equal(getattr(b, rate), 0.0)


@pytest.mark.parametrize("force", [10.0, 20.0, 30.0])
def test_literal_paper_network_is_silent(force: float) -> None:
    """With y = [r, F, q, dq] and F in [10, 30] N but centres in [-2, 2]^7,
    |y - c_i|^2 >= (F - 2)^2 >= 64, so zeta_i <= exp(-64 / 0.2) = exp(-320)
    ~ 1e-139 (for F = 20 N, exp(-1620) underflows to exactly 0). Under the
    literal settings the RBF term is numerically absent and W never moves."""
    c = make(ARM2, PaperReference())
    q, dq, _ = state(ARM2, Q2, 0.2)
    cmd = c.command(Observation(0.2, q, dq, np.array([force])))
    assert cmd.diagnostics.zeta_max < 1e-100
    assert np.abs(cmd.dW).max() < 1e-100
    assert np.abs(c.network.centres).max() <= 2.0 and c.network.centres.shape == (10, 7)


def test_robust_term_at_zero_r() -> None:
    b = AdaptiveBound()
    phi = np.array([1.0, 2.0, 3.0, 4.0])
    Q = b.regressor(np.array([0.3, -0.4]))
    np.testing.assert_allclose(Q, [1.0, 0.5, 1.0, 1.0])
    beta = b.beta(phi, Q)
    zero = b.robust_term(beta, np.zeros(2))
    assert np.all(np.isfinite(zero)) and np.array_equal(zero, np.zeros(2))
    np.testing.assert_array_equal(b.rate(phi, Q, np.zeros(2)), np.zeros(4))
    layer = AdaptiveBound(boundary_layer=0.1)
    r = np.array([0.3, 0.4])
    np.testing.assert_allclose(layer.robust_term(2.0, r), -2.0 * r / (0.5 + 0.1))
    leaky = AdaptiveBound(gamma_phi=5.0, leakage=0.5)
    np.testing.assert_allclose(leaky.rate(phi, Q, np.array([0.0, 2.0])), 5.0 * (2.0 * Q - 0.5 * phi))


def test_rbf_network_seeded_and_ranged() -> None:
    a = RbfNetwork.random(10, 7, 2.0, 0.2, 0)
    b = RbfNetwork.random(10, 7, 2.0, 0.2, np.random.default_rng(0))
    np.testing.assert_array_equal(a.centres, b.centres)
    assert not np.array_equal(a.centres, RbfNetwork.random(10, 7, 2.0, 0.2, 1).centres)
    assert np.all(np.abs(a.centres) <= 2.0)
    np.testing.assert_allclose(a.activations(a.centres[3])[3], 1.0)


def test_paper_reference_derivatives() -> None:
    ref = PaperReference()
    r0 = ref(0.0)
    np.testing.assert_allclose(r0.F_s, [20.0])
    np.testing.assert_allclose(r0.x_s, [0.61, 0.0])
    np.testing.assert_array_equal(r0.q_s, np.zeros(2))
    eps = 1e-6
    for t in (0.5, 2.0):
        lo, mid, hi = ref(t - eps), ref(t), ref(t + eps)
        for v, dv in (("x_s", "dx_s"), ("dx_s", "ddx_s"), ("F_s", "dF_s"), ("dF_s", "ddF_s")):
            fd = (getattr(hi, v) - getattr(lo, v)) / (2 * eps)
            np.testing.assert_allclose(getattr(mid, dv), fd, rtol=1e-7, atol=1e-7)


def test_observation_copies_its_inputs() -> None:
    q = np.array([0.1, 0.2])
    o = Observation(0.0, q, np.zeros(2), np.array([1.0]))
    q[0] = 9.0
    assert o.q[0] == 0.1 and not o.q.flags.writeable


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [({"lam": -1.0}, "lam"), ({"kd": np.array([[1.0, 2.0], [0.0, 1.0]])}, "kd"), ({"sigma": 0.0}, "sigma"),
     ({"n_centres": 0}, "n_centres"), ({"phi0": np.zeros(3)}, "phi0"), ({"dforce": "filtered"}, "dforce"),
     ({"use_model": 1}, "use_model"), ({"gamma_w": math.nan}, "gamma_w"),
     ({"damping_mu": -0.1}, "damping_mu"),
     ({"input_scale": np.array([1.0, -1.0])}, "input_scale")],
)
def test_bad_params(kwargs: dict[str, object], name: str) -> None:
    with pytest.raises(ConfigError, match=f"^{name} must"):
        HfpcParams(**kwargs)  # type: ignore[arg-type]


def test_error_message_format() -> None:
    with pytest.raises(ConfigError) as e:
        HfpcParams(lam=-1.0)
    assert str(e.value) == "lam must be a finite number > 0 [1/s], got -1.0"
    with pytest.raises(ConfigError, match="^tau must"):
        PaperReference(tau=0.0)


def test_bad_controller_setup() -> None:
    ref = PaperReference()
    with pytest.raises(ConfigError, match="^P must"):
        HybridForcePositionController(HfpcParams(), ARM2, ref, P=np.zeros((1, 2)))
    with pytest.raises(ConfigError, match="^kd must"):
        HybridForcePositionController(HfpcParams(kd=np.eye(3)), ARM2, ref)
    with pytest.raises(ConfigError, match="^input_scale must"):
        HybridForcePositionController(HfpcParams(input_scale=np.ones(3)), ARM2, ref)
    with pytest.raises(ConfigError, match="^reference must"):
        HybridForcePositionController(HfpcParams(), ARM3, ref)  # q_s has 2 entries, the arm 3 joints
    c = HybridForcePositionController(HfpcParams(), ARM2, ref)
    with pytest.raises(ConfigError, match="^dt must"):
        c.advance(c.command(obs_at(ARM2, Q2, 0.0)), 0.0)
    with pytest.raises(ConfigError, match="^obs must"):
        c.command(Observation(0.0, np.zeros(3), np.zeros(3), np.zeros(1)))


def test_params_equality_and_full_kd() -> None:
    assert HfpcParams() == HfpcParams()
    assert HfpcParams(kd=np.diag([200.0, 200.0])) != HfpcParams()
    c = HybridForcePositionController(HfpcParams(kd=np.diag([100.0, 300.0])), ARM2, PaperReference())
    cmd = c.command(obs_at(ARM2, Q2, 0.5))
    d = cmd.diagnostics
    np.testing.assert_allclose(cmd.tau, d.tau_e + d.h_hat - np.diag([100.0, 300.0]) @ d.r + d.robust)


def test_no_simulator_import() -> None:
    for package in (hfpc.control, oracle):
        root = pathlib.Path(package.__file__).parent
        for path in root.glob("*.py"):
            assert "mujoco" not in path.read_text(), path


# -- the product's paper law (n = m = 2, s = 1; compiled, stepped through Controller) -----


def scenario(controller: str = "paper", **kw: object) -> Scenario:
    """The paper scenario with the oracle tests' kappa."""
    return Scenario(controller=controller, nominal_stiffness=KAPPA, **kw)  # type: ignore[arg-type]


def product(controller: str = "paper", **kw: object) -> Controller:
    """The product law on the paper arm with the oracle tests' kappa."""
    return Controller(scenario(controller, **kw), PAPER_ARM)


def _flat(row: np.void) -> np.ndarray:
    """A row's values as one float64 array (NaN where the command wrote nothing)."""
    return np.frombuffer(row.tobytes(), dtype=np.float64)


def p_command(c: Controller, t: float, force: float | None = None) -> dict[str, Any]:
    """The command at the consistent state of time t: the row's fields and the internals, by
    name (and the row itself, for advance)."""
    q, dq, F = state(ARM2, Q2, t)
    row = c.command(t, q, dq, float(F[0]) if force is None else force)
    return {**{name: row[name] for name in row.dtype.names or ()}, **c.internals(), "row": row}


PHI = np.array([1.0, 2.0, 3.0, 4.0])


def _active(controller: str = "paper") -> Controller:
    """A product controller whose RBF activations are not all zero (scaled inputs, wide
    Gaussians: r1 is ~ -27 rad/s here) with random W^ and phi^ = (1, 2, 3, 4)."""
    c = product(controller, input_norm=True, sigma=1000.0)
    rng = np.random.default_rng(3)
    W, S = c.blob["W"], c.blob["S"]
    W[:] = rng.normal(size=W.shape)
    S[S_WSQ] = float(np.vdot(W, W))
    S[S_PHI:S_PHI + 4] = PHI
    return c


def _phi(c: Controller) -> np.ndarray:
    return c.state[S_PHI:S_PHI + 4]


def test_product_r_equals_dq_minus_dq_r_and_ddq_r_is_its_derivative() -> None:
    """As for the oracle above, on the product: r = dq - dq_r; ddq_r against the central
    difference of dq_r(t) along the consistent trajectory (F = kappa (x1 - x1e))."""
    c = product()
    eps = 1e-5
    for t in (0.0, 0.3, 0.7, 1.9, 3.1):
        _q, dq, _F = state(ARM2, Q2, t)
        cmd = p_command(c, t)
        np.testing.assert_allclose(cmd["r"], dq - cmd["dq_r"], rtol=1e-10, atol=1e-10)
        hi, lo = p_command(c, t + eps), p_command(c, t - eps)
        fd = (hi["dq_r"] - lo["dq_r"]) / (2 * eps)
        ddq_r = cmd["ddq_r"]
        np.testing.assert_allclose(ddq_r, fd, rtol=1e-6, atol=1e-6 * np.abs(ddq_r).max())


def test_product_h_hat_paper_square_case_independent() -> None:
    """dq_r = H^-1 u, ddq_r = H^-1 (du - dH H^-1 u), h = M ddq_r + C dq_r + G on the product."""
    c = product()
    lam, t = 100.0, 0.8
    q, dq, F = state(ARM2, Q2, t)
    T = ARM2.terms(q, dq)
    Hi = np.linalg.inv(T.H)
    dx = T.H @ dq
    Fs, dFs, ddFs = 20 * (1 - 0.5 * math.sin(t)), -10 * math.cos(t), 10 * math.sin(t)
    x2s, dx2s, ddx2s = 0.5 * (1 - math.exp(-t)), 0.5 * math.exp(-t), -0.5 * math.exp(-t)
    u = np.array([(dFs - lam * (F[0] - Fs)) / KAPPA, dx2s - lam * (T.x[1] - x2s)])
    dF = KAPPA * dx[0]
    du = np.array([(ddFs - lam * (dF - dFs)) / KAPPA, ddx2s - lam * (dx[1] - dx2s)])
    dq_r = Hi @ u
    ddq_r = Hi @ (du - T.dH @ Hi @ u)
    cmd = p_command(c, t)
    np.testing.assert_allclose(cmd["dq_r"], dq_r, rtol=1e-10)
    np.testing.assert_allclose(cmd["ddq_r"], ddq_r, rtol=1e-10)
    np.testing.assert_allclose(cmd["h_hat"], T.M @ ddq_r + T.C @ dq_r + T.G, rtol=1e-10)
    np.testing.assert_allclose(cmd["tau_e"], T.H.T @ np.array([F[0], 0.0]), rtol=1e-12)
    assert cmd["dforce"] == pytest.approx(dF, rel=1e-12) and not cmd["singular"] and cmd["damping"] == 0.0


def test_product_command_is_pure_and_adapt_is_euler() -> None:
    c = _active()
    W0, phi0 = c.W, _phi(c)
    t = 0.4
    q, dq, F = state(ARM2, Q2, t)
    a, b = p_command(c, t), p_command(c, t)
    assert a["zeta"] is not None and a["zeta_max"] > 1e-3  # the network really is active here
    np.testing.assert_array_equal(_flat(a["row"]), _flat(b["row"]))
    for name in a.keys() - {"row"}:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)
    np.testing.assert_array_equal(c.W, W0)
    np.testing.assert_array_equal(_phi(c), phi0)
    dt = 1e-3
    r = a["r"]
    y = np.concatenate([r, [F[0] / 20.0], q, dq])  # input_norm divides F by |force_mean|
    centres = make_law(scenario(input_norm=True, sigma=1000.0), PAPER_ARM).rbf.centres
    zeta = np.exp(-np.sum((centres - y) ** 2, axis=1) / 1000.0)
    np.testing.assert_allclose(a["zeta"], zeta, rtol=1e-12)
    dphi = 5.0 * np.array([1, np.linalg.norm(dq), 1, 1]) * np.linalg.norm(r)
    np.testing.assert_allclose(a["dphi"], dphi, rtol=1e-12)
    c.advance(a["row"], dt)
    np.testing.assert_allclose(c.W, W0 + dt * (-10.0 * np.outer(zeta, r)), rtol=1e-12)
    np.testing.assert_allclose(_phi(c), phi0 + dt * dphi, rtol=1e-15)
    assert c.state[S_WSQ] == pytest.approx(float(np.sum(c.W**2)), rel=1e-12)
    c.reset()
    np.testing.assert_array_equal(c.W, 0.0)
    np.testing.assert_array_equal(_phi(c), 0.0)
    assert c.state[S_WSQ] == 0.0


def test_product_tau_is_sum_of_terms_and_lyapunov() -> None:
    c = _active()
    t = 0.4
    q, dq, _F = state(ARM2, Q2, t)
    cmd = p_command(c, t)
    r = cmd["r"]
    total = cmd["tau_e"] + cmd["h_hat"] - 200.0 * r + cmd["nn_out"] + cmd["robust"]
    np.testing.assert_allclose(cmd["tau"], total, rtol=1e-12)
    np.testing.assert_allclose(cmd["nn_out"], c.W.T @ cmd["zeta"], rtol=1e-12)
    assert cmd["beta_hat"] == pytest.approx(1.0 + 2.0 * np.linalg.norm(dq) + 3.0 + 4.0)
    np.testing.assert_allclose(cmd["robust"], -cmd["beta_hat"] * r / np.linalg.norm(r), rtol=1e-12)
    M = ARM2.terms(q, dq).M
    W, phi = c.W, _phi(c)
    L = 0.5 * r @ M @ r + 0.5 * np.sum(W * W) / 10.0 + 0.5 * phi @ phi / 5.0
    assert cmd["lyapunov"] == pytest.approx(L, rel=1e-12)
    assert cmd["w_norm"] == pytest.approx(np.linalg.norm(W), rel=1e-12)


@pytest.mark.parametrize(
    ("controller", "terms"),
    [("model", ("nn_out", "robust")), ("model+nn", ("robust",)), ("model+bound", ("nn_out",))],
)
def test_product_switches_zero_their_term(controller: str, terms: tuple[str, ...]) -> None:
    """Each ablation of the controller table drops exactly its terms (and their adaptation);
    tau_e stays."""
    on, off = _active("paper"), _active(controller)
    a, b = p_command(on, 0.4), p_command(off, 0.4)
    dropped = np.zeros(2)
    for term in terms:
        assert np.abs(a[term]).max() > 1e-6
        np.testing.assert_array_equal(b[term], 0.0)
        dropped += a[term]
    np.testing.assert_allclose(b["tau"], a["tau"] - dropped, rtol=1e-12, atol=1e-9)
    W0 = off.W
    off.advance(b["row"], 1e-3)
    if "nn_out" in terms:
        np.testing.assert_array_equal(off.W, W0)
    if "robust" in terms:
        np.testing.assert_array_equal(b["dphi"], 0.0)
        np.testing.assert_array_equal(_phi(off), PHI)
    np.testing.assert_array_equal(b["h_hat"], a["h_hat"])
    np.testing.assert_array_equal(b["tau_e"], a["tau_e"])


@pytest.mark.parametrize("force", [10.0, 20.0, 30.0])
def test_product_literal_paper_network_is_silent(force: float) -> None:
    """The product under the literal settings: every activation is below 1e-100 (exactly 0 at
    20 N, so zeta is None) and W never moves."""
    c = product()
    cmd = p_command(c, 0.2, force)
    assert cmd["zeta_max"] < 1e-100
    if force == 20.0:
        assert cmd["zeta"] is None and cmd["zeta_max"] == 0.0
    c.advance(cmd["row"], 1e-3)
    assert np.abs(c.W).max() < 1e-100
    centres = make_law(scenario(), PAPER_ARM).rbf.centres
    assert np.abs(centres).max() <= 2.0 and centres.shape == (10, 7) and c.W.shape == (10, 2)


def test_random_centres_seeded_and_ranged() -> None:
    """The product's centres are the oracle's RbfNetwork.random draws of the same seed."""
    a = random_centres(10, 2.0, 0)
    np.testing.assert_array_equal(a, RbfNetwork.random(10, 7, 2.0, 0.2, np.random.default_rng(0)).centres)
    assert not np.array_equal(a, random_centres(10, 2.0, 1))
    assert np.all(np.abs(a) <= 2.0)
    layer = rbf_layer(a, 0.2, None)
    y = a[3]
    exponents = layer.exponent_rows @ np.concatenate([y, [1.0, y @ y]])
    assert exponents[3] == pytest.approx(0.0, abs=1e-12)  # zeta_3 = 1 at its own centre
    np.testing.assert_allclose(exponents, -np.sum((a - y) ** 2, axis=1) / 0.2, atol=1e-12)


def test_product_reference_derivatives_and_equals_the_oracles() -> None:
    """The product's reference (and the compiled one the law evaluates, from the same
    constants): analytic derivatives against central differences, and equal to the oracle's."""
    ref = product_reference.PaperReference()
    r0 = ref(0.0)
    assert (r0.F_s, r0.x1s, r0.x2s) == (20.0, 0.61, 0.0)
    constants = np.array(ref, dtype=float)
    assert compiled_reference(constants, 0.0) == tuple(r0)
    eps = 1e-6
    for t in (0.5, 2.0):
        lo, mid, hi = ref(t - eps), ref(t), ref(t + eps)
        for v, dv in (("x2s", "dx2s"), ("dx2s", "ddx2s"), ("F_s", "dF_s"), ("dF_s", "ddF_s")):
            fd = (getattr(hi, v) - getattr(lo, v)) / (2 * eps)
            assert getattr(mid, dv) == pytest.approx(fd, rel=1e-7, abs=1e-7)
        o = PaperReference()(t)
        assert (mid.x1s, mid.x2s, mid.dx2s, mid.ddx2s) == (o.x_s[0], o.x_s[1], o.dx_s[1], o.ddx_s[1])
        assert (mid.F_s, mid.dF_s, mid.ddF_s) == (o.F_s[0], o.dF_s[0], o.ddF_s[0])
        assert compiled_reference(constants, t) == pytest.approx(tuple(mid), rel=1e-14, abs=1e-15)


def test_product_parameters_are_validated_by_the_scenario() -> None:
    with pytest.raises(ConfigError) as e:
        Scenario(lam=-1.0)
    assert str(e.value) == "lam must be a finite number > 0 and <= 100000 [1/s], got -1.0"
    bad: list[tuple[dict[str, object], str]] = [
        ({"sigma": 0.0}, "sigma"), ({"n_centres": 0}, "n_centres"), ({"kd": -1.0}, "kd"),
        ({"gamma_w": math.nan}, "gamma_w"), ({"input_norm": 1}, "input_norm"),
        ({"controller": "fast"}, "controller"),
    ]  # fmt: skip
    for kwargs, name in bad:
        with pytest.raises(ConfigError, match=f"^{name} must"):
            Scenario(**kwargs)  # type: ignore[arg-type]
