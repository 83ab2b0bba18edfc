"""Gymnasium and SB3 conventions: registration on ``import frugalrl``, time limits through
``max_episode_steps``, float32 spaces by default, ``check_env`` free of warnings (issue 10)."""

from __future__ import annotations

import subprocess
import sys
import warnings
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import frugalrl
from frugalrl.envs import (
    DEFAULT_HORIZON,
    BatchedLQG,
    LQGEnv,
    registered_env_ids,
    scalar_lqg_system,
)
from frugalrl.errors import NonFiniteError, ParameterError
from frugalrl.evaluation import evaluate_policy


def test_import_frugalrl_alone_registers_the_envs_and_stays_light() -> None:
    code = (
        "import sys, gymnasium as gym, frugalrl\n"
        "heavy = [m for m in ('torch', 'stable_baselines3', 'frugalrl.envs', 'scipy') "
        "if m in sys.modules]\n"
        "assert not heavy, heavy\n"
        "gym.register_envs(frugalrl)\n"
        "env = gym.make('frugalrl/ScalarLQG-v0')\n"
        "assert env.spec.max_episode_steps == 50\n"
        "print('ok')\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


def test_module_prefixed_id_and_register_envs() -> None:
    gym.register_envs(frugalrl)  # accepted (a no-op beyond the import, as Gymnasium documents)
    env = gym.make("frugalrl:frugalrl/ScalarLQG-v0")
    assert isinstance(env.unwrapped, LQGEnv)


@pytest.mark.parametrize("env_id", registered_env_ids())
def test_registered_time_limit(env_id: str) -> None:
    env = gym.make(env_id)
    assert env.spec is not None and env.spec.max_episode_steps == DEFAULT_HORIZON == 50
    assert isinstance(env, gym.wrappers.TimeLimit)
    assert env.unwrapped.horizon is None  # type: ignore[attr-defined]  # TimeLimit truncates
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    flags = [env.step(zero)[2:4] for _ in range(50)]
    assert flags[-1] == (False, True) and all(f == (False, False) for f in flags[:-1])
    short = gym.make(env_id, max_episode_steps=7)
    short.reset(seed=0)
    assert [short.step(zero)[3] for _ in range(7)][-1] is True


def test_horizon_through_make_is_an_extra_limit() -> None:
    env = gym.make("frugalrl/ScalarLQG-v0", horizon=20)
    env.reset(seed=0)
    assert [env.step(np.zeros(1, np.float32))[3] for _ in range(20)][-1] is True
    env = gym.make("frugalrl/ScalarLQG-v0", horizon=80, max_episode_steps=80)
    env.reset(seed=0)
    assert [env.step(np.zeros(1, np.float32))[3] for _ in range(80)].index(True) == 79


class _Predictor:
    """An SB3-like model: ``predict(obs, deterministic=True) -> (action, state)``."""

    def predict(self, obs: Any, deterministic: bool = True) -> tuple[Any, None]:
        return np.full(1, -0.1 * float(np.sum(obs)), dtype=np.float32), None


@pytest.mark.parametrize("env_id", registered_env_ids())
def test_evaluate_policy_accepts_the_registered_envs(env_id: str) -> None:
    env = gym.make(env_id)
    stats = evaluate_policy(env, _Predictor(), 20, seed=0)
    assert stats.lengths.tolist() == [50] * 20
    assert np.all(stats.returns <= 0)
    again = evaluate_policy(gym.make(env_id), _Predictor(), 20, seed=0)
    np.testing.assert_array_equal(stats.returns, again.returns)


def test_evaluate_policy_uses_the_horizon_of_a_direct_lqg_env() -> None:
    stats = evaluate_policy(LQGEnv(horizon=12), lambda obs: -0.5 * obs, 3, seed=0)
    assert stats.lengths.tolist() == [12, 12, 12]
    with pytest.raises(ParameterError, match="max_episode_steps"):
        evaluate_policy(LQGEnv(horizon=None), lambda obs: -0.5 * obs, 3, seed=0)
    free = evaluate_policy(LQGEnv(horizon=None), lambda obs: -0.5 * obs, 2, seed=0, max_steps=4)
    assert free.lengths.tolist() == [4, 4]


@pytest.mark.parametrize("env_id", registered_env_ids())
def test_float32_by_default_float64_on_request(env_id: str) -> None:
    env = gym.make(env_id)
    assert env.observation_space.dtype == np.float32 and env.action_space.dtype == np.float32
    obs, _ = env.reset(seed=3)
    assert obs.dtype == np.float32 and obs in env.observation_space
    obs2, *_ = env.step(env.action_space.sample())
    assert obs2.dtype == np.float32 and obs2 in env.observation_space
    state = env.unwrapped.state  # type: ignore[attr-defined]
    assert state.dtype == np.float64  # simulated in float64, observed rounded to float32
    np.testing.assert_array_equal(obs2, state.astype(np.float32))
    env64 = gym.make(env_id, dtype=np.float64)
    assert env64.observation_space.dtype == np.float64
    assert env64.action_space.dtype == np.float64
    obs64, _ = env64.reset(seed=3)
    assert obs64.dtype == np.float64
    np.testing.assert_array_equal(obs64.astype(np.float32), obs)


def test_float32_env_simulates_exactly_like_the_float64_env() -> None:
    """The dtype changes only what is observed: the float64 states of both envs are identical,
    and the float64 env is bit-identical to BatchedLQG."""
    system = scalar_lqg_system(noise=0.1)
    env32 = LQGEnv(system=system, horizon=30)
    env64 = LQGEnv(system=system, horizon=30, dtype="float64")
    sim = BatchedLQG(system)
    rng = np.random.default_rng(7)
    o32, _ = env32.reset(seed=7)
    o64, _ = env64.reset(seed=7)
    x = sim.reset(1, rng)
    for t in range(30):
        u = np.array([0.3 * np.sin(t)])
        o32, r32, *_ = env32.step(u.astype(np.float32))
        o64, r64, *_ = env64.step(u.astype(np.float32).astype(np.float64))
        x, r = sim.step(x, u.astype(np.float32).astype(np.float64)[None], rng)
        np.testing.assert_array_equal(env32.state, env64.state)
        np.testing.assert_array_equal(o64, x[0])
        assert r32 == r64 == r[0]
    assert o32.dtype == np.float32


def test_reset_to_a_given_state_in_float32() -> None:
    env = gym.make("frugalrl/ScalarLQG-v0")
    obs, _ = env.reset(seed=0, options={"state": np.array([0.1])})  # a float64 state is fine
    assert obs.dtype == np.float32 and obs[0] == np.float32(0.1)
    with pytest.raises(ParameterError, match="outside state_bound"):
        env.reset(seed=0, options={"state": [2000.0]})


@pytest.mark.parametrize("dtype", [np.int64, np.float16, "complex128", "bogus"])
def test_bad_dtype(dtype: object) -> None:
    with pytest.raises(ParameterError, match="dtype must be"):
        LQGEnv(dtype=dtype)


def test_float32_overflow_is_reported() -> None:
    env = LQGEnv(system=scalar_lqg_system(a_scale=1e30), horizon=10)
    env.reset(seed=0, options={"state": [1.0]})
    env.step(np.zeros(1))  # 1e30 fits in float32
    with pytest.raises(NonFiniteError, match="float32 range"):
        env.step(np.zeros(1))  # 1e60 does not (finite in float64)


@pytest.mark.parametrize("env_id", registered_env_ids())
def test_gymnasium_and_sb3_check_env_without_warnings(env_id: str) -> None:
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id)
        check_env(env.unwrapped)
        sb3_check_env(env)
        sb3_check_env(env.unwrapped)
        env.close()


def test_sb3_trains_on_a_registered_env_without_warnings() -> None:
    """SB3's own wrapping (Monitor, DummyVecEnv) of a registered id raises no warning."""
    from stable_baselines3 import DDPG

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        model = DDPG("MlpPolicy", gym.make("frugalrl/ScalarLQG-v0"), learning_starts=20, seed=0)
        model.learn(30)
    assert model.num_timesteps == 30
