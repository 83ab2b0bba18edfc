"""Exact policy and value iteration on finite MDPs (thesis §2.2.1, Algorithms 1-2)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.errors import EmptyDataError, NonFiniteError, ParameterError, ShapeError
from frugalrl.rl.tabular import (
    FiniteMDP,
    bellman_residual,
    greedy_policy,
    policy_evaluation,
    policy_iteration,
    q_from_v,
    random_finite_mdp,
    sample_transitions,
    value_iteration,
)


def two_state_mdp(gamma: float = 0.9) -> FiniteMDP:
    """State 0: 'stay' (reward 1) or 'move' to state 1 (reward 0). State 1 is absorbing with
    reward 2 under both actions. With γ = 0.9: V(1) = 2 / 0.1 = 20 and
    V(0) = max(1 / 0.1, 0.9 · 20) = 18, reached by moving."""
    P = np.zeros((2, 2, 2))
    P[0, 0, 0] = 1.0
    P[0, 1, 1] = 1.0
    P[1, :, 1] = 1.0
    R = np.array([[1.0, 0.0], [2.0, 2.0]])
    return FiniteMDP(P, R, gamma)


def test_two_state_mdp_by_hand() -> None:
    mdp = two_state_mdp()
    policy, V, iterations = policy_iteration(mdp)
    np.testing.assert_allclose(V, [18.0, 20.0], atol=1e-12)
    assert policy[0] == 1
    # State 1 has two optimal actions; policy iteration keeps its initial action instead of
    # cycling between the ties.
    assert policy[1] == 0
    assert iterations == 2
    kept = policy_iteration(mdp, initial_policy=[1, 1])
    np.testing.assert_array_equal(kept.policy, [1, 1])  # already optimal: no switch to a tie
    assert kept.iterations == 1
    vi = value_iteration(mdp, 1e-10)
    np.testing.assert_allclose(vi.V, [18.0, 20.0], atol=1e-8)
    assert vi.policy[0] == 1
    # Evaluations by hand: 'stay' forever is worth 1/(1-γ) = 10.
    np.testing.assert_allclose(policy_evaluation(mdp, [0, 0]), [10.0, 20.0])
    # Uniform policy: V0 = 0.5 (1 + 0.9 V0) + 0.5 · 0.9 · 20  →  V0 = 9.5 / 0.55.
    np.testing.assert_allclose(policy_evaluation(mdp, np.full((2, 2), 0.5)), [9.5 / 0.55, 20.0])
    np.testing.assert_allclose(q_from_v(mdp, V), [[1 + 0.9 * 18, 18.0], [20.0, 20.0]])


@settings(max_examples=40, deadline=None)
@given(
    n_states=st.integers(1, 8),
    n_actions=st.integers(1, 4),
    gamma=st.floats(0.0, 0.95),
    seed=st.integers(0, 2**31 - 1),
)
def test_policy_and_value_iteration_agree(
    n_states: int, n_actions: int, gamma: float, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    mdp = random_finite_mdp(n_states, n_actions, rng, gamma=gamma, concentration=0.5)
    tol = 1e-9
    _, V, _ = policy_iteration(mdp)
    vi_pi, vi_V, _ = value_iteration(mdp, tol)
    scale = max(1.0, float(np.max(np.abs(V))))
    # Policy iteration's values are a fixed point of the optimality operator.
    assert bellman_residual(mdp, V) < 1e-10 * scale
    assert bellman_residual(mdp, vi_V) <= gamma * tol + 1e-12 * scale
    np.testing.assert_allclose(vi_V, V, atol=gamma * tol / (1 - gamma) + 1e-10 * scale)
    # The two greedy policies may differ only among (near-)tied actions: same exact value.
    np.testing.assert_allclose(policy_evaluation(mdp, vi_pi), V, atol=1e-6 * scale)
    # Optimality: no deterministic policy does better anywhere.
    for _ in range(5):
        other = rng.integers(0, n_actions, size=n_states)
        assert np.all(policy_evaluation(mdp, other) <= V + 1e-9 * scale)


def test_policy_evaluation_is_the_bellman_fixed_point(rng: np.random.Generator) -> None:
    mdp = random_finite_mdp(5, 3, rng, gamma=0.8)
    policy = rng.integers(0, 3, size=5)
    V = policy_evaluation(mdp, policy)
    Q = q_from_v(mdp, V)
    np.testing.assert_allclose(Q[np.arange(5), policy], V, atol=1e-12)
    # A one-hot stochastic policy is the same deterministic policy.
    np.testing.assert_allclose(policy_evaluation(mdp, np.eye(3)[policy]), V, atol=1e-12)


def test_greedy_policy_breaks_ties_low() -> None:
    np.testing.assert_array_equal(greedy_policy([[1.0, 1.0], [0.0, 2.0]]), [0, 1])


def test_value_iteration_counts_contraction_steps() -> None:
    # One state, one action, reward 1: V_k = (1 - γ^k) / (1 - γ); the change at step k is γ^(k-1).
    mdp = FiniteMDP(np.ones((1, 1, 1)), np.ones((1, 1)), 0.5)
    _, V, iterations = value_iteration(mdp, 1e-3)
    assert iterations == 11  # first k with 0.5^(k-1) <= 1e-3
    np.testing.assert_allclose(V, [(1 - 0.5**11) / 0.5])


def test_sample_transitions(rng: np.random.Generator) -> None:
    mdp = random_finite_mdp(3, 2, rng, gamma=0.9)
    same = random_finite_mdp(3, 2, np.random.default_rng(12345), gamma=0.9)
    np.testing.assert_array_equal(mdp.P, same.P)
    np.testing.assert_array_equal(mdp.R, same.R)
    a = sample_transitions(mdp, 200, np.random.default_rng(7))
    b = sample_transitions(mdp, 200, np.random.default_rng(7))
    np.testing.assert_array_equal(a.obs, b.obs)
    np.testing.assert_array_equal(a.next_obs, b.next_obs)
    s, act = a.obs[:, 0].astype(int), a.acts[:, 0].astype(int)
    np.testing.assert_array_equal(a.rews, mdp.R[s, act])
    # Successor frequencies match P(·|s=0, a=1).
    big = sample_transitions(mdp, 60_000, rng)
    sel = (big.obs[:, 0] == 0) & (big.acts[:, 0] == 1)
    freq = np.bincount(big.next_obs[sel, 0].astype(int), minlength=3) / sel.sum()
    np.testing.assert_allclose(freq, mdp.P[0, 1], atol=0.03)
    # A deterministic behaviour policy fixes the action of each state.
    pol = sample_transitions(mdp, 100, rng, policy=[1, 0, 1])
    np.testing.assert_array_equal(pol.acts[:, 0], np.array([1, 0, 1])[pol.obs[:, 0].astype(int)])


def test_mdp_arrays_are_read_only() -> None:
    mdp = two_state_mdp()
    with pytest.raises(ValueError):
        mdp.P[0, 0, 0] = 0.5


# ----------------------------------------------------------------------------- bad input


def test_rows_must_sum_to_one() -> None:
    P = two_state_mdp().P.copy()
    P[1, 0, 1] = 0.9
    with pytest.raises(ParameterError, match=r"P\[1, 0, :\] sums to 0.9"):
        FiniteMDP(P, np.zeros((2, 2)), 0.9)


def test_negative_probabilities() -> None:
    P = two_state_mdp().P.copy()
    P[0, 0] = [1.5, -0.5]
    with pytest.raises(ParameterError, match=">= 0"):
        FiniteMDP(P, np.zeros((2, 2)), 0.9)


def test_bad_shapes_and_values() -> None:
    P = two_state_mdp().P
    with pytest.raises(ShapeError, match="R must have shape"):
        FiniteMDP(P, np.zeros((2, 3)), 0.9)
    with pytest.raises(ShapeError, match=r"\(S, A, S\)"):
        FiniteMDP(np.full((2, 2, 3), 1 / 3), np.zeros((2, 2)), 0.9)
    with pytest.raises(ShapeError, match="dimension"):
        FiniteMDP(P[0], np.zeros((2, 2)), 0.9)
    with pytest.raises(EmptyDataError):
        FiniteMDP(np.zeros((0, 1, 0)), np.zeros((0, 1)), 0.9)
    with pytest.raises(NonFiniteError, match="R"):
        FiniteMDP(P, np.array([[0.0, np.nan], [0.0, 0.0]]), 0.9)
    with pytest.raises(ParameterError, match="gamma"):
        FiniteMDP(P, np.zeros((2, 2)), 1.0)


def test_bad_policies_and_parameters() -> None:
    mdp = two_state_mdp()
    with pytest.raises(ShapeError, match=r"\[0, 2\)"):
        policy_evaluation(mdp, [0, 2])
    with pytest.raises(ShapeError, match="integer"):
        policy_evaluation(mdp, [0.5, 1.0])
    with pytest.raises(ShapeError, match="shape"):
        policy_evaluation(mdp, [0, 1, 0])
    with pytest.raises(ParameterError, match="distribution"):
        policy_evaluation(mdp, np.full((2, 2), 0.7))
    with pytest.raises(ShapeError, match="V must"):
        q_from_v(mdp, np.zeros(3))
    with pytest.raises(ParameterError, match="tol"):
        value_iteration(mdp, 0.0)
    with pytest.raises(ParameterError, match="raise tol or max_iter"):
        value_iteration(mdp, 1e-10, max_iter=3)
    with pytest.raises(ParameterError, match="max_iter"):
        policy_iteration(mdp, max_iter=0)
