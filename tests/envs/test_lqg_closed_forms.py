"""Closed forms of :mod:`frugalrl.envs.lqg` against independent oracles (thesis A.5-A.11, 3.58)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from frugalrl.envs import (
    EXPERT_DISCOUNT,
    BatchedLQG,
    LQGSystem,
    QuadraticForm,
    affine_policy_q,
    affine_policy_value,
    lqg_reward,
    optimal_gain,
    optimal_policy,
    scalar_lqg_system,
)
from frugalrl.errors import NotStabilizableError, ParameterError, ShapeError
from frugalrl.features.quadratic import quadratic_features


def riccati_value_iteration(system: LQGSystem, gamma: float) -> np.ndarray:
    """Test-only oracle: iterate the discounted Riccati recursion (A.6 with γ) to its fixed point
    and return the gain ``K = γ (R + γBᵀPB)⁻¹ BᵀPA``."""
    A, B, Q, R = system.A, system.B, system.Q, system.R
    P = np.zeros_like(Q)
    for _ in range(200_000):
        G = R + gamma * B.T @ P @ B
        P_new = Q + gamma * A.T @ P @ A - gamma**2 * A.T @ P @ B @ np.linalg.solve(G, B.T @ P @ A)
        if np.max(np.abs(P_new - P)) < 1e-13 * max(1.0, np.max(np.abs(P_new))):
            P = P_new
            break
        P = P_new
    else:  # pragma: no cover - the oracle itself failed
        raise AssertionError("value iteration did not converge")
    return gamma * np.linalg.solve(R + gamma * B.T @ P @ B, B.T @ P @ A)


def test_scalar_expert_gain_matches_thesis() -> None:
    # (3.58): π^E(s) ≈ -0.58 s; the exact discounted gain is 0.5884.
    K = optimal_gain(scalar_lqg_system(), EXPERT_DISCOUNT)
    assert K.shape == (1, 1)
    assert round(float(K[0, 0]), 3) == 0.588


def test_scalar_gain_closed_form() -> None:
    # Scalar discounted Riccati P = 1 + γP - γ²P²/(1 + γP), times (1 + γP):
    # γP² + (1 - 2γ)P - 1 = 0; the stabilizing solution is the positive root.
    gamma = 0.9
    P = (-(1 - 2 * gamma) + np.sqrt((1 - 2 * gamma) ** 2 + 4 * gamma)) / (2 * gamma)
    assert optimal_gain(scalar_lqg_system(), gamma)[0, 0] == pytest.approx(
        gamma * P / (1 + gamma * P), rel=1e-12
    )


@pytest.mark.parametrize(("n", "m", "seed"), [(2, 1, 0), (2, 2, 1), (3, 1, 2), (3, 2, 3)])
def test_optimal_gain_matches_value_iteration(
    n: int, m: int, seed: int, make_system: Callable[..., LQGSystem]
) -> None:
    system = make_system(np.random.default_rng(seed), n, m)
    gamma = 0.95
    np.testing.assert_allclose(
        optimal_gain(system, gamma), riccati_value_iteration(system, gamma), rtol=1e-7, atol=1e-9
    )


def test_optimal_policy_beats_perturbed_policies(make_system: Callable[..., LQGSystem]) -> None:
    rng = np.random.default_rng(7)
    system = make_system(rng, 3, 2, noise=0.05, goal=True)
    gamma = 0.9
    K, k = optimal_policy(system, gamma)
    x = rng.uniform(-1, 1, size=(50, 3))
    v_opt = affine_policy_value(system, K, gamma, k)(x)
    for _ in range(5):
        dK = 0.05 * rng.normal(size=K.shape)
        dk = 0.05 * rng.normal(size=k.shape)
        v_other = affine_policy_value(system, K + dK, gamma, k + dk)(x)
        assert np.all(v_other <= v_opt + 1e-9)


def _mc_q(
    system: LQGSystem,
    K: np.ndarray,
    k: np.ndarray,
    gamma: float,
    x0: np.ndarray,
    u0: np.ndarray,
    n_rollouts: int,
    steps: int,
    rng: np.random.Generator,
) -> tuple[float, float]:
    """Monte-Carlo estimate of Q(x0, u0) and its standard error (first u0, then the policy)."""
    sim = BatchedLQG(system)
    x = np.repeat(x0[None, :], n_rollouts, axis=0)
    u = np.repeat(u0[None, :], n_rollouts, axis=0)
    ret = np.zeros(n_rollouts)
    for t in range(steps):
        x, r = sim.step(x, u, rng)
        ret += gamma**t * r
        u = -x @ K.T + k
    return float(ret.mean()), float(ret.std(ddof=1) / np.sqrt(n_rollouts))


def test_affine_policy_q_matches_monte_carlo(make_system: Callable[..., LQGSystem]) -> None:
    rng = np.random.default_rng(11)
    system = make_system(rng, 2, 2, noise=0.1, goal=True)
    gamma = 0.8
    K_opt, k_opt = optimal_policy(system, gamma)
    # A suboptimal but stabilizing affine policy with its own offset.
    K = K_opt + 0.1 * rng.normal(size=K_opt.shape)
    k = k_opt + np.array([0.3, -0.2])
    q = affine_policy_q(system, K, gamma, k)
    steps = 120  # γ^120 ≈ 2.4e-12: the truncation bias is far below the tolerance.
    for x0, u0 in [
        (np.array([0.5, -0.5]), np.array([0.2, 0.1])),
        (np.array([-1.0, 0.3]), np.array([-0.4, 0.6])),
    ]:
        mean, se = _mc_q(system, K, k, gamma, x0, u0, 20_000, steps, rng)
        exact = float(q(x0[None], u0[None])[0])
        # The return is a sum of many Gaussian-driven terms: the mean is ~normal, so a 4-SE band
        # has a false-failure probability of ~6e-5 (and the test is seeded).
        assert abs(mean - exact) < 4 * se, (mean, exact, se)
        assert se < 0.05 * abs(exact)  # the band is tight enough for the test to mean something


def test_value_equals_q_of_policy_action(make_system: Callable[..., LQGSystem]) -> None:
    rng = np.random.default_rng(3)
    system = make_system(rng, 3, 2, noise=0.2, goal=True)
    gamma = 0.85
    K, k = optimal_policy(system, gamma)
    K = K + 0.05 * rng.normal(size=K.shape)
    k = k + 0.1
    x = rng.normal(size=(40, 3))
    u = -x @ K.T + k
    np.testing.assert_allclose(
        affine_policy_value(system, K, gamma, k)(x),
        affine_policy_q(system, K, gamma, k)(x, u),
        rtol=1e-10,
        atol=1e-10,
    )


def test_bellman_identity_exact(make_system: Callable[..., LQGSystem]) -> None:
    # Q(x, u) = r(x, u) + γ E V(x'), with x' = Ax + Bu + v, v ~ N(0, V):
    # E [x';1]ᵀS[x';1] = [μ;1]ᵀS[μ;1] + tr(S_xx V) for μ = Ax + Bu.
    rng = np.random.default_rng(5)
    system = make_system(rng, 3, 1, noise=0.3, goal=True)
    gamma = 0.9
    K, k = optimal_policy(system, gamma)
    K = 0.9 * K
    value = affine_policy_value(system, K, gamma, k)
    q = affine_policy_q(system, K, gamma, k)
    x = rng.normal(size=(30, 3))
    u = rng.normal(size=(30, 1))
    mu = x @ system.A.T + u @ system.B.T
    expected_v_next = value(mu) + np.trace(value.H[:3, :3] @ system.V)
    rhs = lqg_reward(system, x, u) + gamma * expected_v_next
    np.testing.assert_allclose(q(x, u), rhs, rtol=1e-10, atol=1e-10)


def test_noise_only_shifts_the_constant(make_system: Callable[..., LQGSystem]) -> None:
    rng = np.random.default_rng(8)
    base = make_system(rng, 2, 1)
    noisy = LQGSystem(base.A, base.B, base.Q, base.R, 0.4 * np.eye(2), base.goal)
    gamma = 0.7
    K = optimal_gain(base, gamma)
    H0 = affine_policy_q(base, K, gamma).H
    H1 = affine_policy_q(noisy, K, gamma).H
    np.testing.assert_allclose(H1[:-1, :], H0[:-1, :], atol=1e-10)
    S = affine_policy_value(base, K, gamma).H[:2, :2]
    assert H1[-1, -1] - H0[-1, -1] == pytest.approx(gamma / (1 - gamma) * np.trace(S * 0.4))


# --- QuadraticForm properties -------------------------------------------------------------------


@st.composite
def forms_and_batches(draw: st.DrawFn) -> tuple[QuadraticForm, np.ndarray]:
    d = draw(st.integers(1, 4))
    n = draw(st.integers(1, 6))
    elems = st.floats(-10, 10, allow_nan=False, allow_infinity=False)
    H = draw(arrays(np.float64, (d + 1, d + 1), elements=elems))
    y = draw(arrays(np.float64, (n, d), elements=elems))
    return QuadraticForm(H), y


@settings(max_examples=40, deadline=None)
@given(forms_and_batches())
def test_quadratic_form_batch_consistency(case: tuple[QuadraticForm, np.ndarray]) -> None:
    form, y = case
    batch = form(y)
    assert batch.shape == (y.shape[0],)
    rows = np.array([form(y[i : i + 1])[0] for i in range(y.shape[0])])
    np.testing.assert_allclose(batch, rows, rtol=1e-12, atol=1e-9)
    # Direct definition [y; 1]ᵀ H [y; 1].
    z = np.hstack([y, np.ones((y.shape[0], 1))])
    np.testing.assert_allclose(batch, np.einsum("ni,ij,nj->n", z, form.H, z), rtol=1e-9, atol=1e-7)
    # Splitting the columns into parts does not change the value.
    if y.shape[1] > 1:
        np.testing.assert_allclose(form(y[:, :1], y[:, 1:]), batch, rtol=1e-12, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(forms_and_batches())
def test_quadratic_form_feature_coefficients(case: tuple[QuadraticForm, np.ndarray]) -> None:
    form, y = case
    omega = form.feature_coefficients(linear=True, constant=True)
    phi = quadratic_features(y, linear=True, constant=True)
    np.testing.assert_allclose(phi @ omega, form(y), rtol=1e-9, atol=1e-7)


def test_feature_coefficients_rejects_missing_terms() -> None:
    form = affine_policy_q(scalar_lqg_system(noise=0.1), 0.5, 0.9)
    with pytest.raises(ParameterError, match="constant term"):
        form.feature_coefficients(linear=True, constant=False)
    shifted = affine_policy_q(scalar_lqg_system(goal=0.4, a_scale=0.85), 0.5, 0.9, k=0.3)
    with pytest.raises(ParameterError, match="linear terms"):
        shifted.feature_coefficients(linear=False, constant=True)
    # The noise-free, unshifted scalar Q-function is exactly in span[s², a², sa] (§3.4.3.1).
    exact = affine_policy_q(scalar_lqg_system(), 0.5, 0.9)
    assert exact.feature_coefficients(linear=False, constant=False).shape == (3,)


# --- bad input ----------------------------------------------------------------------------------


def test_mismatched_shapes() -> None:
    eye2 = np.eye(2)
    with pytest.raises(ShapeError, match="A must be square"):
        LQGSystem(np.ones((2, 3)), np.ones((2, 1)), eye2, 1.0)
    with pytest.raises(ShapeError, match="B must have shape"):
        LQGSystem(eye2, np.ones((3, 1)), eye2, 1.0)
    with pytest.raises(ShapeError, match="Q must be"):
        LQGSystem(eye2, np.ones((2, 1)), np.eye(3), 1.0)
    with pytest.raises(ShapeError, match="R must be"):
        LQGSystem(eye2, np.ones((2, 1)), eye2, eye2)
    with pytest.raises(ShapeError, match="goal must have shape"):
        LQGSystem(eye2, np.ones((2, 1)), eye2, 1.0, goal=[1.0, 2.0, 3.0])
    with pytest.raises(ShapeError, match="symmetric"):
        LQGSystem(eye2, np.ones((2, 1)), np.array([[1.0, 0.5], [0.0, 1.0]]), 1.0)


def test_cost_definiteness() -> None:
    with pytest.raises(ParameterError, match="Q must be positive semi-definite"):
        LQGSystem(1.0, 1.0, -1.0, 1.0)
    with pytest.raises(ParameterError, match="R must be positive definite"):
        LQGSystem(1.0, 1.0, 1.0, 0.0)
    with pytest.raises(ParameterError, match="noise covariance V must be positive semi-definite"):
        LQGSystem(1.0, 1.0, 1.0, 1.0, V=-0.1)


def test_not_stabilizable() -> None:
    system = LQGSystem(2.0, 0.0, 1.0, 1.0)
    with pytest.raises(NotStabilizableError, match="not stabilizable"):
        optimal_gain(system, 0.9)
    # A small enough discount makes the same system "stable" in the discounted sense.
    assert optimal_gain(system, 0.2)[0, 0] == 0.0


@pytest.mark.parametrize("gamma", [-0.1, 1.0, 1.5, float("nan")])
def test_discount_out_of_range(gamma: float) -> None:
    system = scalar_lqg_system()
    with pytest.raises(ParameterError, match=r"gamma must lie in \[0, 1\)"):
        optimal_gain(system, gamma)
    with pytest.raises(ParameterError, match=r"gamma must lie in \[0, 1\)"):
        affine_policy_q(system, 0.5, gamma)


def test_goal_not_equilibrium() -> None:
    with pytest.raises(ParameterError, match="not an equilibrium"):
        LQGSystem(0.5 * np.eye(2), [[1.0], [0.0]], np.eye(2), 1.0, goal=[0.0, 1.0])


def test_non_stabilizing_policy() -> None:
    system = scalar_lqg_system()
    # u = x gives x' = 2x: √0.9 · 2 ≥ 1.
    with pytest.raises(NotStabilizableError, match="does not stabilize"):
        affine_policy_q(system, -1.0, 0.9)
    with pytest.raises(NotStabilizableError, match="does not stabilize"):
        affine_policy_value(system, -1.0, 0.9)


def test_policy_gain_shape() -> None:
    with pytest.raises(ShapeError, match="gain K must have shape"):
        affine_policy_q(scalar_lqg_system(), [0.5, 0.5], 0.9)
