"""ModelEnv / ModelVecEnv: a learned model stepped inside the known parts of the target task."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.error import ResetNeeded
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.vec_env import VecEnv

from frugalrl.errors import NonFiniteError, ParameterError, ShapeError
from frugalrl.models import (
    MODEL_ENV_ID,
    IdentityNormalizer,
    ModelEnv,
    ModelVecEnv,
    NetworkConfig,
    TaskSpec,
    TransitionModel,
    mountain_car_task,
)

MC_TASK = mountain_car_task()

LOW, HIGH = np.array([-1.2, -0.07]), np.array([0.6, 0.07])


class MinMax:
    """Min-max to [-1, 1] from bounds (stand-in for frugalrl.data's normalizer)."""

    def __init__(self, low: np.ndarray, high: np.ndarray) -> None:
        self.low, self.high = low, high

    def transform(self, x: np.ndarray) -> np.ndarray:
        return 2 * (x - self.low) / (self.high - self.low) - 1

    def inverse_transform(self, x: np.ndarray) -> np.ndarray:
        return (x + 1) / 2 * (self.high - self.low) + self.low


def mountain_car_physics(obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
    """The real dynamics (A.12-A.13 with gymnasium's power 0.0015 and clipping)."""
    x, v = obs[:, 0], obs[:, 1]
    v2 = np.clip(v + np.clip(acts[:, 0], -1, 1) * 0.0015 - 0.0025 * np.cos(3 * x), -0.07, 0.07)
    x2 = np.clip(x + v2, -1.2, 0.6)
    v2 = np.where((x2 <= -1.2) & (v2 < 0), 0.0, v2)
    return np.stack([x2, v2], axis=1)


class Oracle:
    """The true dynamics as a predictor, in normalized space when normalizers are given."""

    def __init__(self, obs_norm: MinMax | None = None, act_norm: MinMax | None = None) -> None:
        self.obs_norm, self.act_norm = obs_norm, act_norm

    def predict(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        if self.obs_norm is None or self.act_norm is None:
            return mountain_car_physics(obs, acts)
        real = mountain_car_physics(
            self.obs_norm.inverse_transform(obs), self.act_norm.inverse_transform(acts)
        )
        return self.obs_norm.transform(real)


def pump(obs: np.ndarray) -> np.ndarray:
    """Energy-pumping policy: push along the velocity (reaches the goal in ~100 steps)."""
    return np.array([1.0 if obs[1] >= 0 else -1.0], dtype=np.float32)


def rollout(env: gym.Env[Any, Any], seed: int, steps: int) -> tuple[list[Any], list[Any]]:
    obs, _ = env.reset(seed=seed)
    traj, rewards = [obs], []
    for _ in range(steps):
        obs, r, term, trunc, _ = env.step(pump(obs))
        traj.append(obs)
        rewards.append((r, term, trunc))
        if term or trunc:
            break
    return traj, rewards


@pytest.mark.parametrize("normalized", [False, True])
def test_oracle_model_env_reproduces_the_real_env(normalized: bool) -> None:
    obs_norm, act_norm = (MinMax(LOW, HIGH), MinMax(np.array([-1.0]), np.array([1.0])))
    if normalized:
        env = ModelEnv(
            Oracle(obs_norm, act_norm),
            obs_normalizer=obs_norm,
            act_normalizer=act_norm,
            task=MC_TASK,
        )
    else:
        env = ModelEnv(Oracle(), task=MC_TASK)
    real = gym.make("MountainCarContinuous-v0")
    for seed in (0, 1):
        traj_m, rew_m = rollout(env, seed, 400)
        traj_r, rew_r = rollout(real, seed, 400)
        assert len(traj_m) == len(traj_r) and rew_m[-1][1]  # both reach the goal together
        np.testing.assert_allclose(np.array(traj_m), np.array(traj_r), atol=1e-5)
        np.testing.assert_allclose([r for r, *_ in rew_m], [r for r, *_ in rew_r], atol=1e-6)
        assert [f[1:] for f in rew_m] == [f[1:] for f in rew_r]
        assert rew_m[-1][0] == pytest.approx(100 - 0.1)


def test_step_limit_and_unclipped_action_penalty() -> None:
    env = ModelEnv(Oracle(), max_episode_steps=3, task=MC_TASK)
    env.reset(seed=0)
    flags = []
    for _ in range(3):
        _, r, term, trunc, _ = env.step(np.array([2.0], dtype=np.float32))
        flags.append((term, trunc))
        assert r == pytest.approx(-0.1 * 4.0)  # like the real env: penalty on the raw action
    assert flags == [(False, False), (False, False), (False, True)]


def test_initial_states_follow_the_real_distribution() -> None:
    env = ModelEnv(Oracle(), task=MC_TASK)
    starts = np.array([env.reset(seed=s)[0] for s in range(200)])
    assert np.all((starts[:, 0] >= -0.6) & (starts[:, 0] <= -0.4)) and np.all(starts[:, 1] == 0)
    assert starts[:, 0].std() > 0.04
    real = gym.make("MountainCarContinuous-v0")
    np.testing.assert_allclose(env.reset(seed=7)[0], real.reset(seed=7)[0])
    assert env.observation_space == real.observation_space
    assert env.action_space == real.action_space


def test_states_are_clipped_to_the_bounds() -> None:
    class Wild:
        def predict(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
            return np.tile([-5.0, -1.0], (obs.shape[0], 1))

    env = ModelEnv(Wild(), task=MC_TASK)
    env.reset(seed=0)
    obs, *_ = env.step(np.zeros(1, dtype=np.float32))
    np.testing.assert_allclose(obs, [-1.2, 0.0], atol=1e-7)  # velocity stops at the wall
    assert env.observation_space.contains(obs)


def _model() -> TransitionModel:
    return TransitionModel(
        2,
        1,
        network=NetworkConfig(branch_hidden=(8, 8), trunk_hidden=(8,)),
        generator=torch.Generator().manual_seed(0),
    )


def test_check_env_passes_without_warnings() -> None:
    obs_norm, act_norm = MinMax(LOW, HIGH), MinMax(np.array([-1.0]), np.array([1.0]))
    made = [
        gym.make(
            MODEL_ENV_ID,
            model=_model(),
            obs_normalizer=obs_norm,
            act_normalizer=act_norm,
            task=MC_TASK,
        ),
        gym.make(MODEL_ENV_ID, model=Oracle(), task=MC_TASK),
    ]
    for env in made:
        assert isinstance(env.unwrapped, ModelEnv) and env.unwrapped.spec is not None
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            check_env(env.unwrapped)
    with warnings.catch_warnings():  # also without a spec, skipping only the render-mode probe
        warnings.simplefilter("error")
        check_env(ModelEnv(Oracle(), task=MC_TASK), skip_render_check=True)


def test_custom_task_pieces_are_used() -> None:
    task = TaskSpec(
        obs_low=np.array([-10.0]),
        obs_high=np.array([10.0]),
        act_low=np.array([-1.0]),
        act_high=np.array([1.0]),
        initial_state=lambda rng, n: np.full((n, 1), 1.0),
        reward=lambda s, a, s2, done: -np.abs(s2[:, 0]),
        terminated=lambda s2: s2[:, 0] > 3.0,
        max_episode_steps=10,
    )

    class Double:
        def predict(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
            return 2 * obs

    env = ModelEnv(Double(), task=task)
    assert env.reset(seed=0)[0].tolist() == [1.0]
    steps = [env.step(np.zeros(1, dtype=np.float32)) for _ in range(2)]
    assert [s[0].tolist() for s in steps] == [[2.0], [4.0]]
    assert [s[1] for s in steps] == [-2.0, -4.0]
    assert [s[2] for s in steps] == [False, True]


def test_bad_use() -> None:
    with pytest.raises(ResetNeeded):
        ModelEnv(Oracle(), task=MC_TASK).step(np.zeros(1, dtype=np.float32))
    with pytest.raises(ShapeError, match="use a model trained for this task"):
        ModelEnv(TransitionModel(3, 1), task=MC_TASK)
    with pytest.raises(ParameterError, match="predict"):
        ModelEnv(object(), task=MC_TASK)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="obs_normalizer"):
        ModelEnv(Oracle(), obs_normalizer=object(), task=MC_TASK)  # type: ignore[arg-type]

    class NaNModel:
        def predict(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
            return np.full_like(obs, np.nan) if obs.shape[0] and obs[0, 0] != 0 else obs

    env = ModelEnv(NaNModel(), task=MC_TASK)
    env.reset(seed=0)
    with pytest.raises(NonFiniteError, match="NaN"):
        env.step(np.zeros(1, dtype=np.float32))
    env.reset(seed=0)
    with pytest.raises(ShapeError, match="action"):
        env.step(np.zeros(3, dtype=np.float32))
    with pytest.raises(ParameterError, match="max_episode_steps"):
        ModelEnv(Oracle(), max_episode_steps=0, task=MC_TASK)


# ---- vectorized --------------------------------------------------------------------------------


def test_vec_env_matches_single_envs_and_autoresets() -> None:
    n = 5
    venv = ModelVecEnv(Oracle(), n, seed=0, max_episode_steps=30, task=MC_TASK)
    assert isinstance(venv, VecEnv) and venv.num_envs == n
    obs = venv.reset()
    assert obs.shape == (n, 2) and obs.dtype == np.float32
    state = obs.astype(np.float64)
    for t in range(30):
        acts = np.where(obs[:, 1:] >= 0, 1.0, -1.0).astype(np.float32)
        obs, rew, dones, infos = venv.step(acts)
        expected = mountain_car_physics(state, acts.astype(np.float64))
        if t < 29:
            assert not dones.any()
            np.testing.assert_allclose(obs, expected, atol=1e-6)
            np.testing.assert_allclose(rew, -0.1, atol=1e-7)
        state = obs.astype(np.float64)
    assert dones.all()
    assert all(i["TimeLimit.truncated"] for i in infos)
    assert all("terminal_observation" in i for i in infos)
    assert np.all((obs[:, 0] >= -0.6) & (obs[:, 0] <= -0.4) & (obs[:, 1] == 0))  # fresh starts


def test_vec_env_seeding_is_reproducible() -> None:
    a, b = ModelVecEnv(Oracle(), 3, task=MC_TASK), ModelVecEnv(Oracle(), 3, task=MC_TASK)
    a.seed(42)
    b.seed(42)
    np.testing.assert_array_equal(a.reset(), b.reset())
    c = ModelVecEnv(Oracle(), 3, task=MC_TASK)
    c.seed(43)
    assert not np.array_equal(a.reset(), c.reset())
    assert a.get_attr("max_episode_steps") == [999, 999, 999]
    assert a.env_is_wrapped(gym.Wrapper) == [False] * 3
    with pytest.raises(ParameterError, match="num_envs"):
        ModelVecEnv(Oracle(), 0, task=MC_TASK)


def test_sb3_trains_in_the_vec_env_unchanged() -> None:
    from stable_baselines3 import DDPG

    ident = IdentityNormalizer()
    venv = ModelVecEnv(
        _model(),
        2,
        seed=0,
        max_episode_steps=20,
        obs_normalizer=ident,
        act_normalizer=ident,
        task=MC_TASK,
    )
    agent = DDPG(
        "MlpPolicy",
        venv,
        learning_starts=20,
        batch_size=16,
        seed=0,
        policy_kwargs={"net_arch": [8]},
        train_freq=8,
        gradient_steps=1,
        verbose=0,
    )
    agent.learn(total_timesteps=60)
    assert agent.num_timesteps >= 60
