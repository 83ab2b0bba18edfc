"""LSPI (thesis §2.2.2.1): continuous actions on LQG against Riccati, discrete against tabular
policy iteration."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.data.types import Transitions
from frugalrl.envs.lqg import (
    LQGSystem,
    QuadraticForm,
    affine_policy_q,
    lqg_reward,
    lqg_step,
    optimal_gain,
    optimal_policy,
)
from frugalrl.errors import (
    EmptyDataError,
    IllConditionedError,
    InfeasibleError,
    ParameterError,
    ShapeError,
)
from frugalrl.rl.lspi import (
    greedy_affine_policy,
    lspi_discrete,
    lspi_quadratic,
    quadratic_q_form,
    stacked_action_features,
    tabular_features,
)
from frugalrl.rl.tabular import (
    FiniteMDP,
    policy_evaluation,
    policy_iteration,
    q_from_v,
    random_finite_mdp,
    sample_transitions,
)

GAMMA = 0.9


def lqg_transitions(
    system: LQGSystem, n: int, rng: np.random.Generator, *, spread: float = 2.0
) -> Transitions:
    """Exploratory noise-free data: uniform states and actions around the goal."""
    ns, m = system.state_dim, system.action_dim
    x = system.goal + rng.uniform(-spread, spread, (n, ns))
    u = system.u_bar + rng.uniform(-spread, spread, (n, m))
    x_next = lqg_step(system, x, u, np.zeros((n, ns)))
    no = np.zeros(n, dtype=bool)
    return Transitions(x, u, lqg_reward(system, x, u), x_next, no, no)


def unstable_2d_system(rng: np.random.Generator) -> LQGSystem:
    A = rng.normal(size=(2, 2))
    A *= 1.2 / np.max(np.abs(np.linalg.eigvals(A)))  # √γ·ρ(A) > 1: zero gain is not admissible
    B = rng.normal(size=(2, 2))
    return LQGSystem(A, B, np.diag([1.0, 2.0]), 0.5 * np.eye(2), goal=[1.0, -0.5])


# ----------------------------------------------------------------------------- continuous


@pytest.mark.parametrize("full_basis", [False, True])
def test_scalar_lqg_converges_to_optimal_gain(rng: np.random.Generator, full_basis: bool) -> None:
    system = LQGSystem(1.0, 1.0, 1.0, 1.0)
    data = lqg_transitions(system, 100, rng)
    res = lspi_quadratic(data, GAMMA, linear=full_basis, constant=full_basis)
    K_opt = optimal_gain(system, GAMMA)
    assert K_opt[0, 0] == pytest.approx(0.588, abs=1e-3)  # thesis (3.58)
    np.testing.assert_allclose(res.gain, K_opt, atol=1e-4)
    np.testing.assert_allclose(res.offset, 0.0, atol=1e-4)
    assert res.converged
    assert res.iterations == res.weight_changes.shape[0] < 20
    # At convergence the weights are the exact Q-function of the optimal policy.
    exact = affine_policy_q(system, K_opt, GAMMA).feature_coefficients(
        linear=full_basis, constant=full_basis
    )
    np.testing.assert_allclose(res.weights, exact, atol=1e-6)
    x = np.linspace(-1, 1, 5)[:, None]
    np.testing.assert_allclose(res.policy(x), -x * K_opt[0, 0], atol=1e-4)


def test_2d_lqg_with_goal_converges_to_optimal_affine_policy(rng: np.random.Generator) -> None:
    system = unstable_2d_system(rng)
    K_opt, k_opt = optimal_policy(system, GAMMA)
    # Any LQR gain stabilizes the discounted system: a cheap admissible initial policy.
    K0 = optimal_gain(LQGSystem(system.A, system.B, np.eye(2), 100 * np.eye(2)), GAMMA)
    res = lspi_quadratic(lqg_transitions(system, 400, rng), GAMMA, initial_gain=K0)
    assert res.converged
    np.testing.assert_allclose(res.gain, K_opt, atol=1e-4)
    np.testing.assert_allclose(res.offset, k_opt, atol=1e-4)
    x = rng.normal(size=(6, 2))
    np.testing.assert_allclose(res.policy(x), k_opt - x @ K_opt.T, atol=1e-4)
    # The goal is held still by the greedy policy.
    np.testing.assert_allclose(res.policy(system.goal[None]), system.u_bar[None], atol=1e-4)
    q = res.q_form()
    assert isinstance(q, QuadraticForm)
    np.testing.assert_allclose(
        q(x, res.policy(x)),
        affine_policy_q(system, K_opt, GAMMA, k_opt)(x, res.policy(x)),
        rtol=1e-5,
    )


def test_non_admissible_initial_policy_is_reported(rng: np.random.Generator) -> None:
    system = unstable_2d_system(rng)
    with pytest.raises(InfeasibleError, match=r"iteration 1: .*not negative definite"):
        lspi_quadratic(lqg_transitions(system, 400, rng), GAMMA)


def test_greedy_policy_of_optimal_q_is_optimal(rng: np.random.Generator) -> None:
    """Policy improvement on Q* is a fixed point; on Q^π it is one Riccati/Hewer step."""
    system = unstable_2d_system(rng)
    K_opt, k_opt = optimal_policy(system, GAMMA)
    w = affine_policy_q(system, K_opt, GAMMA, k_opt).feature_coefficients()
    K, k = greedy_affine_policy(w, 2, 2)
    np.testing.assert_allclose(K, K_opt, atol=1e-9)
    np.testing.assert_allclose(k, k_opt, atol=1e-9)
    # Scalar ψ = [s², a², sa]: argmax_a (w0 s² + w1 a² + w2 s a) = -w2 s / (2 w1) = s / 4,
    # i.e. K = -1/4 in a = -K s.
    K1, k1 = greedy_affine_policy([-3.0, -2.0, 1.0], 1, 1, linear=False, constant=False)
    np.testing.assert_allclose(K1, [[-0.25]])
    np.testing.assert_allclose(k1, [0.0])
    with pytest.raises(InfeasibleError, match="largest eigenvalue 2"):
        greedy_affine_policy([-3.0, 2.0, 1.0], 1, 1, linear=False, constant=False)


@settings(max_examples=30, deadline=None)
@given(
    dim=st.integers(1, 5), linear=st.booleans(), constant=st.booleans(), seed=st.integers(0, 999)
)
def test_quadratic_q_form_inverts_feature_coefficients(
    dim: int, linear: bool, constant: bool, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    H = rng.normal(size=(dim + 1, dim + 1))
    H = H + H.T
    if not linear:
        H[:dim, dim] = H[dim, :dim] = 0.0
    if not constant:
        H[dim, dim] = 0.0
    w = QuadraticForm(H).feature_coefficients(linear=linear, constant=constant)
    np.testing.assert_allclose(
        quadratic_q_form(w, dim, linear=linear, constant=constant).H, QuadraticForm(H).H
    )


def test_action_bounds_clip_the_greedy_action(rng: np.random.Generator) -> None:
    system = LQGSystem(1.0, 1.0, 1.0, 1.0)
    data = lqg_transitions(system, 100, rng)
    free = lspi_quadratic(data, GAMMA, linear=False, constant=False)
    # Bounds that never bind on the data's successor states change nothing.
    loose = lspi_quadratic(
        data, GAMMA, linear=False, constant=False, action_low=-50, action_high=50
    )
    np.testing.assert_allclose(loose.gain, free.gain, atol=1e-12)
    tight = lspi_quadratic(data, GAMMA, action_low=-0.5, action_high=0.5)
    x = np.linspace(-5, 5, 11)[:, None]
    a = tight.policy(x)
    assert np.all(a >= -0.5) and np.all(a <= 0.5)
    np.testing.assert_allclose(a, np.clip(tight.offset - x @ tight.gain.T, -0.5, 0.5))
    with pytest.raises(ParameterError, match="action_low"):
        lspi_quadratic(data, GAMMA, action_low=1.0, action_high=0.0)


def test_max_iter_stops_without_convergence(rng: np.random.Generator) -> None:
    system = LQGSystem(1.0, 1.0, 1.0, 1.0)
    res = lspi_quadratic(lqg_transitions(system, 50, rng), GAMMA, max_iter=2)
    assert not res.converged
    assert res.iterations == 2
    assert res.weight_changes[0] > res.weight_changes[1] > 0


def test_quadratic_bad_input(rng: np.random.Generator) -> None:
    system = LQGSystem(1.0, 1.0, 1.0, 1.0)
    data = lqg_transitions(system, 20, rng)
    with pytest.raises(ParameterError, match="gamma"):
        lspi_quadratic(data, 1.0)
    with pytest.raises(ParameterError, match="tol"):
        lspi_quadratic(data, GAMMA, tol=0.0)
    with pytest.raises(ParameterError, match="max_iter"):
        lspi_quadratic(data, GAMMA, max_iter=0)
    with pytest.raises(ShapeError, match="initial_gain"):
        lspi_quadratic(data, GAMMA, initial_gain=np.zeros((2, 2)))
    with pytest.raises(ParameterError, match="linear=True"):
        lspi_quadratic(data, GAMMA, linear=False, initial_offset=[1.0])
    with pytest.raises(EmptyDataError):
        lspi_quadratic(data[np.zeros(0, dtype=int)], GAMMA)
    # Actions that never vary: the a² feature is constant, Â is singular.
    flat = Transitions(
        data.obs, np.ones((20, 1)), data.rews, data.next_obs, data.terminated, data.truncated
    )
    with pytest.raises(IllConditionedError, match="condition number"):
        lspi_quadratic(flat, GAMMA)
    res = lspi_quadratic(data, GAMMA)
    with pytest.raises(ShapeError, match="columns"):
        res.policy(np.zeros((3, 2)))
    with pytest.raises(ShapeError, match="weights"):
        quadratic_q_form(np.zeros(4), 2)


# ----------------------------------------------------------------------------- discrete


def empirical_mdp(data: Transitions, mdp: FiniteMDP) -> FiniteMDP:
    """Certainty-equivalent MDP of the data: transition counts, deterministic rewards."""
    S, A = mdp.n_states, mdp.n_actions
    s, a, t = (x[:, 0].astype(int) for x in (data.obs, data.acts, data.next_obs))
    counts = np.zeros((S, A, S))
    np.add.at(counts, (s, a, t), 1.0)
    return FiniteMDP(counts / counts.sum(axis=2, keepdims=True), mdp.R, mdp.gamma)


def test_tabular_lspi_is_policy_iteration_on_the_empirical_mdp(rng: np.random.Generator) -> None:
    mdp = random_finite_mdp(6, 3, rng, gamma=GAMMA)
    data = sample_transitions(mdp, 3000, rng)
    res = lspi_discrete(data, tabular_features(6, 3), 3, GAMMA)
    assert res.converged
    emp = empirical_mdp(data, mdp)
    policy, V, _ = policy_iteration(emp)
    states = np.arange(6)[:, None].astype(float)
    np.testing.assert_array_equal(res.policy(states), policy)
    # One-hot LSTDQ is exact evaluation of the empirical model: Q̂ = Q of the empirical MDP.
    np.testing.assert_allclose(res.q_values(states), q_from_v(emp, V), atol=1e-8)
    np.testing.assert_allclose(res.weights.reshape(6, 3), q_from_v(emp, V), atol=1e-8)


def test_tabular_lspi_with_enough_data_finds_the_optimal_policy(
    rng: np.random.Generator,
) -> None:
    mdp = random_finite_mdp(5, 2, rng, gamma=0.8)
    data = sample_transitions(mdp, 50_000, rng)
    res = lspi_discrete(data, tabular_features(5, 2), 2, 0.8)
    _, V, _ = policy_iteration(mdp)
    greedy = res.policy(np.arange(5)[:, None])
    # Same value as the optimal policy (ties aside, the same policy).
    np.testing.assert_allclose(policy_evaluation(mdp, greedy), V, atol=1e-6)
    np.testing.assert_allclose(res.q_values(np.arange(5)[:, None]).max(axis=1), V, rtol=0.05)


def test_terminal_transitions_do_not_bootstrap(rng: np.random.Generator) -> None:
    mdp = random_finite_mdp(4, 2, rng, gamma=GAMMA)
    data = sample_transitions(mdp, 400, rng)
    ended = Transitions(
        data.obs,
        data.acts,
        data.rews,
        data.next_obs,
        np.ones(len(data), dtype=bool),
        data.truncated,
    )
    res = lspi_discrete(ended, tabular_features(4, 2), 2, GAMMA)
    np.testing.assert_allclose(res.weights.reshape(4, 2), mdp.R, atol=1e-10)


def test_stacked_action_features_layout() -> None:
    feats = stacked_action_features(lambda o: np.hstack([o, o**2]), 3)
    obs = np.array([[1.0], [2.0]])
    out = feats(obs, np.array([2, 0]))
    np.testing.assert_array_equal(out, [[0, 0, 1, 0, 0, 1], [2, 0, 0, 4, 0, 0]])


def test_stacked_features_lspi_on_a_chain_walk() -> None:
    """Lagoudakis & Parr's 4-state chain walk (actions L/R succeed w.p. 0.9, reward 1 in the two
    middle states) with a polynomial basis [1, s, s²] per action, on exact-coverage data."""
    S, p = 4, 0.9
    P = np.zeros((S, 2, S))
    for s in range(S):
        left, right = max(s - 1, 0), min(s + 1, S - 1)
        P[s, 0, left] += p
        P[s, 0, right] += 1 - p
        P[s, 1, right] += p
        P[s, 1, left] += 1 - p
    R = np.repeat(np.array([0.0, 1.0, 1.0, 0.0])[:, None], 2, axis=1)
    mdp = FiniteMDP(P, R, GAMMA)
    data = sample_transitions(mdp, 20_000, np.random.default_rng(3))
    feats = stacked_action_features(lambda o: np.hstack([np.ones_like(o), o, o**2]), 2)
    res = lspi_discrete(data, feats, 2, GAMMA)
    optimal, _, _ = policy_iteration(mdp)
    np.testing.assert_array_equal(optimal, [1, 1, 0, 0])  # R R L L
    np.testing.assert_array_equal(res.policy(np.arange(S)[:, None].astype(float)), optimal)


def test_discrete_bad_input(rng: np.random.Generator) -> None:
    mdp = random_finite_mdp(3, 2, rng, gamma=GAMMA)
    data = sample_transitions(mdp, 100, rng)
    feats = tabular_features(3, 2)
    with pytest.raises(ShapeError, match=r"\[0, 1\)"):
        lspi_discrete(data, tabular_features(3, 1), 1, GAMMA)
    with pytest.raises(ShapeError, match="state indices"):
        lspi_discrete(data, tabular_features(2, 2), 2, GAMMA)
    with pytest.raises(ShapeError, match="initial_weights"):
        lspi_discrete(data, feats, 2, GAMMA, initial_weights=np.zeros(5))
    with pytest.raises(ParameterError, match="n_actions"):
        lspi_discrete(data, feats, 0, GAMMA)
    with pytest.raises(ParameterError, match="gamma"):
        lspi_discrete(data, feats, 2, -0.1)
    with pytest.raises(EmptyDataError):
        lspi_discrete(data[np.zeros(0, dtype=int)], feats, 2, GAMMA)
    # Action 1 never tried: its one-hot features are zero columns, Â is singular.
    only0 = data[data.acts[:, 0] == 0]
    with pytest.raises(IllConditionedError, match="condition number"):
        lspi_discrete(only0, feats, 2, GAMMA)
    assert lspi_discrete(only0, feats, 2, GAMMA, ridge=1e-6).weights.shape == (6,)
