"""Projections (7)-(12) and their time derivatives, for general s <= m <= n (the oracle's), and
the product's compiled H+ (exact, and damped near a singularity) against them, on the paper's
arm and on a redundant 3-link arm."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hfpc.control import kernel
from hfpc.control.redundancy import HOLD
from hfpc.errors import ConfigError
from hfpc.sim.record import COLUMN, WIDTH
from oracle import (
    PlanarArm,
    PointMassArm,
    check_full_row_rank,
    force_projections,
    jacobian_projections,
    pinv_rows,
    sigma_min,
    sigma_min_from_gram,
    singular_damping,
)

ARM2 = PointMassArm()
ARM3 = PointMassArm(masses=(4.0, 3.0, 2.0), lengths=(0.4, 0.35, 0.3))

# (arm, P, q0, dq) cases: the paper's square arm and a redundant 3-link arm.
CASES = [
    pytest.param(ARM2, np.array([[1e4, 0.0]]), np.array([0.3, 1.2]), np.array([0.4, -0.7]), id="paper-2link"),
    pytest.param(ARM3, np.array([[1e4, 0.0]]), np.array([0.2, 0.9, -0.6]), np.array([0.5, -0.3, 0.8]),
                 id="redundant-3link-s1"),
    pytest.param(ARM3, np.array([[2.0, 1.0], [0.5, -1.0]]), np.array([-0.4, 1.1, 0.7]),
                 np.array([-0.2, 0.6, 0.1]), id="redundant-3link-s2"),
]


@pytest.mark.parametrize(("arm", "P", "q0", "dq"), CASES)
def test_identities(arm: PlanarArm, P: np.ndarray, q0: np.ndarray, dq: np.ndarray) -> None:
    s, m = P.shape
    n = arm.n
    Pp, Pm = force_projections(P)
    assert Pp.shape == (m, s) and Pm.shape == (m, m)
    np.testing.assert_allclose(P @ Pp, np.eye(s), atol=1e-12)
    np.testing.assert_allclose(Pp @ P + Pm, np.eye(m), atol=1e-12)
    np.testing.assert_allclose(P @ Pm, 0.0, atol=1e-9)
    T = arm.terms(q0, dq)
    Hp, Hm, dHp, dHm = jacobian_projections(T.H, T.dH)
    assert Hp.shape == (n, m) and Hm.shape == (n, n) and dHp.shape == (n, m) and dHm.shape == (n, n)
    np.testing.assert_allclose(T.H @ Hp, np.eye(m), atol=1e-12)
    np.testing.assert_allclose(Hp @ T.H + Hm, np.eye(n), atol=1e-12)
    np.testing.assert_allclose(T.H @ Hm, 0.0, atol=1e-12)
    np.testing.assert_allclose(Hm @ Hm, Hm, atol=1e-12)  # a projector
    np.testing.assert_allclose(Hp, np.linalg.pinv(T.H), atol=1e-12)
    if n == m:
        np.testing.assert_allclose(Hm, 0.0, atol=1e-12)


def test_paper_force_projections() -> None:
    Pp, Pm = force_projections(np.array([[1e4, 0.0]]))
    np.testing.assert_allclose(Pp, [[1e-4], [0.0]], atol=1e-18)
    np.testing.assert_allclose(Pm, np.diag([0.0, 1.0]), atol=1e-15)


@pytest.mark.parametrize("mu", [0.0, 0.05])
@pytest.mark.parametrize(("arm", "P", "q0", "dq"), CASES)
def test_derivatives_match_central_differences(
    arm: PlanarArm, P: np.ndarray, q0: np.ndarray, dq: np.ndarray, mu: float
) -> None:
    """Along q(t) = q0 + t dq, d(H+)/dt and d(H-)/dt equal central differences.

    eps = 1e-6 s: the truncation error eps^2 |d^3 H+| / 6 is ~1e-12 and the
    round-off |H+| 1e-16 / eps ~1e-10, both far below the 1e-7 tolerance.
    """
    eps = 1e-6
    T = arm.terms(q0, dq)
    _, _, dHp, dHm = jacobian_projections(T.H, T.dH, mu)

    def proj(t: float) -> tuple[np.ndarray, np.ndarray]:
        Tt = arm.terms(q0 + t * dq, dq)
        Hp, Hm, _, _ = jacobian_projections(Tt.H, Tt.dH, mu)
        return Hp, Hm

    (Hp_p, Hm_p), (Hp_m, Hm_m) = proj(eps), proj(-eps)
    scale = 1.0 + np.abs(dHp).max()
    np.testing.assert_allclose(dHp, (Hp_p - Hp_m) / (2 * eps), atol=1e-7 * scale)
    np.testing.assert_allclose(dHm, (Hm_p - Hm_m) / (2 * eps), atol=1e-7 * scale)


def test_damped_variant() -> None:
    T = ARM2.terms(np.array([0.3, 1e-4]), np.zeros(2))  # nearly stretched: near-singular
    exact = jacobian_projections(T.H, T.dH, 0.0)
    np.testing.assert_allclose(pinv_rows(T.H), exact.H_pinv, rtol=1e-9)
    damped = jacobian_projections(T.H, T.dH, 0.05)
    np.testing.assert_allclose(pinv_rows(T.H, 0.05), damped.H_pinv, rtol=1e-12)
    assert np.linalg.norm(damped.H_pinv) < 0.01 * np.linalg.norm(exact.H_pinv)
    # With mu the damped inverse is T.H^T (T.H T.H^T + mu^2 I)^-1 by construction.
    A = T.H @ T.H.T + 0.05**2 * np.eye(2)
    np.testing.assert_allclose(damped.H_pinv, T.H.T @ np.linalg.inv(A), rtol=1e-12)


def test_sigma_min() -> None:
    T = ARM3.terms(np.array([0.2, 0.9, -0.6]), np.zeros(3))
    s = np.linalg.svd(T.H, compute_uv=False)[-1]
    assert sigma_min(T.H) == pytest.approx(s, rel=1e-12)
    assert sigma_min_from_gram(T.H @ T.H.T) == pytest.approx(s, rel=1e-9)
    stretched = ARM2.terms(np.array([0.4, 0.0]), np.zeros(2)).H  # q2 = 0: singular
    assert sigma_min(stretched) < 1e-12
    assert sigma_min_from_gram(stretched @ stretched.T) < 1e-7


@pytest.mark.parametrize(
    "P", [np.zeros((1, 2)), np.array([[1.0, 2.0], [2.0, 4.0]]), np.ones((3, 2)), np.ones(2),
          np.array([[np.nan, 1.0]])]
)
def test_bad_force_matrix(P: np.ndarray) -> None:
    with pytest.raises(ConfigError, match="^P "):
        check_full_row_rank("P", P, cols=2)


def test_wrong_column_count() -> None:
    with pytest.raises(ConfigError, match=r"P must have shape \(r, 3\)"):
        check_full_row_rank("P", np.eye(2), cols=3)


@st.composite
def full_row_rank(draw: st.DrawFn, max_cols: int = 6) -> np.ndarray:
    cols = draw(st.integers(1, max_cols))
    rows = draw(st.integers(1, cols))
    a = draw(arrays(np.float64, (rows, cols), elements=st.floats(-10, 10, width=64)))
    return a


def _well_conditioned(a: np.ndarray) -> bool:
    s = np.linalg.svd(a, compute_uv=False)
    return bool(s[-1] > 1e-3 * max(1.0, s[0]))


@settings(max_examples=200, deadline=None)
@given(H=full_row_rank(), P=full_row_rank())
def test_identities_property(H: np.ndarray, P: np.ndarray) -> None:
    assume(_well_conditioned(H) and _well_conditioned(P))
    s, m = P.shape
    m_h, n = H.shape
    Pp, Pm = force_projections(P)
    np.testing.assert_allclose(P @ Pp, np.eye(s), atol=1e-8)
    np.testing.assert_allclose(Pp @ P + Pm, np.eye(m), atol=1e-8)
    Hp, Hm, _, _ = jacobian_projections(H, np.zeros_like(H))
    np.testing.assert_allclose(H @ Hp, np.eye(m_h), atol=1e-8)
    np.testing.assert_allclose(Hp @ H + Hm, np.eye(n), atol=1e-8)


@st.composite
def task_case(draw: st.DrawFn) -> tuple[np.ndarray, ...]:
    """Random s <= m <= n, H (m x n) and P (s x m) full row rank, and vectors."""
    n = draw(st.integers(1, 5))
    m = draw(st.integers(1, n))
    s = draw(st.integers(1, m))
    el = st.floats(-10, 10, width=64)
    H = draw(arrays(np.float64, (m, n), elements=el))
    P = draw(arrays(np.float64, (s, m), elements=el))
    dq, dq_s = (draw(arrays(np.float64, (n,), elements=el)) for _ in range(2))
    v_f = draw(arrays(np.float64, (s,), elements=el))
    v_x = draw(arrays(np.float64, (m,), elements=el))
    return H, P, dq, dq_s, v_f, v_x


@settings(max_examples=200, deadline=None)
@given(case=task_case())
def test_filtered_error_decomposition_property(case: tuple[np.ndarray, ...]) -> None:
    """(19) with dF = P dx, dx = H dq: r = H+[P+(dF - v_f) + P-(dx - v_x)] + H- (dq - dq_s)
    equals dq - dq_r, dq_r = H+(P+ v_f + P- v_x) + H- dq_s; also P P+ = I, P+ P + P- = I,
    H H+ = I, H+ H + H- = I on the same random full-rank H, P."""
    H, P, dq, dq_s, v_f, v_x = case
    assume(_well_conditioned(H) and _well_conditioned(P))
    s, m = P.shape
    n = H.shape[1]
    Pp, Pm = force_projections(P)
    Hp, Hm, _, _ = jacobian_projections(H, np.zeros_like(H))
    np.testing.assert_allclose(P @ Pp, np.eye(s), atol=1e-8)
    np.testing.assert_allclose(Pp @ P + Pm, np.eye(m), atol=1e-8)
    np.testing.assert_allclose(H @ Hp, np.eye(m), atol=1e-8)
    np.testing.assert_allclose(Hp @ H + Hm, np.eye(n), atol=1e-8)
    dx = H @ dq
    dF = P @ dx
    r = Hp @ (Pp @ (dF - v_f) + Pm @ (dx - v_x)) + Hm @ (dq - dq_s)
    dq_r = Hp @ (Pp @ v_f + Pm @ v_x) + Hm @ dq_s
    scale = 1.0 + np.abs(Hp).max() * (np.abs(Pp).max() + 1.0) * (1.0 + np.abs(P).max()) * 100.0
    np.testing.assert_allclose(r, dq - dq_r, atol=1e-9 * scale)


@settings(max_examples=100, deadline=None)
@given(q1=st.floats(-3.2, 3.2), q2=st.floats(-1e-3, 1e-3), dq1=st.floats(-3, 3), dq2=st.floats(-3, 3))
def test_singular_damping_bounded_property(q1: float, q2: float, dq1: float, dq2: float) -> None:
    """Near and at q2 = 0 the damped H+ stays bounded by ~1.07 / threshold and finite."""
    T = ARM2.terms(np.array([q1, q2]), np.array([dq1, dq2]))
    smin = sigma_min_from_gram(T.H @ T.H.T)
    mu, dmu2 = singular_damping(T.H, T.dH, smin, 0.02)
    Hp, Hm, dHp, dHm = jacobian_projections(T.H, T.dH, mu, dmu2)
    assert 0.0 < mu <= 0.02 and np.isfinite(dmu2)
    assert np.linalg.norm(Hp, 2) <= 1.1 / 0.02 + 1e-9
    assert all(np.all(np.isfinite(a)) for a in (Hp, Hm, dHp, dHm))
    # the product's damped inverse is the same function
    _same_damped_inverse(T.H, T.dH, 0.02, rtol=1e-9, sigma_atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(q1=st.floats(-3.2, 3.2), q2=st.floats(-1e-3, 1e-3), q3=st.floats(-1e-3, 1e-3),
       dq=arrays(np.float64, (3,), elements=st.floats(-3, 3)))
def test_singular_damping_bounded_property_redundant(q1: float, q2: float, q3: float, dq: np.ndarray) -> None:
    """The same on the redundant 3-link arm, near and at its stretched singularity (q2 = q3 = 0):
    the product's damped H+ (the only inverse it has for n > 2) is the oracle's, bounded and
    finite. For n > 2 sigma_min comes from det(H H^T), which loses half the digits at the
    singularity: within 1e-7 of the SVD's there (about sqrt(eps) |H|), as the oracle's own
    Gram form (test_sigma_min)."""
    T = ARM3.terms(np.array([q1, q2, q3]), dq)
    Hp, _Hm, _dHp = _same_damped_inverse(T.H, T.dH, 0.02, rtol=1e-7, sigma_atol=1e-7)
    assert np.linalg.norm(Hp, 2) <= 1.1 / 0.02 + 1e-9


def _product_inverse(H: np.ndarray, dH: np.ndarray,
                     threshold: float) -> tuple[float, float, np.ndarray, np.ndarray, np.ndarray]:
    """(sigma_min, mu, H+, d(H+), H-) of hfpc.control.kernel for any 2 x n H."""
    n = H.shape[1]
    smin, big = kernel.sigma_min(H)
    Hp, dHp, Hm = np.full((n, 2), np.nan), np.full((n, 2), np.nan), np.full((n, n), np.nan)
    mu = kernel.pseudo_inverse(H, dH, smin, big, threshold, Hp, dHp, Hm)
    return smin, mu, Hp, dHp, Hm


def _close(got: np.ndarray, want: np.ndarray, rtol: float, what: str) -> None:
    scale = max(1.0, float(np.abs(want).max()))
    np.testing.assert_allclose(got, want, rtol=rtol, atol=rtol * scale, err_msg=what)


def _same_damped_inverse(H: np.ndarray, dH: np.ndarray, threshold: float, rtol: float,
                         sigma_atol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The product's sigma_min(H) against the SVD's, and its H+, d(H+), H- and mu against the
    oracle's damping and projections at that sigma; returns the product's H+, H-, d(H+)."""
    smin, mu, Hp, dHp, Hm = _product_inverse(H, dH, threshold)
    assert smin == pytest.approx(sigma_min(H), rel=rtol, abs=sigma_atol)
    mu_o, dmu2_o = singular_damping(H, dH, smin, threshold)
    assert mu == pytest.approx(mu_o, rel=1e-12, abs=1e-15)
    Hp_o, Hm_o, dHp_o, _ = jacobian_projections(H, dH, mu_o, dmu2_o)
    _close(Hp, Hp_o, rtol, "H+")
    _close(dHp, dHp_o, rtol, "d(H+)")
    _close(Hm, Hm_o, rtol, "H-")
    assert all(np.all(np.isfinite(a)) for a in (Hp, Hm, dHp))
    return Hp, Hm, dHp


