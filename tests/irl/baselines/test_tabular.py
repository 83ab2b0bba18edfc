"""Tabular baselines on a gridworld: Ng-Russell LP, MaxEnt IRL, apprenticeship learning."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.errors import ParameterError, ShapeError
from frugalrl.irl.baselines import (
    apprenticeship_learning,
    gridworld_mdp,
    maxent_irl_tabular,
    maxent_policy,
    maxent_visitation,
    ng_russell_lp,
    sample_tabular_trajectories,
)
from frugalrl.rl.tabular import FiniteMDP, policy_evaluation, q_from_v, value_iteration


def _optimal(mdp: FiniteMDP) -> np.ndarray:
    return np.asarray(value_iteration(mdp).policy)


def test_gridworld_is_stochastic_and_goal_reachable() -> None:
    mdp = gridworld_mdp(4)
    np.testing.assert_allclose(mdp.P.sum(axis=2), 1.0)
    assert mdp.R[-1, 0] == 1.0 and mdp.R[:-1].sum() == 0
    with pytest.raises(ParameterError):
        gridworld_mdp(1)
    with pytest.raises(ShapeError):
        gridworld_mdp(3, state_reward=np.zeros(4))


def test_ng_russell_reward_makes_the_expert_optimal() -> None:
    mdp = gridworld_mdp(4, gamma=0.9, slip=0.2)
    pi = _optimal(mdp)
    res = ng_russell_lp(mdp, pi, l1=0.1, r_max=1.0)
    # Under the recovered reward the expert's actions are optimal (Theorem 3) ...
    learned = FiniteMDP(mdp.P, np.repeat(res.reward[:, None], mdp.n_actions, axis=1), mdp.gamma)
    Q = q_from_v(learned, value_iteration(learned).V)
    assert np.all(Q[np.arange(mdp.n_states), pi] >= Q.max(axis=1) - 1e-8)
    # ... and the reward peaks at the goal.
    assert int(np.argmax(res.reward)) == mdp.n_states - 1
    assert np.all(res.margins >= -1e-9)


def test_ng_russell_bad_input() -> None:
    mdp = gridworld_mdp(3)
    with pytest.raises(ShapeError):
        ng_russell_lp(mdp, np.zeros(4, dtype=int))
    with pytest.raises(ParameterError):
        ng_russell_lp(mdp, np.full(9, 7))
    with pytest.raises(ParameterError):
        ng_russell_lp(mdp, np.zeros(9, dtype=int), r_max=0.0)


def _features(S: int, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(-1, 1, size=(S, 3))


def test_maxent_recovers_theta_from_exact_counts() -> None:
    rng = np.random.default_rng(0)
    mdp = gridworld_mdp(4, gamma=1.0 - 1e-9, slip=0.1)
    f = _features(mdp.n_states, rng)
    theta = np.array([1.0, -0.5, 0.8])
    d0 = np.full(mdp.n_states, 1.0 / mdp.n_states)
    T = 8
    pol = maxent_policy(mdp, np.repeat((f @ theta)[:, None], mdp.n_actions, axis=1), T)
    counts = np.einsum("tsa,sk->k", maxent_visitation(mdp, pol, d0), f)
    res = maxent_irl_tabular(mdp, f, counts, d0, T)
    assert res.converged
    np.testing.assert_allclose(res.weights, theta, atol=1e-3)


def test_maxent_from_sampled_demonstrations_is_close_and_deterministic() -> None:
    rng = np.random.default_rng(1)
    mdp = gridworld_mdp(4, gamma=1.0 - 1e-9, slip=0.1)
    f = _features(mdp.n_states, rng)
    theta = np.array([1.0, -0.5, 0.8])
    d0 = np.full(mdp.n_states, 1.0 / mdp.n_states)
    T = 8
    pol = maxent_policy(mdp, np.repeat((f @ theta)[:, None], mdp.n_actions, axis=1), T)

    def fit(seed: int) -> np.ndarray:
        s, _a = sample_tabular_trajectories(mdp, pol, d0, T, 3000, np.random.default_rng(seed))
        counts = f[s].sum(axis=1).mean(axis=0)
        d_emp = np.bincount(s[:, 0], minlength=mdp.n_states) / s.shape[0]
        return maxent_irl_tabular(mdp, f, counts, d_emp, T).weights

    w = fit(5)
    np.testing.assert_allclose(w, theta, atol=0.15)
    np.testing.assert_array_equal(w, fit(5))


def test_maxent_bad_input() -> None:
    mdp = gridworld_mdp(3)
    d0 = np.full(9, 1 / 9)
    with pytest.raises(ShapeError):
        maxent_irl_tabular(mdp, np.zeros((4, 2)), np.zeros(2), d0, 3)
    with pytest.raises(ShapeError):
        maxent_irl_tabular(mdp, np.zeros((9, 2)), np.zeros(3), d0, 3)
    with pytest.raises(ParameterError):
        maxent_irl_tabular(mdp, np.zeros((9, 2)), np.zeros(2), np.ones(9), 3)


def _occupancy_features(
    mdp: FiniteMDP, f: np.ndarray, pi: np.ndarray, d0: np.ndarray
) -> np.ndarray:
    """Exact μ(π) = Σ_t γ^t E f(s_t) of a deterministic policy."""
    S = mdp.n_states
    P_pi = mdp.P[np.arange(S), pi]
    occ = np.linalg.solve(np.eye(S) - mdp.gamma * P_pi.T, d0)
    return np.asarray(occ @ f)


@pytest.mark.parametrize("method", ["projection", "max_margin"])
def test_apprenticeship_matches_expert_feature_expectations(method: str) -> None:
    mdp = gridworld_mdp(5, gamma=0.9, slip=0.1)
    S = mdp.n_states
    rc = np.stack(np.divmod(np.arange(S), 5), axis=1)
    # Features: closeness to three landmarks; the expert is optimal for w* ≥ 0.
    marks = np.array([[4, 4], [0, 4], [2, 2]])
    f = np.exp(-np.sum((rc[:, None, :] - marks[None]) ** 2, axis=2) / 2.0)
    w_star = np.array([0.8, 0.2, 0.0])
    d0 = np.full(S, 1.0 / S)

    def oracle(w: np.ndarray) -> np.ndarray:
        m = FiniteMDP(mdp.P, np.repeat((f @ w)[:, None], 5, axis=1), mdp.gamma)
        return _optimal(m)

    expert = oracle(w_star)
    mu_e = _occupancy_features(mdp, f, expert, d0)
    res = apprenticeship_learning(
        mu_e,
        oracle,
        lambda pi: _occupancy_features(mdp, f, pi, d0),
        np.zeros(S, dtype=np.int64),
        method=method,  # type: ignore[arg-type]
        epsilon=1e-6,
        max_iter=40,
    )
    # Abbeel & Ng's guarantee: under w*, the closest policy is nearly as good as the expert.
    v_e = float(
        d0
        @ policy_evaluation(
            FiniteMDP(mdp.P, np.repeat((f @ w_star)[:, None], 5, axis=1), mdp.gamma), expert
        )
    )
    best = res.policies[res.best]
    v_b = float(
        d0
        @ policy_evaluation(
            FiniteMDP(mdp.P, np.repeat((f @ w_star)[:, None], 5, axis=1), mdp.gamma), best
        )
    )
    assert v_b >= v_e - 0.02 * abs(v_e)
    assert res.margins[-1] < res.margins[0]
    assert res.method == method


def test_apprenticeship_bad_input() -> None:
    with pytest.raises(ParameterError):
        apprenticeship_learning(np.ones(2), lambda w: 0, lambda p: np.ones(2), 0, epsilon=0.0)
    with pytest.raises(ShapeError):
        apprenticeship_learning(np.ones(2), lambda w: 0, lambda p: np.ones(3), 0)
    with pytest.raises(ParameterError):
        apprenticeship_learning(np.ones(2), lambda w: 0, lambda p: np.ones(2), 0, method="x")  # type: ignore[arg-type]
