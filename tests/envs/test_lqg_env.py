"""The Gymnasium LQG environment: same dynamics as the vectorized simulator, seeding, bounds."""

from __future__ import annotations

import copy
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.envs import (
    BatchedLQG,
    LQGEnv,
    LQGSystem,
    lqg_reward,
    lqg_step,
    noise_covariance,
    optimal_gain,
    scalar_lqg_system,
)
from frugalrl.errors import ConfigError, NonFiniteError, ParameterError, ShapeError


def _rollout(env: LQGEnv, seed: int, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(seed=seed)
    states, rewards = [obs], []
    for a in actions:
        obs, r, *_ = env.step(a)
        states.append(obs)
        rewards.append(r)
    return np.array(states), np.array(rewards)


@pytest.fixture
def noisy_env(make_system: Callable[..., LQGSystem]) -> LQGEnv:
    system = make_system(np.random.default_rng(0), 3, 2, noise=0.1, goal=True)
    return LQGEnv(system=system, horizon=30, dtype=np.float64)


def test_same_seed_same_trajectory_different_seed_differs(
    make_system: Callable[..., LQGSystem],
) -> None:
    system = make_system(np.random.default_rng(0), 3, 2, noise=0.1)
    actions = np.random.default_rng(1).normal(size=(20, 2))
    env1, env2 = LQGEnv(system=system), LQGEnv(system=system)
    s1, r1 = _rollout(env1, 42, actions)
    s2, r2 = _rollout(env2, 42, actions)
    np.testing.assert_array_equal(s1, s2)
    np.testing.assert_array_equal(r1, r2)
    s3, _ = _rollout(env2, 43, actions)
    assert not np.allclose(s1, s3)
    # The noise differs too, not only the initial state.
    s4, _ = _rollout(env2, 43, actions)
    env2.reset(seed=44, options={"state": s3[0]})
    s5 = np.array([s3[0]] + [env2.step(a)[0] for a in actions])
    np.testing.assert_array_equal(s3, s4)
    assert not np.allclose(s3[1:], s5[1:])


def test_env_matches_batched_simulator_step_by_step(noisy_env: LQGEnv) -> None:
    # Gymnasium seeds np_random as default_rng(seed): the env and BatchedLQG draw the same
    # initial state and the same noise, so the trajectories are identical, not just close.
    system = noisy_env.system
    sim = BatchedLQG(system)
    rng = np.random.default_rng(2024)
    obs, _ = noisy_env.reset(seed=2024)
    x = sim.reset(1, rng)
    np.testing.assert_array_equal(obs, x[0])
    K = optimal_gain(system, 0.9)
    for _ in range(25):
        u = -x @ K.T + 0.1
        obs, r, terminated, truncated, _ = noisy_env.step(u[0])
        x, r_sim = sim.step(x, u, rng)
        np.testing.assert_array_equal(obs, x[0])
        assert r == r_sim[0]
        assert terminated is False and truncated is False


def test_env_step_equals_lqg_step_for_the_same_noise(noisy_env: LQGEnv) -> None:
    x, _ = noisy_env.reset(seed=5)
    u = np.array([0.3, -0.7])
    rng_copy = copy.deepcopy(noisy_env.np_random)
    noise = noisy_env.simulator.sample_noise(1, rng_copy)
    obs, r, *_ = noisy_env.step(u)
    system = noisy_env.system
    np.testing.assert_array_equal(obs, lqg_step(system, x[None], u[None], noise)[0])
    assert r == lqg_reward(system, x[None], u[None])[0]
    assert np.any(noise != 0.0)


@settings(max_examples=25, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    action=st.lists(st.floats(-5, 5, allow_nan=False), min_size=2, max_size=2),
)
def test_env_step_equals_lqg_step_property(seed: int, action: list[float]) -> None:
    system = LQGSystem(
        [[0.9, 0.2], [0.0, 1.1]], [[1.0, 0.0], [0.5, 1.0]], np.eye(2), np.eye(2), 0.05 * np.eye(2)
    )
    env = LQGEnv(system=system, dtype=np.float64)
    x, _ = env.reset(seed=seed)
    u = np.array(action)
    noise = env.simulator.sample_noise(1, copy.deepcopy(env.np_random))
    obs, r, *_ = env.step(u)
    np.testing.assert_array_equal(obs, lqg_step(system, x[None], u[None], noise)[0])
    assert r == lqg_reward(system, x[None], u[None])[0]


def test_noise_has_the_declared_covariance() -> None:
    V = np.array([[0.2, 0.05], [0.05, 0.1]])
    system = LQGSystem(0.5 * np.eye(2), np.eye(2), np.eye(2), np.eye(2), V)
    env = LQGEnv(system=system, horizon=10_000)
    x, _ = env.reset(seed=0)
    n = 3000
    residuals = np.empty((n, 2))
    for i in range(n):
        x_next, *_ = env.step(np.zeros(2))
        residuals[i] = x_next - system.A @ x
        x = x_next
    cov = np.cov(residuals.T)
    # Standard error of a sample covariance entry: sqrt((V_ii V_jj + V_ij²) / n); 5 SE band.
    se = np.sqrt((np.outer(np.diag(V), np.diag(V)) + V**2) / n)
    assert np.all(np.abs(cov - V) < 5 * se)
    assert np.all(np.abs(residuals.mean(axis=0)) < 5 * np.sqrt(np.diag(V) / n))


def test_spaces_dtype_and_truncation() -> None:
    env = LQGEnv(system=scalar_lqg_system(), horizon=3, dtype=np.float64)
    assert env.observation_space.dtype == np.float64
    assert env.action_space.dtype == np.float64
    assert np.all(np.isinf(env.observation_space.high))
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float64 and obs.shape == (1,) and info == {}
    flags = [env.step(np.zeros(1))[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]
    env.reset(seed=0)
    assert env.step(np.zeros(1))[3] is False  # a reset restarts the step count


def test_returned_observations_are_copies() -> None:
    env = LQGEnv(system=scalar_lqg_system())
    obs, _ = env.reset(seed=0)
    obs[:] = 123.0
    assert env.state is not None and env.state[0] != 123.0
    obs2, *_ = env.step(np.zeros(1))
    obs2[:] = 7.0
    assert env.state is not None and env.state[0] != 7.0


def test_action_clipping_and_reward_on_applied_action() -> None:
    env = LQGEnv(system=scalar_lqg_system(), action_bound=0.5)
    env.reset(seed=0, options={"state": [0.2]})
    obs, r, *_ = env.step(np.array([3.0]))
    assert obs[0] == pytest.approx(0.2 + 0.5)
    assert r == pytest.approx(-(0.2**2) - 0.5**2)
    assert env.action_space.low[0] == -0.5 and env.action_space.high[0] == 0.5


def test_state_clipping_keeps_observations_in_the_space() -> None:
    env = LQGEnv(system=scalar_lqg_system(a_scale=2.0), state_bound=5.0, horizon=20)
    env.reset(seed=0, options={"state": [1.0]})
    for _ in range(10):
        obs, *_ = env.step(np.zeros(1))
        assert obs in env.observation_space
    assert obs[0] == 5.0


def test_matrices_as_keywords_and_scalar_noise() -> None:
    env = LQGEnv(A=np.eye(2), B=[[1.0], [0.0]], Q=np.eye(2), R=1.0, V=0.01, goal=[0.0, 0.3])
    assert env.system.state_dim == 2 and env.system.action_dim == 1
    np.testing.assert_array_equal(env.system.V, 0.01 * np.eye(2))
    default = LQGEnv()
    np.testing.assert_array_equal(default.system.A, [[1.0]])
    np.testing.assert_array_equal(default.system.V, [[0.0]])


def test_render_ansi() -> None:
    env = LQGEnv(system=scalar_lqg_system(), render_mode="ansi")
    env.reset(seed=0, options={"state": [0.5]})
    assert env.render() == "t=0 x=[0.5000]"
    env.step(np.array([-0.25]))
    assert env.render() == "t=1 x=[0.2500] u=[-0.2500] r=-0.3125"
    assert LQGEnv().render() is None


# --- bad input ----------------------------------------------------------------------------------


def test_step_before_reset() -> None:
    with pytest.raises(ParameterError, match="reset"):
        LQGEnv().step(np.zeros(1))


def test_bad_actions() -> None:
    env = LQGEnv(system=scalar_lqg_system())
    env.reset(seed=0)
    with pytest.raises(ShapeError, match="action must have 1"):
        env.step(np.zeros(2))
    with pytest.raises(NonFiniteError, match="action"):
        env.step(np.array([np.nan]))


def test_diverging_unbounded_state_raises() -> None:
    env = LQGEnv(system=scalar_lqg_system(a_scale=1e100), horizon=100)
    env.reset(seed=0, options={"state": [1.0]})
    with pytest.raises(NonFiniteError, match="diverged"):
        for _ in range(10):
            env.step(np.zeros(1))


@pytest.mark.parametrize("horizon", [0, -3, 2.5, True])
def test_bad_horizon(horizon: object) -> None:
    with pytest.raises(ParameterError, match="horizon"):
        LQGEnv(horizon=horizon)  # type: ignore[arg-type]


def test_bad_construction() -> None:
    with pytest.raises(ParameterError, match="inside"):
        LQGEnv(state_bound=0.5)
    with pytest.raises(ParameterError, match="state_bound must be > 0"):
        LQGEnv(state_bound=-1.0)
    with pytest.raises(ParameterError, match="action_bound must be > 0"):
        LQGEnv(action_bound=0.0)
    with pytest.raises(ParameterError, match="render_mode"):
        LQGEnv(render_mode="human")
    with pytest.raises(ConfigError, match="not both"):
        LQGEnv(system=scalar_lqg_system(), A=1.0)
    with pytest.raises(ConfigError, match="LQGSystem"):
        LQGEnv(system="scalar")  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match="init_low"):
        LQGEnv(A=np.eye(2), B=np.ones((2, 1)), Q=np.eye(2), init_low=[-1.0, -1.0, -1.0])
    with pytest.raises(NonFiniteError, match="init_high"):
        LQGEnv(init_high=np.inf)
    with pytest.raises(ParameterError, match="init_high must be >= init_low"):
        LQGEnv(init_low=1.0, init_high=0.0)


def test_bad_reset_options() -> None:
    env = LQGEnv(state_bound=2.0)
    with pytest.raises(ConfigError, match="unknown reset option"):
        env.reset(options={"x0": [0.0]})
    with pytest.raises(ShapeError, match="initial state must have shape"):
        env.reset(options={"state": [0.0, 1.0]})
    with pytest.raises(ParameterError, match="outside state_bound"):
        env.reset(options={"state": [3.0]})


def test_noise_covariance_helper() -> None:
    np.testing.assert_array_equal(noise_covariance(0.5, 2), 0.5 * np.eye(2))
    with pytest.raises(ParameterError, match=">= 0"):
        noise_covariance(-1.0, 2)
    with pytest.raises(ShapeError, match=r"\(2, 2\)"):
        noise_covariance(np.eye(3), 2)
