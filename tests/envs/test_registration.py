"""Registration with Gymnasium and the environment checker on every registered id (SPEC §1)."""

from __future__ import annotations

import doctest
import importlib
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import frugalrl.envs
import frugalrl.envs.lqg
import frugalrl.envs.lqg_env
from frugalrl.envs import (
    ENV_DESCRIPTIONS,
    GYMNASIUM_THESIS_ENVS,
    LQGEnv,
    register_envs,
    registered_env_ids,
)

EXPECTED_IDS = [
    "frugalrl/LQG-v0",
    "frugalrl/ScalarLQG-v0",
    "frugalrl/PerturbedScalarLQG-v0",
    "frugalrl/PitchControl-v0",
]


def test_registered_ids_and_descriptions() -> None:
    assert registered_env_ids() == EXPECTED_IDS
    assert set(ENV_DESCRIPTIONS) == set(EXPECTED_IDS)
    for env_id in EXPECTED_IDS:
        assert env_id in gym.registry
        assert ENV_DESCRIPTIONS[env_id] and "\n" not in ENV_DESCRIPTIONS[env_id]
    for env_id in GYMNASIUM_THESIS_ENVS:
        assert env_id in gym.registry


def test_registration_is_idempotent() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # re-registering an id would warn "Overriding environment"
        register_envs()
        importlib.reload(frugalrl.envs)
    assert registered_env_ids() == EXPECTED_IDS


@pytest.mark.parametrize("env_id", EXPECTED_IDS)
def test_check_env_without_warnings(env_id: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make(env_id)
        check_env(env.unwrapped)
        env.close()


def test_check_env_generic_lqg_with_keywords() -> None:
    kwargs = {
        "A": [[1.0, 0.1], [0.0, 0.9]],
        "B": [[0.0], [0.1]],
        "Q": np.eye(2),
        "R": 0.5,
        "V": 0.01,
        "goal": [0.3, 0.0],
        "horizon": 20,
    }
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = gym.make("frugalrl/LQG-v0", **kwargs)
        check_env(env.unwrapped)
    assert isinstance(env.unwrapped, LQGEnv)
    assert env.unwrapped.system.state_dim == 2


def test_registered_bounds_can_be_removed() -> None:
    env = gym.make("frugalrl/ScalarLQG-v0").unwrapped
    assert isinstance(env, LQGEnv)
    assert env.action_bound == 1.0 and env.state_bound == 1000.0
    free = gym.make("frugalrl/ScalarLQG-v0", action_bound=None, state_bound=None).unwrapped
    assert isinstance(free, LQGEnv)
    assert free.action_bound is None and np.isinf(free.observation_space.high[0])


def test_registered_envs_through_make_keywords() -> None:
    pert = gym.make("frugalrl/PerturbedScalarLQG-v0", goal=0.4).unwrapped
    assert isinstance(pert, LQGEnv)
    assert pert.system.A.tolist() == [[0.85]] and pert.system.goal.tolist() == [0.4]
    pitch = gym.make(
        "frugalrl/PitchControl-v0",
        goal=frugalrl.envs.PITCH_SHIFTED_GOAL,
        equivalent_goal=True,
        render_mode="ansi",
    )
    pitch.reset(seed=0)
    assert isinstance(pitch.render(), str)


def test_lqg_names_are_reexported() -> None:
    for name in frugalrl.envs.lqg.__all__:
        assert name in frugalrl.envs.__all__
        assert getattr(frugalrl.envs, name) is getattr(frugalrl.envs.lqg, name)
    for name in frugalrl.envs.__all__:
        assert hasattr(frugalrl.envs, name)


def test_docstring_examples_run() -> None:
    result = doctest.testmod(frugalrl.envs.lqg_env, optionflags=doctest.ELLIPSIS)
    assert result.attempted > 0 and result.failed == 0
