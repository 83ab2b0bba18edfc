"""LSTDQ (thesis eqs. 2.31-2.34) against exact LQG Q-functions, plus its algebra and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.envs.lqg import LQGSystem, affine_policy_q, lqg_reward, lqg_step, optimal_policy
from frugalrl.errors import (
    EmptyDataError,
    IllConditionedError,
    NonFiniteError,
    ParameterError,
    ShapeError,
)
from frugalrl.features.quadratic import quadratic_features
from frugalrl.rl.lstdq import lstdq, lstdq_factorize

GAMMA = 0.9


def lqg_dataset(
    system: LQGSystem,
    K: np.ndarray,
    k: np.ndarray,
    n: int,
    rng: np.random.Generator,
    *,
    noise: bool = False,
    linear: bool = True,
    constant: bool = True,
    spread: float = 2.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exploratory LQG data: uniform states and actions around the goal, the target policy
    ``u = -K x + k`` at the successor state. Returns ``(Ψ, Ψ', r)``."""
    ns, m = system.state_dim, system.action_dim
    x = system.goal + rng.uniform(-spread, spread, (n, ns))
    u = system.u_bar + rng.uniform(-spread, spread, (n, m))
    v = rng.multivariate_normal(np.zeros(ns), system.V, size=n) if noise else np.zeros((n, ns))
    x_next = lqg_step(system, x, u, v)
    u_next = k - x_next @ np.atleast_2d(K).T
    psi = quadratic_features(x, u, linear=linear, constant=constant)
    psi_next = quadratic_features(x_next, u_next, linear=linear, constant=constant)
    return psi, psi_next, lqg_reward(system, x, u)


def random_2d_system(rng: np.random.Generator, *, noise: float = 0.0) -> LQGSystem:
    A = rng.normal(size=(2, 2))
    A *= 1.1 / np.max(np.abs(np.linalg.eigvals(A)))  # open-loop unstable
    B = rng.normal(size=(2, 2))
    return LQGSystem(A, B, np.diag([1.0, 2.0]), 0.5 * np.eye(2), V=noise * np.eye(2), goal=[1, -1])


# ----------------------------------------------------------------------------- exactness


def test_scalar_lqg_noise_free_is_exact(rng: np.random.Generator) -> None:
    system = LQGSystem(1.0, 1.0, 1.0, 1.0)
    K = np.array([[0.5]])
    psi, psi_next, r = lqg_dataset(system, K, np.zeros(1), 50, rng, linear=False, constant=False)
    w = lstdq(psi, psi_next, r, GAMMA)
    exact = affine_policy_q(system, K, GAMMA).feature_coefficients(linear=False, constant=False)
    np.testing.assert_allclose(w, exact, atol=1e-8)
    # ψ = [s², a², sa] ordering: Q(s, a) = -s² - a² + γ P (s + a)², so the a² and sa
    # coefficients differ by a factor 2 and share P.
    assert w[2] == pytest.approx(2 * (w[1] + 1.0), abs=1e-8)


def test_2d_affine_policy_with_goal_noise_free_is_exact(rng: np.random.Generator) -> None:
    system = random_2d_system(rng)
    K_opt, k_opt = optimal_policy(system, GAMMA)
    # A suboptimal but stabilizing affine policy: the optimal one, perturbed.
    K = K_opt + 0.05 * rng.normal(size=K_opt.shape)
    k = k_opt + 0.3
    q = affine_policy_q(system, K, GAMMA, k)
    psi, psi_next, r = lqg_dataset(system, K, k, 400, rng)
    w = lstdq(psi, psi_next, r, GAMMA)
    exact = q.feature_coefficients(linear=True, constant=True)
    np.testing.assert_allclose(w, exact, atol=1e-6 * max(1.0, np.max(np.abs(exact))))
    x = rng.normal(size=(5, 2))
    u = rng.normal(size=(5, 2))
    np.testing.assert_allclose(
        quadratic_features(x, u, linear=True, constant=True) @ w, q(x, u), rtol=1e-7
    )


def test_2d_noisy_lqg_is_consistent(rng: np.random.Generator) -> None:
    """With process noise LSTDQ is only consistent: the error shrinks with n, to a few percent at
    n = 1e5 (the constant γ/(1-γ)·tr(S V) of the noise is the noisiest coefficient)."""
    system = random_2d_system(rng, noise=0.05)
    K, k = optimal_policy(system, GAMMA)
    exact = affine_policy_q(system, K, GAMMA, k).feature_coefficients(linear=True, constant=True)
    errors = []
    for n in (2_000, 100_000):
        psi, psi_next, r = lqg_dataset(system, K, k, n, rng, noise=True)
        w = lstdq(psi, psi_next, r, GAMMA)
        errors.append(np.max(np.abs(w - exact)[:-1]) / np.max(np.abs(exact[:-1])))
    assert errors[1] < 5e-2
    assert errors[1] < errors[0]
    assert w[-1] == pytest.approx(exact[-1], rel=5e-2)