@pytest.mark.parametrize(("arm", "P", "q0", "dq"), CASES[:2])
def test_product_exact_inverse_equals_the_projections(arm: PlanarArm, P: np.ndarray, q0: np.ndarray,
                                                      dq: np.ndarray) -> None:
    """Away from a singularity (threshold 0: undamped) the product's H+ is the pseudo-inverse,
    its d(H+) and H- the oracle's, for n = 2 (H- = 0) and the redundant n = 3 (H- a projector)."""
    T = arm.terms(q0, dq)
    smin, mu, Hp, dHp, Hm = _product_inverse(T.H, T.dH, 0.0)
    assert mu == 0.0 and smin == pytest.approx(sigma_min(T.H), rel=1e-12)
    exact = jacobian_projections(T.H, T.dH)
    _close(Hp, np.linalg.pinv(T.H), 1e-12, "H+")
    _close(dHp, exact.dH_pinv, 1e-10, "d(H+)")
    _close(Hm, exact.H_null, 1e-12, "H-")
    np.testing.assert_allclose(T.H @ Hp, np.eye(2), atol=1e-12)
    np.testing.assert_allclose(Hm @ Hm, Hm, atol=1e-12)
    assert (np.abs(Hm).max() > 0.1) == (arm.n > 2)


def test_varying_damping_derivatives_match_central_differences() -> None:
    """Below the threshold mu changes along the motion; d(mu^2)/dt keeps d(H+)/dt exact."""
    q0, dq = np.array([0.3, 0.05]), np.array([0.4, 0.7])

    def proj(t: float) -> tuple[np.ndarray, ...]:
        T = ARM2.terms(q0 + t * dq, dq)
        smin = sigma_min_from_gram(T.H @ T.H.T)
        mu, dmu2 = singular_damping(T.H, T.dH, smin, 0.02)
        assert mu > 0.0
        return jacobian_projections(T.H, T.dH, mu, dmu2)

    eps = 1e-6
    Hp, Hm, dHp, dHm = proj(0.0)
    (Hp_p, Hm_p, _, _), (Hp_m, Hm_m, _, _) = proj(eps), proj(-eps)
    scale = 1.0 + np.abs(dHp).max()
    np.testing.assert_allclose(dHp, (Hp_p - Hp_m) / (2 * eps), atol=1e-6 * scale)
    np.testing.assert_allclose(dHm, (Hm_p - Hm_m) / (2 * eps), atol=1e-6 * scale)


