"""Behavioural cloning, the LQ closed forms and the demonstrations container."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.envs.lqg import LQGSystem, affine_policy_value, optimal_gain, optimal_policy
from frugalrl.errors import (
    EmptyDataError,
    IllConditionedError,
    InfeasibleError,
    ParameterError,
    ShapeError,
)
from frugalrl.irl import scalar_lqg_irl_problem
from frugalrl.irl.baselines import (
    Demonstrations,
    behavioural_cloning,
    demonstrations_from_problem,
    lq_feature_expectations,
    lq_optimal_policy,
)

EXACT = {"psi_linear": True, "psi_constant": True, "policy_offset": True}


def test_bc_recovers_gain_offset_and_noise_std() -> None:
    rng = np.random.default_rng(0)
    s = rng.uniform(-1, 1, size=(20_000, 2))
    W = np.array([[-0.5, 0.3], [0.1, -1.2]])
    b = np.array([0.2, -0.4])
    a = s @ W.T + b + np.array([0.05, 0.2]) * rng.standard_normal((20_000, 2))
    fit = behavioural_cloning(s, a, offset=True)
    np.testing.assert_allclose(fit.gain, W, atol=0.01)
    np.testing.assert_allclose(fit.weights[:, -1], b, atol=0.01)
    np.testing.assert_allclose(fit.std, [0.05, 0.2], rtol=0.03)
    pol = fit.to_policy()
    np.testing.assert_allclose(pol.mean(s[:5]), fit(s[:5]))


def test_bc_noise_free_is_exact_and_features_work() -> None:
    s = np.linspace(-1, 1, 11).reshape(-1, 1)
    fit = behavioural_cloning(s, -0.588 * s)
    np.testing.assert_allclose(fit.weights, [[-0.588]], atol=1e-12)
    feat = behavioural_cloning(s, 2 * s**2 + 1, features=lambda x: np.hstack([x**2]), offset=True)
    np.testing.assert_allclose(feat.weights, [[2.0, 1.0]], atol=1e-10)
    ridge = behavioural_cloning(s, -0.588 * s, ridge=1e6)
    assert abs(ridge.weights[0, 0]) < 0.01


def test_bc_bad_input() -> None:
    with pytest.raises(EmptyDataError):
        behavioural_cloning(np.zeros((0, 1)), np.zeros((0, 1)))
    with pytest.raises(ShapeError):
        behavioural_cloning(np.zeros((3, 1)), np.zeros((2, 1)))
    with pytest.raises(IllConditionedError, match="ridge"):
        behavioural_cloning(np.ones((3, 1)), np.zeros((3, 1)), offset=True)
    with pytest.raises(ParameterError):
        behavioural_cloning(np.ones((3, 1)), np.zeros((3, 1)), ridge=-1.0)


def test_lq_optimal_policy_matches_riccati_with_goal() -> None:
    system = LQGSystem([[1.0, 0.1], [0.0, 0.9]], [[0.0], [0.5]], np.diag([1.0, 0.5]), [[0.3]])
    shifted = system.with_goal([0.4, 0.0]) if False else system
    K, k = optimal_policy(shifted, 0.9)
    pol = lq_optimal_policy(system.A, system.B, -system.reward_matrix(), 0.9)
    np.testing.assert_allclose(pol.K, K, atol=1e-8)
    np.testing.assert_allclose(pol.k, k, atol=1e-8)
    scalar = LQGSystem(1.0, 1.0, 1.0, 1.0, goal=[0.5])
    Ks, ks = optimal_policy(scalar, 0.9)
    pol = lq_optimal_policy(1.0, 1.0, -scalar.reward_matrix(), 0.9)
    np.testing.assert_allclose(pol.K, Ks, atol=1e-8)
    np.testing.assert_allclose(pol.k, ks, atol=1e-8)
    assert np.all(np.linalg.eigvalsh(pol.M_aa) < 0)
    np.testing.assert_allclose(
        lq_optimal_policy(1.0, 1.0, -LQGSystem(1, 1, 1, 1).reward_matrix(), 0.9).K,
        optimal_gain(LQGSystem(1, 1, 1, 1), 0.9),
        atol=1e-10,
    )


def test_lq_optimal_policy_rejects_convex_reward() -> None:
    H = LQGSystem(1, 1, 1, 1).reward_matrix()  # r = +s² + a²: no optimum
    with pytest.raises(InfeasibleError, match="concave"):
        lq_optimal_policy(1.0, 1.0, H, 0.9)
    with pytest.raises(ShapeError):
        lq_optimal_policy(1.0, 1.0, np.eye(2), 0.9)


def test_feature_expectations_match_value_function_and_monte_carlo() -> None:
    system = LQGSystem(1.0, 1.0, 1.0, 1.0)
    H = -system.reward_matrix()[None]
    x0 = np.array([[0.5], [-1.0]])
    K = np.array([[0.588]])
    # Long horizon, no action noise: the exact discounted value of the policy.
    mu = lq_feature_expectations(
        1.0, 1.0, H, K, np.zeros(1), action_std=0.0, init_states=x0, horizon=400, gamma=0.9
    )
    V = affine_policy_value(system, K, 0.9)
    np.testing.assert_allclose(mu[0], np.mean(V(x0)), rtol=1e-8)
    # Short horizon with action noise against Monte Carlo.
    rng = np.random.default_rng(1)
    s = np.repeat(x0, 20_000, axis=0)
    tot = np.zeros(s.shape[0])
    for t in range(3):
        a = -0.588 * s + 0.1 * rng.standard_normal(s.shape)
        tot += 0.9**t * (-(s**2) - a**2)[:, 0]
        s = s + a
    mu3 = lq_feature_expectations(
        1.0, 1.0, H, K, np.zeros(1), action_std=0.1, init_states=x0, horizon=3, gamma=0.9
    )
    np.testing.assert_allclose(mu3[0], tot.mean(), rtol=0.01)


def test_demonstrations_from_problem_round_trip() -> None:
    p = scalar_lqg_irl_problem(0.0, rng=np.random.default_rng(3), **EXACT)
    d = demonstrations_from_problem(p)
    assert (d.n_trajectories, d.horizon) == (40, 5)
    # Trajectories are consistent: next state of step t is the state of step t+1.
    np.testing.assert_allclose(d.next_states[:, :-1], d.states[:, 1:])
    s, a = d.flat()
    assert s.shape == (200, 1) and a.shape == (200, 1)
    assert d.subset(10).n_trajectories == 10
    with pytest.raises(ParameterError):
        d.subset(0)
    with pytest.raises(ShapeError):
        Demonstrations(np.zeros((2, 3, 1)), np.zeros((2, 2, 1)), np.zeros((2, 3, 1)))
    with pytest.raises(EmptyDataError):
        Demonstrations(np.zeros((0, 3, 1)), np.zeros((0, 3, 1)), np.zeros((0, 3, 1)))
    with pytest.raises(ParameterError, match="lqg_irl_problem"):
        demonstrations_from_problem(object())
