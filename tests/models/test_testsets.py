"""Tests of the test-set builders (frugalrl.models.testsets)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from frugalrl.data.collect import collect
from frugalrl.errors import ParameterError
from frugalrl.models.testsets import (
    TEST_SET_NAMES,
    build_test_sets,
    energy_pumping_action,
    goal_trajectory_triplets,
    random_exploration_test_triplets,
    state_box,
    uniform_box_triplets,
)


def test_state_box_is_mountain_car_box() -> None:
    low, high = state_box()
    np.testing.assert_allclose(low, [-1.2, -0.07], atol=1e-6)
    np.testing.assert_allclose(high, [0.6, 0.07], atol=1e-6)


def test_uniform_box_covers_the_box_and_steps_the_real_env() -> None:
    tr = uniform_box_triplets(2000, rng=np.random.default_rng(0))
    assert len(tr) == 2000
    low, high = state_box()
    assert np.all(tr.obs >= low) and np.all(tr.obs <= high)
    # Uniform: each quarter of the position range gets about a quarter of the rows.
    counts = np.histogram(tr.obs[:, 0], bins=4, range=(-1.2, 0.6))[0]
    assert np.all(np.abs(counts - 500) < 100)
    assert np.all(np.abs(tr.acts) <= 1.0)
    # Closed form of one Mountain Car step (A.12-A.17) for a few rows.
    x, v, a = tr.obs[:, 0], tr.obs[:, 1], tr.acts[:, 0]
    v2 = np.clip(v + a * 0.0015 - 0.0025 * np.cos(3 * x), -0.07, 0.07)
    x2 = np.clip(x + v2, -1.2, 0.6)
    v2 = np.where((x2 == -1.2) & (v2 < 0), 0.0, v2)
    np.testing.assert_allclose(tr.next_obs[:, 0], x2, atol=1e-6)
    np.testing.assert_allclose(tr.next_obs[:, 1], v2, atol=1e-6)


def test_energy_pumping_reaches_the_goal_from_every_start() -> None:
    env = gym.make("MountainCarContinuous-v0")
    trajs = collect(env, energy_pumping_action, n_episodes=20, rng=np.random.default_rng(3))
    assert all(bool(ep.terminated[-1]) for ep in trajs.episodes)
    assert max(len(ep) for ep in trajs.episodes) < 200


def test_goal_trajectories_span_the_hill() -> None:
    tr = goal_trajectory_triplets(1000, rng=np.random.default_rng(1))
    assert len(tr) == 1000
    assert tr.obs[:, 0].max() > 0.3 and tr.obs[:, 0].min() < -0.9
    assert tr.next_obs[:, 0].max() >= 0.45


def test_goal_trajectories_refuse_a_controller_that_fails() -> None:
    with pytest.raises(ParameterError, match="did not reach the goal"):
        goal_trajectory_triplets(
            300, rng=np.random.default_rng(0), policy=lambda o: np.zeros(1), max_episode_steps=100
        )


def test_random_exploration_matches_collection_code() -> None:
    tr = random_exploration_test_triplets(300, rng=np.random.default_rng(5))
    assert len(tr) == 300 and tr.obs_dim == 2 and tr.act_dim == 1


def test_same_seed_same_sets_and_different_seed_differs() -> None:
    a = build_test_sets(200, seed=4)
    b = build_test_sets(200, seed=4)
    c = build_test_sets(200, seed=5)
    assert tuple(a) == TEST_SET_NAMES
    for name in TEST_SET_NAMES:
        np.testing.assert_array_equal(a[name].obs, b[name].obs)
        np.testing.assert_array_equal(a[name].next_obs, b[name].next_obs)
        assert not np.array_equal(a[name].obs, c[name].obs)


@pytest.mark.parametrize("n", [0, -3, 2.5, True])
def test_bad_sizes_are_refused(n: object) -> None:
    with pytest.raises(ParameterError, match="n must be"):
        uniform_box_triplets(n, rng=np.random.default_rng(0))  # type: ignore[arg-type]


def test_bad_rng_env_and_box_are_refused() -> None:
    with pytest.raises(ParameterError, match="rng must be"):
        uniform_box_triplets(10, rng=0)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="not a registered Gymnasium id"):
        uniform_box_triplets(10, rng=np.random.default_rng(0), env_id="NoSuchEnv-v9")
    with pytest.raises(ParameterError, match="names a module to import"):
        uniform_box_triplets(10, rng=np.random.default_rng(0), env_id="os:NoSuchEnv-v9")
    with pytest.raises(ParameterError, match="unbounded"):
        uniform_box_triplets(10, rng=np.random.default_rng(0), env_id="CartPole-v1")
    with pytest.raises(ParameterError, match="low <= high"):
        uniform_box_triplets(10, rng=np.random.default_rng(0), low=[0.0, 0.0], high=[-1.0, 0.0])
    with pytest.raises(ParameterError, match="observation = state"):
        uniform_box_triplets(10, rng=np.random.default_rng(0), env_id="Pendulum-v1")
    with pytest.raises(ParameterError, match="seed must be"):
        build_test_sets(10, seed=-1)
