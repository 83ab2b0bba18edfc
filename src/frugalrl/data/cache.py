"""The dataset cache: random-exploration triplets generated once and reused (thesis §4.3.2).

:func:`exploration_triplets` draws uniform random actions from the env's own initial states
(:func:`frugalrl.data.random_exploration_triplets`) and stores the result as ``.npz`` under
:func:`cache_dir`, keyed by env id, size, seed and episode length, written atomically; a corrupt
or mismatched cache file gives a :class:`CacheWarning` and is recomputed. Discrete actions are
encoded as floats (:mod:`frugalrl.data.actions`).
"""

from __future__ import annotations

import os
import warnings
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from frugalrl.data.actions import encode_discrete_actions
from frugalrl.data.collect import random_exploration_triplets
from frugalrl.data.io import load_npz, save_npz
from frugalrl.data.types import Triplets
from frugalrl.envs.ids import make_env
from frugalrl.errors import ConfigError, DataFormatError

__all__ = [
    "CACHE_ENV_VAR",
    "DATASET_CACHE_VERSION",
    "CacheWarning",
    "cache_dir",
    "cache_path",
    "exploration_triplets",
]

CACHE_ENV_VAR = "FRUGALRL_CACHE"
"""Environment variable naming the cache folder (default ``$XDG_CACHE_HOME/frugalrl`` or
``~/.cache/frugalrl``)."""
DATASET_CACHE_VERSION = 1
"""Bumped whenever the way cached datasets are generated changes (old files are then ignored)."""


class CacheWarning(UserWarning):
    """A cached dataset was unreadable or did not match its key and is being recomputed."""


def _check_count(name: str, value: object, *, minimum: int = 1) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")


def cache_dir() -> Path:
    """The cache folder: ``$FRUGALRL_CACHE``, else ``$XDG_CACHE_HOME/frugalrl``, else
    ``~/.cache/frugalrl``."""
    explicit = os.environ.get(CACHE_ENV_VAR)
    if explicit:
        return Path(explicit).expanduser()
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg).expanduser() if xdg else Path.home() / ".cache"
    return base / "frugalrl"


def _cache_key(env_id: str, n: int, seed: int, episode_length: int | None) -> dict[str, Any]:
    return {
        "generator": "frugalrl.random_exploration_triplets",
        "cache_version": DATASET_CACHE_VERSION,
        "env_id": env_id,
        "n": int(n),
        "seed": int(seed),
        "episode_length": episode_length,
        "gymnasium_version": gym.__version__,
    }


def cache_path(env_id: str, n: int, seed: int, *, episode_length: int | None = None) -> Path:
    """Where :func:`exploration_triplets` caches a dataset."""
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in env_id)
    ep = "env" if episode_length is None else str(int(episode_length))
    name = f"{safe}__n{int(n)}__seed{int(seed)}__ep{ep}__v{DATASET_CACHE_VERSION}.npz"
    return cache_dir() / "datasets" / name


def _encode_actions(env: gym.Env[Any, Any], raw: Triplets) -> Triplets:
    space = env.action_space
    if isinstance(space, gym.spaces.Discrete):
        # Index → float code (2 actions: ±1, else one-hot), frugalrl.data.actions.
        acts = encode_discrete_actions(raw.acts - float(space.start), int(space.n))
        return Triplets(raw.obs, acts, raw.next_obs)
    return raw


def exploration_triplets(
    env_id: str,
    n: int,
    seed: int,
    *,
    episode_length: int | None = None,
    use_cache: bool = True,
) -> Triplets:
    """``n`` random-exploration triplets of ``env_id`` in real units (thesis §4.3.2), with
    discrete actions encoded as floats (two actions: ``-1``/``+1``).

    Deterministic in ``(env_id, n, seed, episode_length)``. With ``use_cache`` the dataset is read
    from :func:`cache_path` if present and valid, else generated and written there atomically; an
    unreadable or mismatched file gives a :class:`CacheWarning` and is regenerated.
    """
    _check_count("n", n)
    key = _cache_key(env_id, n, seed, episode_length)
    path = cache_path(env_id, n, seed, episode_length=episode_length)
    if use_cache and path.exists():
        try:
            loaded = load_npz(path, kind="triplets")
            if loaded.metadata != key or not isinstance(loaded.data, Triplets):
                raise DataFormatError(f"{path} was written for another dataset")
            if len(loaded.data) != n:
                raise DataFormatError(f"{path} holds {len(loaded.data)} rows, expected {n}")
            return loaded.data
        except DataFormatError as exc:
            warnings.warn(
                f"cached dataset {path} is unusable ({exc}); regenerating it",
                CacheWarning,
                stacklevel=2,
            )
    env = make_env(env_id)
    try:
        raw = random_exploration_triplets(
            env, n, rng=np.random.default_rng(seed), episode_length=episode_length
        )
        data = _encode_actions(env, raw)
    finally:
        env.close()
    if use_cache:
        try:
            save_npz(path, data, metadata=key)
        except OSError as exc:  # a read-only cache must not stop the experiment
            warnings.warn(
                f"cannot write the dataset cache {path}: {exc}", CacheWarning, stacklevel=2
            )
    return data
