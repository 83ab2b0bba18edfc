"""Import and export of Farama Minari offline-RL datasets (SPEC §2), behind the ``minari`` extra.

Users bring their own offline data as Minari datasets (:func:`from_minari`) and can publish
frugalrl-collected data as Minari datasets (:func:`to_minari`).

Requirements: ``pip install 'frugalrl[minari]'``, i.e. ``minari`` (tested with 0.5.4) with a
storage backend: ``h5py`` for the default ``"hdf5"`` format (``minari[hdf5]``), ``pyarrow`` for
``"arrow"``. Export builds Minari ``EpisodeBuffer`` objects directly and calls
``minari.create_dataset_from_buffers``, which does **not** need jax (only Minari's step-by-step
``DataCollector`` wrapper does, via ``minari[create]``).

Minari keeps datasets in its root folder, ``$MINARI_DATASETS_PATH`` or ``~/.minari/datasets``.
Minari writes its own files; if the export fails half-way, the partial dataset folder is removed.

Encoding: Minari stores, per episode, ``n + 1`` observations and ``n`` actions in the env's space
dtype. Exported episodes must therefore be contiguous (``next_obs[t] == obs[t+1]``, true of
anything :func:`frugalrl.data.collect` returns) and values are cast to the space dtype (e.g.
float32 for Gymnasium's classic-control envs). On import, ``obs = observations[:-1]``,
``next_obs = observations[1:]``; Box values are flattened, Discrete values become one float column
holding the index (as in :mod:`frugalrl.data.collect`).
"""

from __future__ import annotations

import contextlib
import importlib
import os
import shutil
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np
from gymnasium import spaces

from frugalrl.data.collect import _Codec
from frugalrl.data.types import Trajectories, Transitions
from frugalrl.errors import DataFormatError, EmptyDataError, FrugalError, ParameterError, ShapeError

__all__ = ["MissingDependencyError", "from_minari", "to_minari"]

_INSTALL_HINT = "install it with: pip install 'frugalrl[minari]'"
_BACKENDS = {"hdf5": "h5py", "arrow": "pyarrow", "parquet": "pyarrow"}


class MissingDependencyError(FrugalError, ImportError):
    """An optional dependency needed by the called function is not installed."""


def _import_minari() -> ModuleType:
    try:
        return importlib.import_module("minari")
    except ImportError as exc:
        raise MissingDependencyError(
            f"Minari support needs the optional package 'minari' ({exc}); {_INSTALL_HINT}"
        ) from None


def _check_backend(data_format: str | None) -> None:
    fmt = "hdf5" if data_format is None else data_format
    if fmt not in _BACKENDS:
        raise ParameterError(f"data_format must be one of {sorted(_BACKENDS)} or None, got {fmt!r}")
    try:
        importlib.import_module(_BACKENDS[fmt])
    except ImportError:
        raise MissingDependencyError(
            f"Minari's {fmt!r} storage needs the package {_BACKENDS[fmt]!r}; {_INSTALL_HINT} "
            f"(or pip install 'minari[{fmt if fmt == 'hdf5' else 'arrow'}]')"
        ) from None


def _episode_buffer(
    minari_mod: ModuleType, i: int, ep: Transitions, obs_c: _Codec, act_c: _Codec
) -> Any:
    if len(ep) == 0:
        raise EmptyDataError(f"episode {i} has no steps; Minari episodes need at least one")
    if not np.array_equal(ep.next_obs[:-1], ep.obs[1:]):
        t = int(np.flatnonzero(np.any(ep.next_obs[:-1] != ep.obs[1:], axis=1))[0])
        raise DataFormatError(
            f"episode {i} is not contiguous: next_obs[{t}] != obs[{t + 1}]; Minari stores one "
            "observation sequence per episode, so split the data into contiguous episodes"
        )
    observations = np.vstack([ep.obs, ep.next_obs[-1:]])
    buffer_cls = importlib.import_module("minari.data_collector.episode_buffer").EpisodeBuffer
    return buffer_cls(
        id=i,
        observations=_to_space(observations, obs_c),
        actions=_to_space(ep.acts, act_c),
        rewards=ep.rews.tolist(),
        terminations=ep.terminated.tolist(),
        truncations=ep.truncated.tolist(),
    )


