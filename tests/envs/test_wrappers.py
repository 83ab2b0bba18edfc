"""RewardFunctionWrapper: replaced reward, original kept in info, batched call convention."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from frugalrl.envs import (
    LQGEnv,
    RewardFunctionWrapper,
    affine_policy_q,
    lqg_reward,
    scalar_lqg_system,
)
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError


def test_reward_replaced_and_original_kept() -> None:
    system = scalar_lqg_system(noise=0.01)
    q = affine_policy_q(system, 0.588, 0.9)
    calls: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def reward_fn(obs: np.ndarray, act: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        calls.append((obs.copy(), act.copy(), next_obs.copy()))
        return q(obs, act)

    env = RewardFunctionWrapper(LQGEnv(system=system), reward_fn)
    obs, _ = env.reset(seed=0)
    for _ in range(5):
        action = np.array([0.3])
        next_obs, r, _, _, info = env.step(action)
        o, a, n = calls[-1]
        assert o.shape == (1, 1) and a.shape == (1, 1) and n.shape == (1, 1)
        np.testing.assert_array_equal(o[0], obs)
        np.testing.assert_array_equal(n[0], next_obs)
        assert r == pytest.approx(float(q(obs[None], action[None])[0]))
        assert info["original_reward"] == pytest.approx(lqg_reward(system, obs, action)[0])
        assert isinstance(r, float)
        obs = next_obs


def test_wraps_gymnasium_mountain_car_like_3_66() -> None:
    # (3.66)-style reward -(a - π̃(s))² on Gymnasium's env, unchanged underneath.
    def imitation_reward(obs: np.ndarray, act: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        target = np.clip(10.0 * obs[:, 1], -1.0, 1.0)
        return -((act[:, 0] - target) ** 2)

    env = RewardFunctionWrapper(gym.make("MountainCarContinuous-v0"), imitation_reward)
    obs, _ = env.reset(seed=1)
    _, r, _, _, info = env.step(np.array([0.5], dtype=np.float32))
    assert r == pytest.approx(-((0.5 - np.clip(10.0 * obs[1], -1, 1)) ** 2))
    assert info["original_reward"] == pytest.approx(-0.1 * 0.5**2)


def test_scalar_return_accepted() -> None:
    env = RewardFunctionWrapper(LQGEnv(), lambda o, a, n: 2.5)
    env.reset(seed=0)
    assert env.step(np.zeros(1))[1] == 2.5


def test_deterministic_with_seed() -> None:
    def run() -> list[float]:
        env = RewardFunctionWrapper(
            LQGEnv(system=scalar_lqg_system(noise=0.1)), lambda o, a, n: -(n[:, 0] ** 2)
        )
        env.reset(seed=3)
        return [float(env.step(np.array([0.1]))[1]) for _ in range(5)]

    assert run() == run()


@pytest.mark.parametrize(
    ("reward_fn", "error", "match"),
    [
        (lambda o, a, n: np.zeros(2), ShapeError, "one reward"),
        (lambda o, a, n: np.nan, NonFiniteError, "reward_fn returned"),
    ],
)
def test_bad_reward_fn_output(reward_fn: Any, error: type[Exception], match: str) -> None:
    env = RewardFunctionWrapper(LQGEnv(), reward_fn)
    env.reset(seed=0)
    with pytest.raises(error, match=match):
        env.step(np.zeros(1))


def test_bad_wrapper_use() -> None:
    with pytest.raises(ParameterError, match="callable"):
        RewardFunctionWrapper(LQGEnv(), 3.0)  # type: ignore[arg-type]
    env = RewardFunctionWrapper(LQGEnv(), lambda o, a, n: 0.0)
    with pytest.raises(ParameterError, match="reset"):
        env.step(np.zeros(1))