# ----------------------------------------------------------------------------- algebra


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(20, 80),
    d=st.integers(1, 6),
    k=st.integers(1, 4),
    gamma=st.floats(0.0, 0.95),
    seed=st.integers(0, 2**31 - 1),
)
def test_one_factorization_serves_many_rewards(
    n: int, d: int, k: int, gamma: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    psi = rng.normal(size=(n, d))
    psi_next = 0.5 * rng.normal(size=(n, d))
    rewards = rng.normal(size=(n, k))
    fac = lstdq_factorize(psi, psi_next, gamma)
    W = fac.solve(rewards)
    assert W.shape == (d, k)
    for j in range(k):
        np.testing.assert_allclose(W[:, j], lstdq(psi, psi_next, rewards[:, j], gamma), atol=1e-9)
    # Linear in the reward: ω(Φθ) = ω(Φ) θ (SPEC §4).
    theta = rng.normal(size=k)
    np.testing.assert_allclose(fac.solve(rewards @ theta), W @ theta, atol=1e-9)
    # And it solves the normal equations Â ω = b̂ (2.32-2.33).
    A_hat = psi.T @ (psi - gamma * psi_next) / n
    np.testing.assert_allclose(A_hat @ W, psi.T @ rewards / n, atol=1e-9)
    np.testing.assert_allclose(fac.solve_moments(fac.reward_moments(rewards)), W, atol=1e-12)


def test_ridge_term(rng: np.random.Generator) -> None:
    n, d = 100, 4
    psi = rng.normal(size=(n, d))
    psi_next = 0.5 * rng.normal(size=(n, d))
    r = rng.normal(size=n)
    A_hat = psi.T @ (psi - GAMMA * psi_next) / n
    b_hat = psi.T @ r / n
    fac = lstdq_factorize(psi, psi_next, GAMMA, ridge=0.3)
    assert fac.ridge == 0.3
    np.testing.assert_allclose(fac.solve(r), np.linalg.solve(A_hat + 0.3 * np.eye(d), b_hat))
    # A huge ridge shrinks ω towards b̂ / ridge.
    big = lstdq(psi, psi_next, r, GAMMA, ridge=1e8)
    np.testing.assert_allclose(big * 1e8, b_hat, rtol=1e-5)
    # A ridge makes a rank-deficient basis solvable.
    dup = np.hstack([psi, psi[:, :1]])
    dup_next = np.hstack([psi_next, psi_next[:, :1]])
    with pytest.raises(IllConditionedError):
        lstdq_factorize(dup, dup_next, GAMMA)
    assert np.all(np.isfinite(lstdq(dup, dup_next, r, GAMMA, ridge=1e-3)))


def test_terminal_masking(rng: np.random.Generator) -> None:
    n, d = 60, 3
    psi = rng.normal(size=(n, d))
    psi_next = rng.normal(size=(n, d))
    r = rng.normal(size=n)
    term = rng.random(n) < 0.3
    masked = np.where(term[:, None], 0.0, psi_next)
    np.testing.assert_allclose(
        lstdq(psi, psi_next, r, GAMMA, terminated=term), lstdq(psi, masked, r, GAMMA)
    )
    # Every transition terminal: Q = r, so LSTDQ is the least-squares regression of r on Ψ.
    all_term = np.ones(n, dtype=bool)
    ls, *_ = np.linalg.lstsq(psi, r, rcond=None)
    np.testing.assert_allclose(lstdq(psi, psi_next, r, GAMMA, terminated=all_term), ls)
    with pytest.raises(ShapeError, match="terminated"):
        lstdq(psi, psi_next, r, GAMMA, terminated=term[:-1])


# ----------------------------------------------------------------------------- bad input


def _data(rng: np.random.Generator, n: int = 30, d: int = 3) -> tuple[np.ndarray, ...]:
    return rng.normal(size=(n, d)), 0.5 * rng.normal(size=(n, d)), rng.normal(size=n)


def test_rank_deficient_features_report_condition_number(rng: np.random.Generator) -> None:
    psi, psi_next, r = _data(rng)
    dup = np.hstack([psi, psi[:, 1:2]])
    dup_next = np.hstack([psi_next, psi_next[:, 1:2]])
    with pytest.raises(IllConditionedError, match=r"condition number (inf|\d)"):
        lstdq(dup, dup_next, r, GAMMA)


@pytest.mark.parametrize("gamma", [1.0, -0.1, 1.5, float("nan")])
def test_bad_discount(rng: np.random.Generator, gamma: float) -> None:
    psi, psi_next, r = _data(rng)
    with pytest.raises(ParameterError, match="gamma"):
        lstdq(psi, psi_next, r, gamma)


@pytest.mark.parametrize("ridge", [-1e-3, float("inf"), float("nan")])
def test_bad_ridge(rng: np.random.Generator, ridge: float) -> None:
    psi, psi_next, r = _data(rng)
    with pytest.raises(ParameterError, match="ridge"):
        lstdq(psi, psi_next, r, GAMMA, ridge=ridge)


def test_empty_data() -> None:
    with pytest.raises(EmptyDataError, match="at least one transition"):
        lstdq(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), GAMMA)


def test_mismatched_shapes(rng: np.random.Generator) -> None:
    psi, psi_next, r = _data(rng)
    with pytest.raises(ShapeError, match="psi_next"):
        lstdq(psi, psi_next[:-1], r, GAMMA)
    with pytest.raises(ShapeError, match="psi_next"):
        lstdq(psi, psi_next[:, :2], r, GAMMA)
    with pytest.raises(ShapeError, match="rewards"):
        lstdq(psi, psi_next, r[:-1], GAMMA)
    with pytest.raises(ShapeError, match="psi"):
        lstdq(psi[:, 0], psi_next, r, GAMMA)
    fac = lstdq_factorize(psi, psi_next, GAMMA)
    with pytest.raises(ShapeError, match="rewards"):
        fac.solve(np.zeros((len(r), 2, 2)))
    with pytest.raises(ShapeError, match="b has"):
        fac.solve_moments(np.zeros(4))


@pytest.mark.parametrize("which", ["psi", "psi_next", "rewards"])
def test_non_finite_input(rng: np.random.Generator, which: str) -> None:
    data = dict(zip(("psi", "psi_next", "rewards"), _data(rng), strict=True))
    data[which] = data[which].copy()
    data[which].flat[3] = np.nan
    with pytest.raises(NonFiniteError, match=which):
        lstdq(data["psi"], data["psi_next"], data["rewards"], GAMMA)
