"""Tests of the DDPG wrapper: the Table 4.3 preset, a tiny Pendulum run, determinism, save/load."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

from frugalrl.errors import ConfigError, DataFormatError, ParameterError
from frugalrl.rl.ddpg import (
    THESIS_DDPG,
    AnnealedActionNoise,
    DDPGConfig,
    load_ddpg,
    make_ddpg,
    save_ddpg,
    train_ddpg,
)

#: A smoke-sized version of the preset: 250 steps, training from step 100.
TINY = replace(THESIS_DDPG, learning_starts=100)
TINY_STEPS = 250


def actor_sum(model: object) -> float:
    return float(sum(p.sum().item() for p in model.actor.parameters()))  # type: ignore[attr-defined]


def test_preset_matches_table_4_3() -> None:
    """Table 4.3: γ 0.99, lr 0.001, actor [32, 64], critic [64, 64], batch 64, 3 Q-learning steps;
    §4.3.2.2: 20 iterations of 600 transitions."""
    c = THESIS_DDPG
    assert c.gamma == 0.99
    assert c.learning_rate == 0.001
    assert c.actor_layers == (32, 64)
    assert c.critic_layers == (64, 64)
    assert c.batch_size == 64
    assert c.gradient_steps == 3
    assert (c.n_iterations, c.steps_per_iteration) == (20, 600)
    assert c.total_timesteps == 12_000
    assert c.torch_threads == 1
    assert c == DDPGConfig()  # the defaults are the preset


def test_model_is_built_as_configured() -> None:
    model = make_ddpg(gym.make("Pendulum-v1"), THESIS_DDPG, seed=0)
    assert torch.get_num_threads() == 1
    linear = [m for m in model.actor.mu if isinstance(m, torch.nn.Linear)]
    assert [m.out_features for m in linear] == [32, 64, 1]
    critic = [m for m in model.critic.qf0 if isinstance(m, torch.nn.Linear)]
    assert [m.out_features for m in critic] == [64, 64, 1]
    assert len(model.critic.q_networks) == 1  # DDPG: a single critic
    assert model.gamma == 0.99 and model.batch_size == 64 and model.gradient_steps == 3
    assert model.tau == 0.002 and model.learning_starts == 1000
    assert isinstance(model.action_noise, AnnealedActionNoise)


def test_annealed_noise_schedule() -> None:
    from stable_baselines3.common.noise import NormalActionNoise

    base = NormalActionNoise(np.ones(1), np.zeros(1))  # always returns 1
    noise = AnnealedActionNoise(base, initial=1.0, final=0.02, start=10, duration=100)
    values = [float(noise()[0]) for _ in range(200)]
    assert values[0] == 1.0 and values[10] == 1.0
    assert values[60] == pytest.approx(1.0 + 0.5 * (0.02 - 1.0))
    assert values[110] == pytest.approx(0.02) and values[199] == pytest.approx(0.02)
    noise.reset()
    assert noise.calls == 200  # the schedule survives episode resets


def test_tiny_run_on_pendulum_is_deterministic(tmp_path: Path) -> None:
    """Two runs with seed 0 give identical actors (SB3's test_deterministic); ≈ 1.5 s each."""
    m1, c1 = train_ddpg(gym.make("Pendulum-v1"), TINY, seed=0, total_timesteps=TINY_STEPS)
    m2, c2 = train_ddpg(gym.make("Pendulum-v1"), TINY, seed=0, total_timesteps=TINY_STEPS)
    assert actor_sum(m1) == actor_sum(m2)
    np.testing.assert_array_equal(c1.returns, c2.returns)
    assert c1.timesteps.tolist() == [200] and c1.lengths.tolist() == [200]  # one 200-step episode
    assert c1.returns[0] < 0
    assert m1.num_timesteps == TINY_STEPS

    # save / load round trip predicts the same actions
    path = tmp_path / "ddpg.zip"
    save_ddpg(m1, path)
    loaded = load_ddpg(path)
    obs = np.random.default_rng(0).uniform(-1, 1, size=(6, 3)).astype(np.float32)
    np.testing.assert_array_equal(
        m1.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    )
    assert [p.name for p in tmp_path.iterdir()] == ["ddpg.zip"]  # no temporary file left


def test_different_seeds_differ() -> None:
    m0 = make_ddpg(gym.make("Pendulum-v1"), TINY, seed=0)
    m1 = make_ddpg(gym.make("Pendulum-v1"), TINY, seed=1)
    assert actor_sum(m0) != actor_sum(m1)


def test_callback_is_called() -> None:
    from stable_baselines3.common.callbacks import BaseCallback

    class Count(BaseCallback):
        def __init__(self) -> None:
            super().__init__()
            self.n = 0

        def _on_step(self) -> bool:
            self.n += 1
            return True

    cb = Count()
    cfg = replace(THESIS_DDPG, learning_starts=50, noise="normal")
    train_ddpg(gym.make("Pendulum-v1"), cfg, seed=0, callback=cb, total_timesteps=60)
    assert cb.n == 60


def test_corrupt_file_is_a_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip archive")
    with pytest.raises(DataFormatError, match="not a readable"):
        load_ddpg(bad)


def test_bad_input() -> None:
    with pytest.raises(ConfigError, match="Box"):
        make_ddpg(gym.make("CartPole-v1"), THESIS_DDPG, seed=0)
    with pytest.raises(ParameterError, match="gamma"):
        DDPGConfig(gamma=1.0)
    with pytest.raises(ParameterError, match="batch_size"):
        DDPGConfig(batch_size=0)
    with pytest.raises(ConfigError, match="actor_layers"):
        DDPGConfig(actor_layers=(32, 0))
    assert DDPGConfig(actor_layers=[32, 64]).actor_layers == (32, 64)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="noise"):
        DDPGConfig(noise="pink")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="total_timesteps"):
        train_ddpg(gym.make("Pendulum-v1"), THESIS_DDPG, seed=0, total_timesteps=0)


def test_config_to_dict_is_json_ready() -> None:
    import json

    d = json.loads(json.dumps(THESIS_DDPG.to_dict()))
    assert d["actor_layers"] == [32, 64] and d["gradient_steps"] == 3
