"""Reward features of an LQG model, usable as a frugalrl feature map (thesis §3.4.3).

:func:`lqg_reward_features` builds ``φ = [r₀, Q_x̄^{π^E}]`` for the LQG ``x' = Ax + Bu`` with
costs ``Q``, ``R``. The feature registry names it ``lqg_reward``
(:func:`frugalrl.features.make_features`), and a TOML file may name it by its import path
``"frugalrl.irl.lqg_features:lqg_reward_features"`` (or the older
``"frugalrl.irl.entry:lqg_reward_features"``; both are trusted, see
:data:`frugalrl.features.registry.TRUSTED_IMPORTS`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.envs.lqg import LQGSystem
from frugalrl.irl.features import QuadraticFormFeatures
from frugalrl.irl.lqg_settings import QFeaturePolicy, expert_and_features

__all__ = ["LQGRewardFeatures", "lqg_reward_features"]


@dataclass(frozen=True, eq=False)
class LQGRewardFeatures(QuadraticFormFeatures):
    """:class:`~frugalrl.irl.QuadraticFormFeatures` usable as a frugalrl feature map (it has
    ``out_dim``), so a TOML file can name it through :func:`lqg_reward_features`."""

    def out_dim(self, *part_dims: int) -> int:
        """Number of features, whatever the inputs."""
        return self.dim


def lqg_reward_features(
    *,
    A: Any,
    B: Any,
    Q: Any,
    R: Any,
    goal: Any = 0.0,
    gamma_expert: float = 0.9,
    q_feature_gamma: float | None = None,
    q_feature_policy: QFeaturePolicy = "shifted_expert",
) -> LQGRewardFeatures:
    """``φ = [r₀, Q_x̄^{π^E}]`` (§3.4.3) of the LQG ``x' = Ax + Bu`` with costs ``Q``, ``R``:
    ``r₀ = -xᵀQx - uᵀRu`` and the exact Q-function of the expert of the problem shifted to
    ``goal`` (:func:`frugalrl.irl.expert_and_features`). Scalars are read as 1 × 1 matrices.
    Name it in a TOML file as ``name = "lqg_reward"`` or
    ``name = "frugalrl.irl.lqg_features:lqg_reward_features"``."""

    def mat(name: str, v: Any) -> FloatArray:
        arr = as_float_array(name, v, ndim=(0, 1, 2))
        return arr.reshape(1, 1) if arr.ndim == 0 else np.atleast_2d(arr)

    system = LQGSystem(mat("A", A), mat("B", B), mat("Q", Q), mat("R", R))
    _, phi, _ = expert_and_features(
        system,
        np.atleast_1d(np.asarray(goal, dtype=np.float64)),
        gamma_expert=gamma_expert,
        q_feature_gamma=q_feature_gamma,
        q_feature_policy=q_feature_policy,
    )
    return LQGRewardFeatures(phi.matrices, phi.state_dim, phi.names)
