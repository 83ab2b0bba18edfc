"""Uniform-box test sets and the physics check on an env whose observation is its MuJoCo-style
state ``(qpos, qvel)``, set with ``set_state`` (no ``state`` attribute): a stand-in with known
linear dynamics, so no MuJoCo install is needed; and on InvertedPendulum-v5 when mujoco is there."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from frugalrl.data.types import Triplets
from frugalrl.errors import ParameterError
from frugalrl.models.testsets import simulator_mismatch, uniform_box_triplets
from frugalrl.transfer.entry import _box_bounds


class _SetStateEnv(gym.Env[np.ndarray, np.ndarray]):
    """qpos (1) and qvel (1), s' = s + dt·[qvel, gain·a]; unbounded observation space."""

    def __init__(self, gain: float = 1.0, obs_extra: int = 0) -> None:
        self.model = SimpleNamespace(nq=1, nv=1)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (2 + obs_extra,), np.float64)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.gain, self.extra = gain, obs_extra
        self.q = np.zeros(2)

    def set_state(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        self.q = np.concatenate([qpos, qvel]).astype(np.float64)

    def _get_obs(self) -> np.ndarray:
        return np.concatenate([self.q, np.zeros(self.extra)])

    def reset(self, *, seed: int | None = None, options: Any = None) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.q = np.zeros(2)
        return self._get_obs(), {}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]:
        pos, vel = self.q
        self.q = np.array([pos + 0.1 * vel, vel + 0.1 * self.gain * float(action[0])])
        return self._get_obs(), 0.0, False, False, {}


for _id, _kw in (
    ("FrugalTestSetState-v0", {}),
    ("FrugalTestSetStateWide-v0", {"obs_extra": 1}),
):
    if _id not in gym.registry:
        gym.register(_id, entry_point=_SetStateEnv, kwargs=_kw)


def test_uniform_box_steps_a_set_state_env_with_its_own_dynamics() -> None:
    box = uniform_box_triplets(
        300, rng=np.random.default_rng(0), env_id="FrugalTestSetState-v0", low=[-1, -2], high=[1, 2]
    )
    assert box.obs.min(axis=0) == pytest.approx([-1, -2], abs=0.05)
    assert box.obs.max(axis=0) == pytest.approx([1, 2], abs=0.05)
    expected = box.obs + 0.1 * np.column_stack([box.obs[:, 1], box.acts[:, 0]])
    np.testing.assert_allclose(box.next_obs, expected, atol=1e-6)


def test_physics_check_tells_a_changed_gain_apart_on_a_set_state_env() -> None:
    rng = np.random.default_rng(1)
    obs = rng.uniform(-1, 1, (100, 2))
    acts = rng.uniform(-1, 1, (100, 1)).astype(np.float32).astype(np.float64)
    nxt = obs + 0.1 * np.column_stack([obs[:, 1], 2.0 * acts[:, 0]])  # gain 2
    rows = Triplets(obs, acts, nxt)
    same = simulator_mismatch(rows, env_id="FrugalTestSetState-v0", env_kwargs={"gain": 2.0})
    other = simulator_mismatch(rows, env_id="FrugalTestSetState-v0")
    assert same < 1e-6 < 1e-2 < other


def test_a_set_state_env_whose_observation_is_not_its_state_is_refused() -> None:
    with pytest.raises(ParameterError, match="not its MuJoCo state"):
        uniform_box_triplets(
            5,
            rng=np.random.default_rng(0),
            env_id="FrugalTestSetStateWide-v0",
            low=[-1] * 3,
            high=[1] * 3,
        )


def test_unbounded_observation_space_needs_bounds() -> None:
    with pytest.raises(ParameterError, match="unbounded"):
        uniform_box_triplets(5, rng=np.random.default_rng(0), env_id="FrugalTestSetState-v0")