def _to_space(rows: np.ndarray[Any, Any], codec: _Codec) -> np.ndarray[Any, Any]:
    s = codec.space
    if isinstance(s, spaces.Discrete):
        return rows[:, 0].astype(np.int64)
    dtype = np.float64 if s.dtype is None else s.dtype
    return rows.reshape((rows.shape[0], *(s.shape or ()))).astype(dtype)


def to_minari(
    trajectories: Trajectories,
    dataset_id: str,
    *,
    env: Any = None,
    observation_space: spaces.Space[Any] | None = None,
    action_space: spaces.Space[Any] | None = None,
    algorithm_name: str | None = None,
    author: str | None = None,
    author_email: str | None = None,
    code_permalink: str | None = None,
    description: str | None = None,
    data_format: str | None = None,
) -> Any:
    """Write ``trajectories`` as the Minari dataset ``dataset_id`` (``namespace/name-v0``).

    ``env`` (a ``gymnasium.Env``, env id or ``EnvSpec``) is recorded so that users can recover the
    environment; spaces default to the env's, and are required without an env. The other keyword
    arguments are Minari metadata (Minari warns when author, description, … are missing).
    Returns the created ``minari.MinariDataset``.
    """
    minari_mod = _import_minari()
    _check_backend(data_format)
    if not isinstance(trajectories, Trajectories):
        raise ParameterError(f"to_minari needs Trajectories, got {type(trajectories).__name__}")
    if len(trajectories) == 0:
        raise EmptyDataError("there are no episodes to export")
    if env is not None:
        import gymnasium as gym

        env_obj = gym.make(env) if isinstance(env, str | gym.envs.registration.EnvSpec) else env
        observation_space = observation_space or env_obj.observation_space
        action_space = action_space or env_obj.action_space
    if observation_space is None or action_space is None:
        raise ParameterError("give env, or both observation_space and action_space")
    obs_c = _Codec.of(observation_space, "observation")
    act_c = _Codec.of(action_space, "action")
    ep0 = trajectories.episodes[0]
    if (ep0.obs_dim, ep0.act_dim) != (obs_c.dim, act_c.dim):
        raise ShapeError(
            f"the data has (obs, act) dimensions {(ep0.obs_dim, ep0.act_dim)} but the spaces "
            f"need {(obs_c.dim, act_c.dim)}"
        )
    buffers = [
        _episode_buffer(minari_mod, i, ep, obs_c, act_c) for i, ep in enumerate(trajectories)
    ]
    try:
        importlib.import_module("minari.dataset.minari_dataset").parse_dataset_id(dataset_id)
    except ValueError as exc:
        raise ParameterError(str(exc)) from None
    root = importlib.import_module("minari.storage.datasets_root_dir")
    path = Path(root.get_dataset_path(dataset_id))
    if path.exists():
        raise ParameterError(
            f"a Minari dataset {dataset_id!r} already exists at {path}; choose another id or "
            "version, or delete it with minari.delete_dataset"
        )
    try:
        return minari_mod.create_dataset_from_buffers(
            dataset_id,
            buffers,
            env=env,
            algorithm_name=algorithm_name,
            author=author,
            author_email=author_email,
            code_permalink=code_permalink,
            action_space=action_space,
            observation_space=observation_space,
            description=description,
            data_format=data_format,
        )
    except BaseException:
        with contextlib.suppress(OSError):
            shutil.rmtree(path)
        raise


def _minari_root() -> Path:
    """Minari's dataset folder, computed as Minari does but without creating it."""
    env_root = os.environ.get("MINARI_DATASETS_PATH")
    return Path(env_root) if env_root else Path.home() / ".minari" / "datasets"


