"""Reward replacement as a Gymnasium wrapper (SPEC §1: reward variants are wrappers, not copies).

The learned rewards of sample-aware IRL (thesis §3.4, e.g. ``r_θ = θᵀφ`` in 3.62-3.64) and the
Mountain Car reward variants (3.65)-(3.66) are applied to an unchanged environment through
:class:`RewardFunctionWrapper`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError

__all__ = ["BatchRewardFn", "RewardFunctionWrapper"]

BatchRewardFn = Callable[[FloatArray, FloatArray, FloatArray], ArrayLike]
"""A batched reward ``r(obs, action, next_obs)``: (N, d_obs), (N, d_act), (N, d_obs) float64
arrays to N rewards, shape (N,) (a scalar is accepted for N = 1)."""


def _row(x: Any) -> FloatArray:
    return np.asarray(x, dtype=np.float64).reshape(1, -1)


class RewardFunctionWrapper(gym.Wrapper[Any, Any, Any, Any], gym.utils.RecordConstructorArgs):
    """Replace the reward of ``env`` by ``reward_fn(obs, action, next_obs)``.

    ``reward_fn`` follows the batched convention of :data:`BatchRewardFn` and is called with one
    row: the observation before the step, the action as passed to :meth:`step` (flattened,
    before any clipping the environment applies), and the observation after it, each of shape
    (1, d). It must return one finite value. The environment's own reward is kept in
    ``info["original_reward"]``.
    """

    def __init__(self, env: gym.Env[Any, Any], reward_fn: BatchRewardFn) -> None:
        if not callable(reward_fn):
            raise ParameterError(
                f"reward_fn must be callable as reward_fn(obs, action, next_obs), got "
                f"{type(reward_fn).__name__}"
            )
        gym.utils.RecordConstructorArgs.__init__(self, reward_fn=reward_fn)
        gym.Wrapper.__init__(self, env)
        self.reward_fn = reward_fn
        """The replacement reward function."""
        self._obs: FloatArray | None = None

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Reset ``env`` and remember the first observation."""
        obs, info = self.env.reset(seed=seed, options=options)
        self._obs = _row(obs)
        return obs, info

    def step(self, action: Any) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        """Step ``env``; return ``reward_fn(obs, action, next_obs)`` as the reward."""
        if self._obs is None:
            raise ParameterError("call reset() before step()")
        next_obs, reward, terminated, truncated, info = self.env.step(action)
        next_row = _row(next_obs)
        value = np.asarray(self.reward_fn(self._obs, _row(action), next_row), dtype=np.float64)
        if value.size != 1:
            raise ShapeError(
                f"reward_fn must return one reward for a batch of one row, got shape {value.shape}"
            )
        new_reward = float(value.reshape(()))
        if not np.isfinite(new_reward):
            raise NonFiniteError(f"reward_fn returned {new_reward} for obs {self._obs.tolist()}")
        self._obs = next_row
        return next_obs, new_reward, terminated, truncated, {**info, "original_reward": reward}