@pytest.mark.parametrize("arm", [ARM2, ARM3], ids=["paper-2link", "redundant-3link"])
def test_product_joint_errors_equal_the_projections(arm: PlanarArm) -> None:
    """hfpc.control.kernel.joint_errors: dq_r = H+ u, r = H+ e + H- dq, ddq_r = d(H+) u + H+ du
    with the damped H+ and its exact derivative on near-singular states (and the exact inverse
    on the others), for the paper arm and the redundant 3-link arm."""
    rng = np.random.default_rng(11)
    n, damped = arm.n, 0
    for _ in range(100):
        q = np.concatenate([[rng.uniform(-1, 1)], rng.normal(0, 0.1, n - 1)])
        dq = rng.normal(0, 0.5, n)
        T = arm.terms(q, dq)
        smin, big = kernel.sigma_min(T.H)
        mu, dmu2 = singular_damping(T.H, T.dH, smin, 0.02)
        damped += smin < 0.02
        Hp, Hm, dHp, _ = jacobian_projections(T.H, T.dH, mu, dmu2)
        u, e, du = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        task = np.zeros(16)
        task[0:2], task[2:4], task[4:6] = u, e, du
        wk = np.full((4, n), np.nan)
        mats = np.zeros((n, 2)), np.zeros((n, 2)), np.zeros((n, n))
        row = np.zeros(WIDTH)
        got_mu = kernel.joint_errors(T.H, T.dH, q, dq, task, np.zeros(n), HOLD, 1.0, smin, big, 0.02,
                                     wk, *mats, row)
        want = np.array([*(Hp @ u), *(Hp @ e + Hm @ dq), *(dHp @ u + Hp @ du)])
        np.testing.assert_allclose(wk[:3].ravel(), want, rtol=1e-9, atol=1e-9 * np.abs(want).max())
        null = row[COLUMN["null_error"]:COLUMN["null_error"] + n]
        np.testing.assert_allclose(null, Hm @ dq, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(dq).max()))
        assert got_mu == pytest.approx(mu, rel=1e-12, abs=1e-15)
    assert 20 < damped < 100  # both regimes visited
