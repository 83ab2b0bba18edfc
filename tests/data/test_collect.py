"""Tests of frugalrl.data.collect: determinism, budgets, policies, noise clipping, bad input."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from frugalrl.data import Trajectories, Triplets, collect, random_exploration_triplets
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError


def trajs_equal(a: Trajectories, b: Trajectories) -> bool:
    if not np.array_equal(a.lengths, b.lengths):
        return False
    fa, fb = a.flatten(), b.flatten()
    return all(
        np.array_equal(getattr(fa, k), getattr(fb, k))
        for k in ("obs", "acts", "rews", "next_obs", "terminated", "truncated")
    )


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "CartPole-v1", "MountainCarContinuous-v0"])
def test_same_seed_same_data_different_seed_differs(env_id: str) -> None:
    env = gym.make(env_id)
    a = collect(env, n_steps=120, rng=np.random.default_rng(7), max_episode_steps=50)
    # the env's own generator state must not matter: disturb it between runs
    env.action_space.sample()
    env.reset(seed=999)
    env.step(env.action_space.sample())
    b = collect(env, n_steps=120, rng=np.random.default_rng(7), max_episode_steps=50)
    c = collect(env, n_steps=120, rng=np.random.default_rng(8), max_episode_steps=50)
    assert trajs_equal(a, b)
    assert not trajs_equal(a, c)
    assert int(a.lengths.sum()) == 120


def test_episodes_are_contiguous_and_flags(rng: np.random.Generator) -> None:
    trajs = collect(gym.make("Pendulum-v1"), n_steps=130, rng=rng, max_episode_steps=50)
    np.testing.assert_array_equal(trajs.lengths, [50, 50, 30])
    for ep in trajs:
        np.testing.assert_array_equal(ep.next_obs[:-1], ep.obs[1:])
        assert ep.truncated[-1] and not ep.truncated[:-1].any()
        assert not ep.terminated.any()
        assert ep.obs.dtype == np.float64 and ep.obs.shape[1] == 3


def test_n_episodes_cartpole_terminates(rng: np.random.Generator) -> None:
    trajs = collect(gym.make("CartPole-v1"), n_episodes=4, rng=rng)
    assert len(trajs) == 4
    for ep in trajs:
        assert ep.terminated[-1] and not ep.terminated[:-1].any()
        assert ep.act_dim == 1
        assert set(np.unique(ep.acts)) <= {0.0, 1.0}  # Discrete: index as a float column
        np.testing.assert_array_equal(ep.rews, 1.0)


def test_env_time_limit_is_truncation(rng: np.random.Generator) -> None:
    trajs = collect(gym.make("Pendulum-v1", max_episode_steps=20), n_episodes=2, rng=rng)
    np.testing.assert_array_equal(trajs.lengths, [20, 20])
    assert all(ep.truncated[-1] for ep in trajs)


def test_random_actions_uniform_in_bounds(rng: np.random.Generator) -> None:
    acts = collect(gym.make("Pendulum-v1"), n_steps=2000, rng=rng).flatten().acts
    assert acts.min() >= -2.0 and acts.max() <= 2.0
    assert abs(acts.mean()) < 0.15 and abs(acts.std() - 4 / np.sqrt(12)) < 0.1


def test_callable_policy_receives_flat_obs(rng: np.random.Generator) -> None:
    seen: list[np.ndarray] = []

    def policy(obs: np.ndarray) -> np.ndarray:
        seen.append(obs)
        return np.array([0.5])

    trajs = collect(gym.make("Pendulum-v1"), policy, n_steps=10, rng=rng)
    assert all(o.shape == (3,) and o.dtype == np.float64 for o in seen)
    np.testing.assert_array_equal(trajs.flatten().acts, 0.5)
    np.testing.assert_array_equal(np.array(seen), trajs.flatten().obs)


def test_noise_clipped_to_bounds(rng: np.random.Generator) -> None:
    acts = (
        collect(
            gym.make("Pendulum-v1"), lambda o: [1.9], n_steps=300, rng=rng, action_noise_std=1.0
        )
        .flatten()
        .acts[:, 0]
    )
    assert acts.max() == 2.0  # clipped, and clipping is hit
    assert acts.min() >= -2.0
    assert np.mean(acts == 2.0) > 0.3
    assert np.unique(acts).size > 50  # noise was added


def test_per_dimension_noise_and_policy_clipping() -> None:
    env = gym.make("MountainCarContinuous-v0")
    far = collect(env, lambda o: [5.0], n_steps=5, rng=np.random.default_rng(0))
    np.testing.assert_array_equal(far.flatten().acts, 1.0)  # policy output clipped too
    zero = collect(
        env, lambda o: [0.0], n_steps=50, rng=np.random.default_rng(0), action_noise_std=[0.1]
    )
    a = zero.flatten().acts
    assert 0.05 < a.std() < 0.15


class Predictor:
    """Duck-typed stable-baselines3 model."""

    def __init__(self) -> None:
        self.calls: list[Any] = []

    def predict(self, observation: Any, deterministic: bool = False) -> tuple[Any, None]:
        self.calls.append(deterministic)
        return np.int64(1), None


def test_predict_model_used_deterministically(rng: np.random.Generator) -> None:
    model = Predictor()
    trajs = collect(gym.make("CartPole-v1"), model, n_episodes=1, rng=rng)
    assert model.calls and all(model.calls)
    np.testing.assert_array_equal(trajs.flatten().acts, 1.0)


def test_real_sb3_model(rng: np.random.Generator) -> None:
    torch = pytest.importorskip("torch")
    torch.set_num_threads(1)
    from stable_baselines3 import A2C

    env = gym.make("CartPole-v1")
    model = A2C("MlpPolicy", env, seed=0, device="cpu")
    a = collect(env, model, n_steps=30, rng=np.random.default_rng(3))
    b = collect(env, model, n_steps=30, rng=np.random.default_rng(3))
    assert trajs_equal(a, b)
    assert set(np.unique(a.flatten().acts)) <= {0.0, 1.0}


def test_random_exploration_triplets(rng: np.random.Generator) -> None:
    env = gym.make("MountainCarContinuous-v0")
    z = random_exploration_triplets(env, 250, rng=rng, episode_length=100)
    assert isinstance(z, Triplets) and len(z) == 250
    assert (z.obs_dim, z.act_dim) == (2, 1)
    # episodes of 100 steps start from the env's reset distribution: x0 ∈ [-0.6, -0.4], v0 = 0
    starts = z.obs[[0, 100, 200]]
    assert np.all((starts[:, 0] >= -0.6) & (starts[:, 0] <= -0.4))
    np.testing.assert_array_equal(starts[:, 1], 0.0)
    again = random_exploration_triplets(
        env, 250, rng=np.random.default_rng(12345), episode_length=100
    )
    np.testing.assert_array_equal(again.stacked(), z.stacked())


def test_bad_arguments(rng: np.random.Generator) -> None:
    env = gym.make("Pendulum-v1")
    with pytest.raises(ParameterError, match="exactly one"):
        collect(env, rng=rng)
    with pytest.raises(ParameterError, match="exactly one"):
        collect(env, n_steps=3, n_episodes=1, rng=rng)
    with pytest.raises(ParameterError, match="n_steps must be an integer >= 1"):
        collect(env, n_steps=0, rng=rng)
    with pytest.raises(ParameterError, match="Generator"):
        collect(env, n_steps=3, rng=0)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match=r"gymnasium.Env"):
        collect("Pendulum-v1", n_steps=3, rng=rng)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="action_noise_std must be finite and >= 0"):
        collect(env, n_steps=3, rng=rng, action_noise_std=-1.0)
    with pytest.raises(ShapeError, match="action_noise_std"):
        collect(env, n_steps=3, rng=rng, action_noise_std=[0.1, 0.1])
    with pytest.raises(ParameterError, match="Box action space"):
        collect(gym.make("CartPole-v1"), n_steps=3, rng=rng, action_noise_std=0.1)
    with pytest.raises(ParameterError, match="policy must be"):
        collect(env, 3, n_steps=3, rng=rng)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="n must be"):
        random_exploration_triplets(env, 0, rng=rng)


def test_bad_policy_outputs(rng: np.random.Generator) -> None:
    env = gym.make("Pendulum-v1")
    with pytest.raises(ShapeError, match=r"2 value.*needs 1"):
        collect(env, lambda o: [0.0, 0.0], n_steps=3, rng=rng)
    with pytest.raises(NonFiniteError, match="non-finite action"):
        collect(env, lambda o: [np.nan], n_steps=3, rng=rng)
    with pytest.raises(ShapeError, match="non-numeric"):
        collect(env, lambda o: "left", n_steps=3, rng=rng)
    cp = gym.make("CartPole-v1")
    with pytest.raises(ParameterError, match="not in Discrete"):
        collect(cp, lambda o: 2, n_steps=3, rng=rng)
    with pytest.raises(ParameterError, match="not in Discrete"):
        collect(cp, lambda o: 0.5, n_steps=3, rng=rng)


class _Unbounded(gym.Env[np.ndarray, np.ndarray]):
    observation_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float64)
    action_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float64)

    def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self._x = self.np_random.normal(size=1)
        return self._x.copy(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        self._x = self._x + action
        return self._x.copy(), float(-(self._x[0] ** 2)), False, False, {}


def test_unbounded_actions() -> None:
    env = _Unbounded()
    with pytest.raises(ParameterError, match="finite action bounds"):
        collect(env, n_steps=3, rng=np.random.default_rng(0))
    t = collect(
        env,
        lambda o: -0.5 * o,
        n_steps=4,
        rng=np.random.default_rng(0),
        action_noise_std=0.1,
        max_episode_steps=2,
    )
    np.testing.assert_array_equal(t.lengths, [2, 2])
    np.testing.assert_allclose(t.flatten().next_obs, t.flatten().obs + t.flatten().acts)


def test_unsupported_space(rng: np.random.Generator) -> None:
    class DictObs(_Unbounded):
        observation_space = gym.spaces.Dict({"x": gym.spaces.Box(-1, 1, (1,))})  # type: ignore[assignment]

    with pytest.raises(ParameterError, match="unsupported observation space Dict"):
        collect(DictObs(), lambda o: [0.0], n_steps=2, rng=rng)


def test_progress_bar_runs(rng: np.random.Generator, capsys: pytest.CaptureFixture[str]) -> None:
    collect(gym.make("CartPole-v1"), n_episodes=2, rng=rng, progress=True)
    assert "episode" in capsys.readouterr().err
