"""The user's own target data, loaded and split for model fitting (``frugalrl transfer``,
``frugalrl control``; SPEC §6, §8).

- :func:`load_domain`: a dataset (a frugalrl ``.npz`` written by :func:`frugalrl.data.save_npz`,
  or a Minari dataset id as ``minari:ID``) as triplets, with its saved normalizer, episode
  lengths and metadata ``env_id``;
- :func:`split_target`: train / validation / test rows by episode
  (:func:`~frugalrl.models.recommend.split_by_episode`), normalized with the saved normalizer or a
  z-score fitted on the training split only.

Files and normalizers: a file with a saved :class:`~frugalrl.data.TripletNormalizer` is taken to
hold data already normalized by it (what ``save_npz(path, norm.transform(x), normalizer=norm)``
writes), unless its metadata says ``"normalized": false``, in which case the normalizer is applied.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from frugalrl.data.io import load_npz
from frugalrl.data.normalize import TripletNormalizer
from frugalrl.data.types import Trajectories, Transitions, Triplets
from frugalrl.envs.ids import check_env_id
from frugalrl.errors import DataFormatError, EmptyDataError, ParameterError, ShapeError
from frugalrl.models.recommend import Split, split_by_episode

__all__ = [
    "MINARI_PREFIX",
    "Domain",
    "TargetSplit",
    "episode_lengths",
    "load_domain",
    "split_target",
]

MINARI_PREFIX = "minari:"
"""Prefix of a Minari dataset id given as a dataset (``--source`` / ``--target`` / ``--data``)."""

PathLike = str | os.PathLike[str]


@dataclass(frozen=True, eq=False)
class Domain:
    """One loaded, normalized domain dataset."""

    name: str
    """Short name (file stem or Minari id), unique among the inputs."""
    origin: str
    """What the user passed (path or ``minari:ID``)."""
    triplets: Triplets
    """Normalized triplets."""
    normalizer: TripletNormalizer | None
    """The normalizer saved with the data (None: to be fitted)."""
    episode_lengths: tuple[int, ...] | None = None
    """Rows per episode, in order, where the data mark episodes (None: unknown)."""
    env_id: str | None = None
    """The Gymnasium env the data come from, if the metadata name it (``"env_id"``)."""
    env_kwargs: Mapping[str, Any] | None = None
    """Keyword arguments of ``gymnasium.make(env_id, ...)`` for the data's physics, if the
    metadata give them (``"env_kwargs"``: a table of numbers, strings and booleans)."""


def _as_triplets(data: object, where: str) -> Triplets:
    if isinstance(data, Triplets):
        return data
    if isinstance(data, Transitions):
        return data.triplets()
    if isinstance(data, Trajectories):
        if len(data) == 0:
            raise EmptyDataError(f"{where} holds no episodes; it needs at least one triplet")
        return data.flatten().triplets()
    raise DataFormatError(f"{where} holds {type(data).__name__}, not a frugalrl dataset")


def episode_lengths(data: object) -> tuple[int, ...] | None:
    """Rows per episode: from Trajectories, or from the episode-end flags of Transitions."""
    if isinstance(data, Trajectories):
        return tuple(len(e) for e in data.episodes) or None
    if isinstance(data, Transitions) and len(data):
        ends = np.flatnonzero(np.asarray(data.terminated) | np.asarray(data.truncated))
        if ends.size == 0 or ends[-1] != len(data) - 1:
            ends = np.append(ends, len(data) - 1)
        return tuple(int(x) for x in np.diff(np.concatenate([[-1], ends])))
    return None


def _name_of(spec: str) -> str:
    raw = spec[len(MINARI_PREFIX) :] if spec.startswith(MINARI_PREFIX) else Path(spec).stem
    safe = "".join(c if c.isalnum() or c in "-_." else "-" for c in raw).strip("-.")
    return safe or "dataset"


def load_domain(spec: PathLike, *, role: str, allow_import: bool = False) -> Domain:
    """Load a dataset as (possibly normalized) triplets: an ``.npz`` path, or ``minari:ID``.

    ``role`` ("source 1", "target", ...) names the dataset in error messages. Raises
    :class:`DataFormatError` for unreadable files, :class:`EmptyDataError` for datasets without
    rows, :class:`ShapeError` for a saved normalizer of other dimensions than the data.
    """
    text = os.fspath(spec)
    where = f"the {role} dataset {text!r}"
    normalizer: TripletNormalizer | None = None
    env_id: str | None = None
    env_kwargs: dict[str, Any] | None = None
    if text.startswith(MINARI_PREFIX):
        from frugalrl.data.minari_io import from_minari

        dataset_id = text[len(MINARI_PREFIX) :]
        if not dataset_id:
            raise ParameterError(f"{where}: give a Minari dataset id after {MINARI_PREFIX!r}")
        minari_data = from_minari(dataset_id)
        triplets = _as_triplets(minari_data, where)
        lengths = episode_lengths(minari_data)
    else:
        loaded = load_npz(text)
        triplets = _as_triplets(loaded.data, where)
        lengths = episode_lengths(loaded.data)
        env_kwargs = _env_kwargs(loaded.metadata.get("env_kwargs"), where)
        meta_env = loaded.metadata.get("env_id")
        if meta_env is not None:
            # The id is made into an env later (the uniform-box test set): an unregistered or
            # "module:Env" id would import code, so it is refused here, before anything runs.
            env_id = check_env_id(
                meta_env, allow_import=allow_import, what=f"{where}: its metadata env_id"
            )
        norm = loaded.normalizer
        if norm is not None:
            if not isinstance(norm, TripletNormalizer):
                raise DataFormatError(
                    f"{where} carries a {type(norm).__name__}; a triplet dataset needs a "
                    "TripletNormalizer (one for states, one for actions) or none"
                )
            if norm.obs.dim != triplets.obs_dim or norm.acts.dim != triplets.act_dim:
                raise ShapeError(
                    f"{where}: its saved normalizer is for states of dimension {norm.obs.dim} and "
                    f"actions of dimension {norm.acts.dim}, but the data has "
                    f"{triplets.obs_dim} and {triplets.act_dim}; save the data with the "
                    "normalizer fitted on it"
                )
            if loaded.metadata.get("normalized") is False:
                triplets = norm.transform(triplets)
            normalizer = norm
    if len(triplets) == 0:
        raise EmptyDataError(f"{where} has no rows; it needs at least one triplet")
    return Domain(_name_of(text), text, triplets, normalizer, lengths, env_id, env_kwargs)


def _env_kwargs(raw: object, where: str) -> dict[str, Any] | None:
    """The metadata ``env_kwargs``: None, or a table of scalar keyword arguments."""
    if raw is None:
        return None
    if not isinstance(raw, dict) or not all(
        isinstance(k, str) and k.isidentifier() and isinstance(v, int | float | str | bool)
        for k, v in raw.items()
    ):
        raise DataFormatError(
            f"{where}: its metadata env_kwargs must be a table of keyword arguments with "
            f"number, string or boolean values, got {raw!r}"
        )
    return {str(k): v for k, v in raw.items()}


@dataclass(frozen=True, eq=False)
class TargetSplit:
    """A target dataset split by episode, every part normalized by :attr:`normalizer`."""

    split: Split
    """The row indices of the three parts."""
    train: Triplets
    """Normalized training rows (model fitting)."""
    val: Triplets
    """Normalized validation rows (model choice only)."""
    test: Triplets
    """Normalized held-out rows (reported, never used to choose)."""
    normalizer: TripletNormalizer
    """The saved normalizer, or a z-score fitted on the training rows."""
    normalizer_source: str
    """Where :attr:`normalizer` comes from, for reports."""


def split_target(
    domain: Domain, held_out_fraction: float, *, rng: np.random.Generator
) -> TargetSplit:
    """Split ``domain``'s rows into training, validation and test parts by episode
    (``held_out_fraction`` for the test, a quarter of the rest for validation;
    :func:`~frugalrl.models.recommend.split_by_episode`) and normalize them: with the normalizer
    saved with the data, else a z-score fitted on the training rows only."""
    data = domain.triplets
    split = split_by_episode(len(data), domain.episode_lengths, held_out_fraction, rng=rng)
    parts: Sequence[Triplets] = (data[split.train], data[split.val], data[split.test])
    if domain.normalizer is not None:
        norm, source = domain.normalizer, "saved with the data"
    else:
        norm = TripletNormalizer.from_data(parts[0], kind="zscore")
        source = "z-score fitted on the target training split"
        parts = [norm.transform(x) for x in parts]
    return TargetSplit(split, parts[0], parts[1], parts[2], norm, source)
