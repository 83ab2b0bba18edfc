"""Tests of the DDPG wrapper: the Table 4.3 preset, a tiny Pendulum run, determinism, save/load."""

from __future__ import annotations

import contextlib
import warnings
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
    load_ddpg_policy,
    make_ddpg,
    save_ddpg,
    save_ddpg_policy,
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
    loaded = load_ddpg(path, trusted=True)
    obs = np.random.default_rng(0).uniform(-1, 1, size=(6, 3)).astype(np.float32)
    np.testing.assert_array_equal(
        m1.predict(obs, deterministic=True)[0], loaded.predict(obs, deterministic=True)[0]
    )
    assert [p.name for p in tmp_path.iterdir()] == ["ddpg.zip"]  # no temporary file left


def test_progress_bar_needs_no_rich(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``progress=True`` (the serial tl-control path) works without ``rich``, which frugalrl does
    not depend on; SB3's own progress bar raised ImportError without it. The bar changes nothing
    in the training."""
    import sys

    monkeypatch.setitem(sys.modules, "rich", None)  # `import rich` now raises ImportError
    m1, c1 = train_ddpg(
        gym.make("Pendulum-v1"), TINY, seed=0, total_timesteps=TINY_STEPS, progress=True
    )
    assert "DDPG" in capsys.readouterr().err
    m2, c2 = train_ddpg(gym.make("Pendulum-v1"), TINY, seed=0, total_timesteps=TINY_STEPS)
    assert actor_sum(m1) == actor_sum(m2)
    np.testing.assert_array_equal(c1.returns, c2.returns)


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


def test_on_iteration_sees_each_iteration_and_leaves_training_unchanged() -> None:
    """The hook runs at k = 0 (untrained) and after each iteration's env and gradient steps;
    evaluating the policy inside it does not change the training."""
    cfg = replace(THESIS_DDPG, learning_starts=50, steps_per_iteration=50, noise="normal")
    seen: list[tuple[int, int, float]] = []
    obs = np.random.default_rng(0).uniform(-1, 1, size=(4, 3)).astype(np.float32)

    def hook(model: object, k: int) -> None:
        model.predict(obs, deterministic=True)  # type: ignore[attr-defined]
        seen.append((k, model.num_timesteps, actor_sum(model)))  # type: ignore[attr-defined]

    m1, c1 = train_ddpg(gym.make("Pendulum-v1"), cfg, seed=0, total_timesteps=150)
    m2, c2 = train_ddpg(
        gym.make("Pendulum-v1"), cfg, seed=0, total_timesteps=150, on_iteration=hook
    )
    assert [(k, t) for k, t, _ in seen] == [(0, 0), (1, 50), (2, 100), (3, 150)]
    assert seen[0][2] == actor_sum(make_ddpg(gym.make("Pendulum-v1"), cfg, seed=0))
    assert seen[-1][2] == actor_sum(m2) == actor_sum(m1)  # after the last gradient steps
    assert seen[1][2] != seen[2][2]  # training happened in between
    np.testing.assert_array_equal(c1.returns, c2.returns)


def test_corrupt_file_is_a_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.zip"
    bad.write_bytes(b"not a zip archive")
    with pytest.raises(DataFormatError, match="not a readable"):
        load_ddpg(bad, trusted=True)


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


# -- safe loading ---------------------------------------------------------------------------------


class _Touch:
    """Unpickling this creates ``marker``: stands for any code a malicious file could run."""

    def __init__(self, marker: Path) -> None:
        self.marker = str(marker)

    def __reduce__(self) -> tuple[object, tuple[str, str]]:
        return (open, (self.marker, "w"))


def _malicious_sb3_zip(tmp_path: Path, marker: Path) -> Path:
    """A genuine SB3 DDPG zip whose ``data`` holds a cloudpickled object that touches ``marker``."""
    import base64
    import json
    import pickle
    import zipfile

    good = tmp_path / "good.zip"
    save_ddpg(make_ddpg(gym.make("Pendulum-v1"), TINY, seed=0), good)
    evil = tmp_path / "evil.zip"
    with zipfile.ZipFile(good) as zin, zipfile.ZipFile(evil, "w") as zout:
        for item in zin.infolist():
            content = zin.read(item.filename)
            if item.filename == "data":
                data = json.loads(content)
                payload = base64.b64encode(pickle.dumps(_Touch(marker))).decode()
                data["evil"] = {":type:": "<class 'object'>", ":serialized:": payload}
                content = json.dumps(data).encode()
            zout.writestr(item, content)
    return evil


def test_load_ddpg_requires_explicit_trust_and_runs_no_code_without_it(tmp_path: Path) -> None:
    marker = tmp_path / "code-was-run"
    evil = _malicious_sb3_zip(tmp_path, marker)
    with pytest.raises(ConfigError, match="trusted=True") as info:
        load_ddpg(evil)
    assert "\n" not in str(info.value)
    with pytest.raises(ConfigError, match="trusted=True"):
        load_ddpg(evil, trusted="yes")  # type: ignore[arg-type]  # only True opts in
    assert not marker.exists()
    # The danger is real: with trusted=True SB3's cloudpickle runs the file's code.
    with contextlib.suppress(Exception), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        load_ddpg(evil, trusted=True)
    assert marker.exists()


def test_load_ddpg_missing_and_folder(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="no such file"):
        load_ddpg(tmp_path / "nothing.zip", trusted=True)
    with pytest.raises(DataFormatError, match="folder"):
        load_ddpg(tmp_path, trusted=True)
    model = make_ddpg(gym.make("Pendulum-v1"), TINY, seed=0)
    model.save(tmp_path / "sb3")  # SB3 appends .zip; load_ddpg finds it as DDPG.load does
    assert load_ddpg(tmp_path / "sb3", trusted=True).actor is not None


def test_policy_weights_round_trip_without_pickle(tmp_path: Path) -> None:
    import frugalrl
    from frugalrl.evaluation import evaluate_policy

    gym.register_envs(frugalrl)
    env = gym.make("frugalrl/PitchControl-v0")
    model = make_ddpg(env, TINY, seed=3)
    path = tmp_path / "policy.pt"
    save_ddpg_policy(model, path)
    assert [p.name for p in tmp_path.iterdir()] == ["policy.pt"]
    actor = load_ddpg_policy(path)
    obs = np.random.default_rng(0).uniform(-2, 2, size=(7, 3)).astype(np.float32)
    np.testing.assert_array_equal(
        actor.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0]
    )
    a = evaluate_policy(env, actor, 3, seed=0)
    b = evaluate_policy(env, model, 3, seed=0)
    np.testing.assert_array_equal(a.returns, b.returns)
    assert a.lengths.tolist() == [50, 50, 50]


def test_load_ddpg_policy_refuses_code_and_foreign_files(tmp_path: Path) -> None:
    marker = tmp_path / "code-was-run"
    evil = tmp_path / "evil.pt"
    torch.save({"format": "frugalrl.ddpg_policy", "actor": _Touch(marker)}, evil)
    with pytest.raises(DataFormatError, match="other than tensors") as info:
        load_ddpg_policy(evil)
    assert "\n" not in str(info.value)
    assert not marker.exists()
    sb3 = tmp_path / "model.zip"
    save_ddpg(make_ddpg(gym.make("Pendulum-v1"), TINY, seed=0), sb3)
    with pytest.raises(DataFormatError):
        load_ddpg_policy(sb3)
    garbage = tmp_path / "garbage.pt"
    garbage.write_bytes(b"\x00" * 100)
    with pytest.raises(DataFormatError, match="not a readable"):
        load_ddpg_policy(garbage)
    foreign = tmp_path / "foreign.pt"
    torch.save({"weights": torch.zeros(3)}, foreign)
    with pytest.raises(DataFormatError, match="format tag"):
        load_ddpg_policy(foreign)
    with pytest.raises(DataFormatError, match="folder"):
        load_ddpg_policy(tmp_path)
    with pytest.raises(DataFormatError, match="no such file"):
        load_ddpg_policy(tmp_path / "missing.pt")
    with pytest.raises(ParameterError, match="DDPG model"):
        save_ddpg_policy("not a model", tmp_path / "x.pt")  # type: ignore[arg-type]
    assert not (tmp_path / "x.pt").exists()


# -- TensorBoard ----------------------------------------------------------------------------------


def test_tensorboard_log_writes_training_curves(tmp_path: Path) -> None:
    pytest.importorskip("tensorboard")
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    import frugalrl

    gym.register_envs(frugalrl)
    env = gym.make("frugalrl/ScalarLQG-v0", max_episode_steps=10)
    cfg = replace(THESIS_DDPG, learning_starts=20)
    train_ddpg(env, cfg, seed=0, total_timesteps=100, tensorboard_log=tmp_path)
    runs = [p for p in tmp_path.iterdir() if p.is_dir()]
    assert [p.name for p in runs] == ["DDPG_1"]
    acc = EventAccumulator(str(runs[0]))
    acc.Reload()
    tags = set(acc.Tags()["scalars"])
    assert {"rollout/ep_rew_mean", "train/actor_loss", "train/critic_loss"} <= tags
    assert all(e.value <= 0 for e in acc.Scalars("rollout/ep_rew_mean"))


def test_tensorboard_log_bad_folder(tmp_path: Path) -> None:
    a_file = tmp_path / "file"
    a_file.write_text("x")
    with pytest.raises(ConfigError, match="is a file"):
        make_ddpg(gym.make("Pendulum-v1"), TINY, seed=0, tensorboard_log=a_file)