def test_transfer_box_uses_the_target_rows_range_for_an_unbounded_space() -> None:
    rows = Triplets(
        np.array([[0.0, -1.0], [2.0, 1.0]]), np.zeros((2, 1)), np.array([[3.0, 0.0]] * 2)
    )
    low, high, origin = _box_bounds("FrugalTestSetState-v0", {}, rows)
    assert low is not None and high is not None
    np.testing.assert_array_equal(low, [0.0, -1.0])
    np.testing.assert_array_equal(high, [3.0, 1.0])
    assert "range of the target rows" in origin
    assert _box_bounds("MountainCarContinuous-v0", {}, rows)[:2] == (None, None)


def test_inverted_pendulum_heavy_pole_is_told_apart_by_the_physics_check(tmp_path: Any) -> None:
    pytest.importorskip("mujoco")
    from pathlib import Path

    from frugalrl.data.collect import random_exploration_triplets

    xml = Path(gym.make("InvertedPendulum-v5").unwrapped.fullpath).read_text()  # type: ignore[attr-defined]
    heavy = tmp_path / "heavy.xml"
    heavy.write_text(xml.replace('name="cpole"', 'name="cpole" density="3000"'))
    env = gym.make("InvertedPendulum-v5", xml_file=str(heavy))
    rows = random_exploration_triplets(env, 100, rng=np.random.default_rng(0))
    kwargs = {"xml_file": str(heavy)}
    assert simulator_mismatch(rows, env_id="InvertedPendulum-v5", env_kwargs=kwargs) < 1e-6
    assert simulator_mismatch(rows, env_id="InvertedPendulum-v5") > 1e-2


def test_box_triplets_of_an_env_instance_equal_the_id_version() -> None:
    from frugalrl.models import box_triplets_of

    by_id = uniform_box_triplets(
        40, rng=np.random.default_rng(4), env_id="FrugalTestSetState-v0", low=[-1, -2], high=[1, 2]
    )
    env = gym.make("FrugalTestSetState-v0")
    mine = box_triplets_of(env, 40, rng=np.random.default_rng(4), low=[-1, -2], high=[1, 2])
    for name in ("obs", "acts", "next_obs"):
        np.testing.assert_array_equal(getattr(by_id, name), getattr(mine, name))
    with pytest.raises(ParameterError, match="unbounded"):
        box_triplets_of(env, 5, rng=np.random.default_rng(0))


def test_step_from_states_steps_each_row_and_refuses_bad_shapes() -> None:
    from frugalrl.models import step_from_states

    env = gym.make("FrugalTestSetState-v0", gain=2.0)
    env.reset(seed=0)
    obs = np.array([[0.0, 1.0], [1.0, -1.0]])
    rows = step_from_states(env, obs, np.array([[0.5], [-1.0]]))
    np.testing.assert_allclose(rows.next_obs, [[0.1, 1.1], [0.9, -1.2]])
    with pytest.raises(ParameterError, match="arrays"):
        step_from_states(env, obs, np.zeros(2))


def test_inverted_pendulum_task_matches_the_real_env() -> None:
    pytest.importorskip("mujoco")
    from frugalrl.models import task_for

    task = task_for("InvertedPendulum-v5")
    assert task.objective == "InvertedPendulum-v5 reward" and not task.terminates
    env = gym.make("InvertedPendulum-v5")
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    seen_end = False
    for _ in range(200):
        a = rng.uniform(-3.0, 3.0, size=1)
        nxt, r, terminated, _, _ = env.step(a.astype(np.float32))
        want = task.terminated(np.asarray(nxt, dtype=np.float64).reshape(1, -1))
        assert bool(want[0]) == terminated
        got = task.reward(obs.reshape(1, -1), a.reshape(1, -1), nxt.reshape(1, -1), want)
        assert float(got[0]) == float(r)
        obs = nxt
        if terminated:
            seen_end = True
            obs, _ = env.reset(seed=int(rng.integers(100)))
    assert seen_end  # the random forces did topple the pole at least once
    starts = task.initial_state(np.random.default_rng(1), 500)
    assert starts.shape == (500, 4) and np.all(np.abs(starts) <= 0.01)
