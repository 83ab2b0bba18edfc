"""Tests of returns and policy evaluation: hand-computed values and properties."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from frugalrl.data.types import Trajectories, Transitions
from frugalrl.errors import ConfigError, NonFiniteError, ParameterError, ShapeError
from frugalrl.evaluation.returns import (
    discounted_returns,
    evaluate_policy,
    rewards_to_go,
    trajectory_returns,
    undiscounted_returns,
)

finite = st.floats(-100, 100, allow_nan=False)
reward_arrays = arrays(np.float64, st.tuples(st.integers(1, 4), st.integers(1, 8)), elements=finite)


def test_hand_computed_returns() -> None:
    r = np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 4.0]])
    np.testing.assert_allclose(discounted_returns(r, 0.5), [1 + 1 + 0.75, 1.0])
    np.testing.assert_allclose(discounted_returns(r, 0.0), [1.0, 0.0])
    np.testing.assert_allclose(undiscounted_returns(r), [6.0, 4.0])
    np.testing.assert_allclose(discounted_returns([1.0, 1.0], 0.9), [1.9])
    mask = np.array([[True, True, False], [True, False, False]])
    np.testing.assert_allclose(discounted_returns(r, 0.5, mask=mask), [2.0, 0.0])
    np.testing.assert_allclose(undiscounted_returns(r, mask=mask), [3.0, 0.0])
    np.testing.assert_allclose(rewards_to_go(r, 0.5), [[2.75, 3.5, 3.0], [1.0, 2.0, 4.0]])


@settings(max_examples=50, deadline=None)
@given(r=reward_arrays, gamma=st.floats(0.0, 1.0))
def test_rewards_to_go_properties(r: np.ndarray, gamma: float) -> None:
    g = rewards_to_go(r, gamma)
    np.testing.assert_allclose(g[:, 0], discounted_returns(r, gamma), rtol=1e-9, atol=1e-9)
    # Bellman recursion G_t = r_t + γ G_{t+1}
    np.testing.assert_allclose(g[:, :-1], r[:, :-1] + gamma * g[:, 1:], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(g[:, -1], r[:, -1])


@settings(max_examples=50, deadline=None)
@given(r=reward_arrays, gamma=st.floats(0.0, 1.0), c=finite)
def test_returns_are_linear(r: np.ndarray, gamma: float, c: float) -> None:
    both = discounted_returns(r + c, gamma)
    const = discounted_returns(np.full_like(r, c), gamma)
    np.testing.assert_allclose(both, discounted_returns(r, gamma) + const, rtol=1e-9, atol=1e-6)


def _episode(rews: list[float]) -> Transitions:
    n = len(rews)
    return Transitions(
        np.zeros((n, 1)),
        np.zeros((n, 1)),
        np.array(rews, dtype=float),
        np.zeros((n, 1)),
        np.zeros(n, bool),
        np.zeros(n, bool),
    )


def test_trajectory_returns_ragged() -> None:
    trajs = Trajectories((_episode([1.0, 2.0]), _episode([5.0]), _episode([3.0, 0.0, 1.0])))
    np.testing.assert_allclose(trajectory_returns(trajs, 0.5), [2.0, 5.0, 3.25])
    np.testing.assert_allclose(trajectory_returns(trajs), [3.0, 5.0, 4.0])
    assert trajectory_returns(Trajectories(())).shape == (0,)


@settings(max_examples=30, deadline=None)
@given(
    eps=st.lists(st.lists(finite, min_size=1, max_size=6), min_size=1, max_size=5),
    gamma=st.floats(0.0, 1.0),
)
def test_trajectory_returns_match_per_episode(eps: list[list[float]], gamma: float) -> None:
    trajs = Trajectories(tuple(_episode(e) for e in eps))
    expected = [discounted_returns(e, gamma)[0] if e else 0.0 for e in eps]
    np.testing.assert_allclose(trajectory_returns(trajs, gamma), expected, rtol=1e-9, atol=1e-9)


def test_return_bad_input() -> None:
    with pytest.raises(ParameterError, match="gamma"):
        discounted_returns([1.0], 1.5)
    with pytest.raises(NonFiniteError):
        discounted_returns([1.0, np.nan], 0.9)
    with pytest.raises(ShapeError, match="mask"):
        discounted_returns(np.ones((2, 3)), 0.9, mask=np.ones((2, 2), bool))
    with pytest.raises(ShapeError):
        discounted_returns(np.ones((2, 3, 1)), 0.9)


class UnitReward(gym.Env[np.ndarray, np.ndarray]):
    """Reward 1 per step; terminates after 5 steps; the observation is the reset seed's draw."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float64)
    action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float64)

    def reset(self, *, seed: int | None = None, options: Any = None) -> Any:
        super().reset(seed=seed)
        self.t = 0
        self.x = self.np_random.uniform(-1, 1, size=1)
        return self.x.copy(), {}

    def step(self, action: np.ndarray) -> Any:
        assert np.all(np.abs(action) <= 1.0)  # actions are clipped to the space
        self.t += 1
        return self.x.copy(), 1.0, self.t >= 5, False, {}


