"""Round trips through Farama Minari (optional extra) and the errors of frugalrl.data.minari_io."""

from __future__ import annotations

import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from frugalrl.data import (
    MissingDependencyError,
    Trajectories,
    Transitions,
    collect,
    from_minari,
    to_minari,
)
from frugalrl.errors import DataFormatError, EmptyDataError, FrugalError, ParameterError, ShapeError

pytestmark = [
    pytest.mark.filterwarnings("ignore:.*is set to None:UserWarning"),
    pytest.mark.filterwarnings("ignore:env_spec is None:UserWarning"),
]


@pytest.fixture
def minari_root(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    pytest.importorskip("minari", reason="the optional 'minari' extra is not installed")
    pytest.importorskip("h5py", reason="minari's hdf5 storage (minari[hdf5]) is not installed")
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    return tmp_path


def _assert_same(a: Trajectories, b: Trajectories) -> None:
    np.testing.assert_array_equal(a.lengths, b.lengths)
    for x, y in zip(a, b, strict=True):
        for k in ("obs", "acts", "rews", "next_obs", "terminated", "truncated"):
            np.testing.assert_array_equal(getattr(x, k), getattr(y, k), err_msg=k)


@pytest.mark.parametrize("env_id", ["Pendulum-v1", "CartPole-v1"])
def test_round_trip(minari_root: Path, env_id: str) -> None:
    env = gym.make(env_id)
    trajs = collect(env, n_steps=60, rng=np.random.default_rng(0), max_episode_steps=25)
    ds_id = f"frugaltest/{env_id.split('-')[0].lower()}-v0"
    ds = to_minari(trajs, ds_id, env=env, algorithm_name="random", author="tests")
    assert ds.total_episodes == len(trajs) and ds.total_steps == 60
    assert (minari_root / "frugaltest").is_dir()  # written under MINARI_DATASETS_PATH
    # observations/actions of these envs are float32/int: stored values survive exactly
    _assert_same(from_minari(ds_id), trajs)
    _assert_same(from_minari(ds), trajs)


def test_spaces_without_env(minari_root: Path) -> None:
    obs_space = gym.spaces.Box(-10.0, 10.0, (2,), np.float64)
    act_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float64)
    rng = np.random.default_rng(1)
    x = rng.uniform(-1, 1, (6, 2))
    ep = Transitions(
        x[:-1],
        rng.uniform(-1, 1, 5),
        rng.normal(size=5),
        x[1:],
        np.zeros(5, bool),
        np.r_[np.zeros(4, bool), True],
    )
    trajs = Trajectories((ep,))
    to_minari(trajs, "frugaltest/plain-v0", observation_space=obs_space, action_space=act_space)
    _assert_same(from_minari("frugaltest/plain-v0"), trajs)  # float64 spaces: exact


def test_export_errors(minari_root: Path) -> None:
    env = gym.make("Pendulum-v1")
    trajs = collect(env, n_steps=10, rng=np.random.default_rng(0))
    with pytest.raises(EmptyDataError, match="no episodes"):
        to_minari(Trajectories(()), "frugaltest/empty-v0", env=env)
    with pytest.raises(ParameterError, match="give env, or both"):
        to_minari(trajs, "frugaltest/nospace-v0")
    with pytest.raises(ShapeError, match="dimensions"):
        to_minari(trajs, "frugaltest/dims-v0", env=gym.make("CartPole-v1"))
    with pytest.raises(ParameterError, match="Malformed dataset ID"):
        to_minari(trajs, "no version here", env=env)
    ep = trajs.episodes[0]
    broken = Transitions(ep.obs, ep.acts, ep.rews, ep.next_obs[::-1], ep.terminated, ep.truncated)
    with pytest.raises(DataFormatError, match="not contiguous"):
        to_minari(Trajectories((broken,)), "frugaltest/broken-v0", env=env)
    to_minari(trajs, "frugaltest/once-v0", env=env)
    with pytest.raises(ParameterError, match="already exists"):
        to_minari(trajs, "frugaltest/once-v0", env=env)
    with pytest.raises(ParameterError, match="data_format"):
        to_minari(trajs, "frugaltest/fmt-v0", env=env, data_format="csv")


def test_import_missing_dataset(minari_root: Path) -> None:
    with pytest.raises(DataFormatError, match="not found locally"):
        from_minari("frugaltest/absent-v0")


def test_missing_minari_gives_install_hint(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "minari", None)  # makes `import minari` fail
    trajs = Trajectories(())
    with pytest.raises(MissingDependencyError, match=r"pip install 'frugalrl\[minari\]'"):
        from_minari("x/y-v0")
    with pytest.raises(FrugalError, match=r"frugalrl\[minari\]"):
        to_minari(trajs, "x/y-v0", env=None)
    assert issubclass(MissingDependencyError, ImportError)


def test_missing_storage_backend(minari_root: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setitem(sys.modules, "h5py", None)
    trajs = collect(gym.make("Pendulum-v1"), n_steps=5, rng=np.random.default_rng(0))
    with pytest.raises(MissingDependencyError, match="h5py"):
        to_minari(trajs, "frugaltest/nobackend-v0", env=gym.make("Pendulum-v1"))
    assert not (minari_root / "frugaltest" / "nobackend-v0").exists()
