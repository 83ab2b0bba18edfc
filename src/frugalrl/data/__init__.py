"""Datasets (SPEC §2): validated types, collection from Gymnasium envs, normalization, storage.

- Types: :class:`Transitions`, :class:`Trajectories`, :class:`Triplets` (thesis §4.3's unit).
- Collection: :func:`collect` (any env, any policy, optional Gaussian action noise) and
  :func:`random_exploration_triplets` (the random-exploration datasets of thesis §4.3.2).
- Normalization: :class:`MinMaxNormalizer`, :class:`ZScoreNormalizer`, :class:`TripletNormalizer`.
- Storage: :func:`save_npz` / :func:`load_npz` (no pickle), and Minari import/export
  (:func:`to_minari` / :func:`from_minari`, optional ``minari`` extra).
- Discrete actions as floats: :func:`encode_discrete_actions` / :func:`decode_discrete_actions`.
- The dataset cache: :func:`exploration_triplets` (random-exploration triplets generated once,
  stored under :func:`cache_dir`, :mod:`frugalrl.data.cache`).
"""

from __future__ import annotations

from frugalrl.data.actions import (
    decode_discrete_actions,
    encode_discrete_actions,
    encoded_action_dim,
)
from frugalrl.data.cache import CacheWarning, cache_dir, cache_path, exploration_triplets
from frugalrl.data.collect import Policy, SupportsPredict, collect, random_exploration_triplets
from frugalrl.data.io import FORMAT_VERSION, LoadedDataset, load_npz, save_npz
from frugalrl.data.minari_io import MissingDependencyError, from_minari, to_minari
from frugalrl.data.normalize import (
    MinMaxNormalizer,
    Normalizer,
    TripletNormalizer,
    ZScoreNormalizer,
    normalizer_from_dict,
)
from frugalrl.data.types import Trajectories, Transitions, Triplets

__all__ = [
    "FORMAT_VERSION",
    "CacheWarning",
    "LoadedDataset",
    "MinMaxNormalizer",
    "MissingDependencyError",
    "Normalizer",
    "Policy",
    "SupportsPredict",
    "Trajectories",
    "Transitions",
    "TripletNormalizer",
    "Triplets",
    "ZScoreNormalizer",
    "cache_dir",
    "cache_path",
    "collect",
    "decode_discrete_actions",
    "encode_discrete_actions",
    "encoded_action_dim",
    "exploration_triplets",
    "from_minari",
    "load_npz",
    "normalizer_from_dict",
    "random_exploration_triplets",
    "save_npz",
    "to_minari",
]