def _local_ids(minari_mod: ModuleType, root: Path) -> list[str]:
    if not root.is_dir():
        return []
    try:
        return sorted(minari_mod.list_local_datasets())
    except Exception:  # a damaged root must not hide the real message
        return []


def _load_local(minari_mod: ModuleType, dataset_id: str) -> Any:
    """``minari.load_dataset(dataset_id)`` of a local dataset, with messages a CLI user can act
    on (Minari's own says "use download=True", which ``--source minari:ID`` cannot set)."""
    root = _minari_root()
    path = root / dataset_id
    if (
        not dataset_id.strip()
        or not dataset_id.isprintable()
        or ".." in Path(dataset_id).parts
        or Path(dataset_id).is_absolute()
    ):
        raise ParameterError(
            f"{dataset_id!r} is not a Minari dataset id; ids look like 'namespace/name-v0', "
            "e.g. 'mujoco/pusher/expert-v0'"
        )
    if not (path / "data").is_dir():
        local = _local_ids(minari_mod, root)
        raise DataFormatError(
            f"the Minari dataset {dataset_id!r} is not found locally (Minari folder {root}); "
            f"download it first with `minari download {dataset_id}` (or "
            f"minari.download_dataset({dataset_id!r}) in Python), or set MINARI_DATASETS_PATH "
            f"to the folder that holds it; local datasets: {local or 'none'}"
        )
    try:
        return minari_mod.load_dataset(dataset_id)
    except ImportError as exc:
        raise MissingDependencyError(f"{exc}; {_INSTALL_HINT}") from None
    except (OSError, ValueError, KeyError, TypeError) as exc:
        text = " ".join(str(exc).split())[:300]
        raise DataFormatError(
            f"the local Minari dataset {dataset_id!r} at {path} cannot be read "
            f"({type(exc).__name__}: {text}); delete it and download it again"
        ) from None


def from_minari(dataset: Any) -> Trajectories:
    """Load a Minari dataset — an id of a dataset in the local Minari root, or a
    ``minari.MinariDataset`` — as :class:`Trajectories` (one episode per Minari episode)."""
    minari_mod = _import_minari()
    if isinstance(dataset, str):
        ds = _load_local(minari_mod, dataset)
    elif hasattr(dataset, "spec") and hasattr(dataset, "iterate_episodes"):
        ds = dataset
    else:
        raise ParameterError(
            f"from_minari takes a Minari dataset id or a minari.MinariDataset, got "
            f"{type(dataset).__name__}"
        )
    try:
        obs_c = _Codec.of(ds.spec.observation_space, "observation")
        act_c = _Codec.of(ds.spec.action_space, "action")
    except ParameterError as exc:
        raise DataFormatError(f"cannot import this Minari dataset: {exc}") from None
    episodes = []
    for ep in ds.iterate_episodes():
        o = np.asarray(ep.observations, dtype=np.float64)
        n = len(ep.rewards)
        o = o.reshape(o.shape[0], -1)
        if o.shape[0] != n + 1:
            raise DataFormatError(
                f"Minari episode {ep.id} has {o.shape[0]} observations for {n} steps, "
                f"expected {n + 1}"
            )
        try:
            episodes.append(
                Transitions(
                    o[:-1],
                    np.asarray(ep.actions, dtype=np.float64).reshape(n, -1),
                    np.asarray(ep.rewards, dtype=np.float64),
                    o[1:],
                    np.asarray(ep.terminations, dtype=bool),
                    np.asarray(ep.truncations, dtype=bool),
                )
            )
        except FrugalError as exc:
            raise DataFormatError(f"Minari episode {ep.id} holds invalid data: {exc}") from exc
    if episodes and (episodes[0].obs_dim, episodes[0].act_dim) != (obs_c.dim, act_c.dim):
        raise DataFormatError("the Minari episodes do not match the dataset's spaces")
    return Trajectories(tuple(episodes))