def test_evaluate_policy_hand_computed() -> None:
    stats = evaluate_policy(UnitReward(), lambda o: 10 * o, 3, seed=0, gamma=0.5, max_steps=20)
    np.testing.assert_allclose(stats.returns, 5.0)
    np.testing.assert_allclose(stats.discounted, (1 - 0.5**5) / (1 - 0.5))
    np.testing.assert_array_equal(stats.lengths, 5)
    assert stats.terminated.all()
    assert stats.mean_return == 5.0
    # cut by max_steps: not terminated
    short = evaluate_policy(UnitReward(), lambda o: o, 2, seed=0, max_steps=3)
    np.testing.assert_array_equal(short.lengths, 3)
    assert not short.terminated.any()


def test_evaluate_policy_with_reward_fn_and_predict_object() -> None:
    class Model:
        def predict(self, obs: np.ndarray, deterministic: bool = True) -> Any:
            return np.zeros(1), None

    stats = evaluate_policy(
        UnitReward(),
        Model(),
        2,
        seed=1,
        max_steps=10,
        reward_fn=lambda o, a, n: -np.ones(o.shape[0]) * 2,
    )
    np.testing.assert_allclose(stats.returns, -10.0)


def test_evaluate_policy_common_random_numbers_on_pendulum() -> None:
    env = gym.make("Pendulum-v1")
    zero = evaluate_policy(env, lambda o: np.zeros((1, 1)), 3, seed=5, gamma=0.9)
    again = evaluate_policy(env, lambda o: np.zeros((1, 1)), 3, seed=5, gamma=0.9)
    other = evaluate_policy(env, lambda o: np.zeros((1, 1)), 3, seed=6, gamma=0.9)
    np.testing.assert_array_equal(zero.returns, again.returns)
    assert not np.array_equal(zero.returns, other.returns)
    np.testing.assert_array_equal(zero.lengths, 200)  # the registered time limit
    assert np.all(zero.returns <= 0) and not zero.terminated.any()
    import json

    assert json.loads(json.dumps(zero.to_dict()))["lengths"] == [200, 200, 200]


def test_evaluate_policy_discrete_actions() -> None:
    stats = evaluate_policy(gym.make("CartPole-v1"), lambda o: np.array([[1]]), 2, seed=0)
    assert np.all(stats.lengths < 500) and stats.terminated.all()


def test_evaluate_policy_bad_input() -> None:
    with pytest.raises(ParameterError, match="n_episodes"):
        evaluate_policy(UnitReward(), lambda o: o, 0, seed=0, max_steps=3)
    with pytest.raises(ParameterError, match="max_steps"):
        evaluate_policy(UnitReward(), lambda o: o, 1, seed=0)
    with pytest.raises(ConfigError, match="callable"):
        evaluate_policy(UnitReward(), 3, 1, seed=0, max_steps=3)
    with pytest.raises(NonFiniteError, match="action"):
        evaluate_policy(UnitReward(), lambda o: o * np.nan, 1, seed=0, max_steps=3)
    with pytest.raises(NonFiniteError, match="reward"):
        evaluate_policy(
            UnitReward(),
            lambda o: o,
            1,
            seed=0,
            max_steps=3,
            reward_fn=lambda o, a, n: np.array([np.inf]),
        )
