"""The thesis systems: scalar and perturbed scalar LQG (§3.4.3.1), pitch control (§3.4.3.2)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from frugalrl.envs import (
    PERTURBED_A_SCALE,
    PITCH_A_D_PRINTED,
    PITCH_B_D_PRINTED,
    PITCH_Q,
    PITCH_SHIFTED_GOAL,
    affine_policy_q,
    cost_equivalent_goal,
    discretize_zoh,
    equilibrium_action,
    lqg_reward,
    make_perturbed_scalar_lqg_env,
    make_pitch_control_env,
    make_scalar_lqg_env,
    optimal_gain,
    optimal_policy,
    perturbed_scalar_lqg_system,
    pitch_continuous,
    pitch_control_system,
    scalar_lqg_system,
)
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError

# --- scalar -------------------------------------------------------------------------------------


def test_scalar_system() -> None:
    s = scalar_lqg_system()
    for M in (s.A, s.B, s.Q, s.R):
        np.testing.assert_array_equal(M, [[1.0]])
    np.testing.assert_array_equal(s.V, [[0.0]])
    assert s.goal.tolist() == [0.0] and s.u_bar.tolist() == [0.0]
    assert scalar_lqg_system(noise=0.05).V.tolist() == [[0.05]]


def test_perturbed_scalar_system_and_shifted_goal() -> None:
    p = perturbed_scalar_lqg_system(goal=0.4)
    assert PERTURBED_A_SCALE == 0.85
    assert p.A.tolist() == [[0.85]]
    # x̄ = 0.85 x̄ + ū  =>  ū = 0.15 x̄.
    assert p.u_bar[0] == pytest.approx(0.15 * 0.4)
    # The unperturbed system holds any goal with ū = 0.
    assert scalar_lqg_system(goal=0.4).u_bar[0] == pytest.approx(0.0)
    # The optimal policy of the shifted problem holds the goal: π(x̄) = ū.
    K, k = optimal_policy(p, 0.9)
    assert float(-K[0, 0] * 0.4 + k[0]) == pytest.approx(p.u_bar[0])


def test_scalar_env_factories() -> None:
    env = make_scalar_lqg_env(goal=0.2, horizon=7)
    assert env.horizon == 7 and env.system.goal.tolist() == [0.2]
    env_p = make_perturbed_scalar_lqg_env(noise=0.01)
    assert env_p.system.A.tolist() == [[0.85]] and env_p.system.V.tolist() == [[0.01]]


def test_scalar_bad_input() -> None:
    with pytest.raises(ParameterError, match=">= 0"):
        scalar_lqg_system(noise=-0.1)
    with pytest.raises(NonFiniteError, match="a_scale"):
        scalar_lqg_system(a_scale=float("nan"))
    with pytest.raises(ShapeError, match="goal"):
        scalar_lqg_system(goal=[0.1, 0.2])  # type: ignore[arg-type]


# --- pitch control ------------------------------------------------------------------------------


def test_pitch_discretization_reproduces_printed_matrices() -> None:
    A_c, B_c = pitch_continuous()
    A_d, B_d = discretize_zoh(A_c, B_c, 1.0)
    # (3.61) to the 4 printed decimals.
    np.testing.assert_array_equal(np.round(A_d, 4), PITCH_A_D_PRINTED)
    np.testing.assert_array_equal(np.round(B_d, 4), PITCH_B_D_PRINTED)
    assert np.max(np.abs(A_d - PITCH_A_D_PRINTED)) <= 5e-5
    assert np.max(np.abs(B_d - PITCH_B_D_PRINTED)) <= 5e-5
    system = pitch_control_system()
    np.testing.assert_array_equal(system.A, A_d)
    np.testing.assert_array_equal(system.B, B_d)
    np.testing.assert_array_equal(system.Q, np.diag([0.0, 0.0, 500.0]))
    np.testing.assert_array_equal(system.R, [[1.0]])


def test_damaged_printed_continuous_matrix_does_not_give_3_61() -> None:
    # The continuous A as it reads in the extracted (3.59): 1 in the wrong column, sign lost.
    damaged = np.array([[-2.02, 0.0, 1.0], [-6.9868, 2.9476, 0.0], [0.0, 1.0, 0.0]])
    A_d, _ = discretize_zoh(damaged, pitch_continuous()[1], 1.0)
    assert np.max(np.abs(A_d - PITCH_A_D_PRINTED)) > 1.0


def test_discretize_zoh_closed_form() -> None:
    A = np.array([[-0.5, 1.0], [0.0, -2.0]])
    B = np.array([[0.0], [1.0]])
    dt = 0.3
    A_d, B_d = discretize_zoh(A, B, dt)
    # Van Loan: expm([[A, B], [0, 0]] dt) = [[A_d, B_d], [0, I]].
    M = np.zeros((3, 3))
    M[:2, :2], M[:2, 2:] = A, B
    E = scipy.linalg.expm(M * dt)
    np.testing.assert_allclose(A_d, E[:2, :2], rtol=1e-12)
    np.testing.assert_allclose(B_d, E[:2, 2:], rtol=1e-12)
    a, b = discretize_zoh(-2.0, 3.0, 0.5)
    assert a[0, 0] == pytest.approx(np.exp(-1.0))
    assert b[0, 0] == pytest.approx((np.exp(-1.0) - 1) / -2.0 * 3.0)


def test_pitch_continuous_returns_copies() -> None:
    A_c, _ = pitch_continuous()
    A_c[0, 0] = 99.0
    assert pitch_continuous()[0][0, 0] == -2.02


def test_pitch_expert_stabilizes_and_acts_within_unit_bound() -> None:
    system = pitch_control_system()
    K = optimal_gain(system, 0.9)
    assert np.max(np.abs(np.linalg.eigvals(system.A - system.B @ K))) < 1.0
    corners = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T
    assert np.max(np.abs(corners @ K.T)) < 1.0


def test_printed_shifted_goal_is_not_an_equilibrium() -> None:
    with pytest.raises(ParameterError, match="equivalent_goal=True"):
        pitch_control_system(goal=PITCH_SHIFTED_GOAL)
    A_d, B_d = discretize_zoh(*pitch_continuous(), 1.0)
    with pytest.raises(ParameterError, match="not an equilibrium"):
        equilibrium_action(A_d, B_d, PITCH_SHIFTED_GOAL)


def test_cost_equivalent_shifted_goal() -> None:
    system = pitch_control_system(goal=PITCH_SHIFTED_GOAL, equivalent_goal=True)
    np.testing.assert_array_equal(system.goal, [0.0, 0.0, 0.5236])
    assert system.u_bar[0] == pytest.approx(0.0, abs=1e-12)
    # Same reward as the printed goal: -(x - s̄)ᵀQ(x - s̄) - uᵀRu for every x, u.
    rng = np.random.default_rng(0)
    x = rng.normal(size=(100, 3))
    u = rng.normal(size=(100, 1))
    dx = x - np.array(PITCH_SHIFTED_GOAL)
    printed = -np.einsum("ni,ij,nj->n", dx, PITCH_Q, dx) - u[:, 0] ** 2
    np.testing.assert_allclose(lqg_reward(system, x, u), printed, rtol=1e-12)
    # The expert of the shifted problem holds θ at π/6 (its Q-function is what §3.4.3.2 uses).
    K, k = optimal_policy(system, 0.9)
    x_bar = system.goal
    np.testing.assert_allclose(system.A @ x_bar + system.B @ (-K @ x_bar + k), x_bar, atol=1e-12)
    assert affine_policy_q(system, K, 0.9, k).dim == 4


def test_cost_equivalent_goal_errors_and_identity() -> None:
    A = 0.5 * np.eye(2)
    B = np.array([[1.0], [0.0]])
    with pytest.raises(ParameterError, match="no equilibrium"):
        cost_equivalent_goal(A, B, np.eye(2), [0.0, 1.0])
    # An equilibrium is returned unchanged.
    np.testing.assert_allclose(cost_equivalent_goal(A, B, np.eye(2), [1.0, 0.0]), [1.0, 0.0])
    with pytest.raises(ShapeError, match="goal must have shape"):
        cost_equivalent_goal(A, B, np.eye(2), [1.0, 0.0, 0.0])


def test_pitch_env_and_other_periods() -> None:
    env = make_pitch_control_env(noise=0.01, horizon=5)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3,) and env.action_space.shape == (1,)
    np.testing.assert_array_equal(env.system.V, 0.01 * np.eye(3))
    fast = pitch_control_system(dt=0.1)
    np.testing.assert_allclose(fast.A, scipy.linalg.expm(pitch_continuous()[0] * 0.1), rtol=1e-12)


def test_discretize_bad_input() -> None:
    with pytest.raises(ParameterError, match="dt must be > 0"):
        discretize_zoh(np.eye(2), np.ones((2, 1)), 0.0)
    with pytest.raises(ShapeError, match="A must be square"):
        discretize_zoh(np.ones((2, 3)), np.ones((2, 1)), 1.0)
    with pytest.raises(ShapeError, match="B must have shape"):
        discretize_zoh(np.eye(2), np.ones((3, 1)), 1.0)
