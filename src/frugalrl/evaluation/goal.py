"""Time to goal of control policies in a real env (thesis Fig 4.7).

:class:`TimeToGoal` keeps failures, as the step limit and a ``reached = False`` flag, never
dropping them; :func:`time_to_goal` does the bookkeeping from first-goal steps and
:func:`evaluate_time_to_goal` runs a deterministic policy in a Gymnasium vector env.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import gymnasium as gym
import numpy as np
from numpy.typing import ArrayLike, NDArray

from frugalrl._validation import FloatArray
from frugalrl.envs.ids import make_vec_env
from frugalrl.errors import ConfigError, ParameterError, ShapeError

__all__ = ["BatchPolicy", "TimeToGoal", "evaluate_time_to_goal", "time_to_goal"]


def _check_count(name: str, value: object, *, minimum: int = 1) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")


@dataclass(frozen=True, eq=False)
class TimeToGoal:
    """Steps to the goal in evaluation episodes; failures are kept, never dropped."""

    steps: NDArray[np.int64]
    """(n,) steps until the goal, or ``max_steps`` where the goal was not reached."""
    reached: NDArray[np.bool_]
    """(n,) True where the episode reached the goal within ``max_steps`` steps."""
    max_steps: int
    """Step limit of an evaluation episode (450 in Fig 4.7)."""
    returns: FloatArray | None = None
    """(n,) undiscounted real return of each episode (within ``max_steps``), if recorded."""

    @property
    def n(self) -> int:
        """Number of episodes."""
        return int(self.steps.size)

    @property
    def success_rate(self) -> float:
        """Fraction of episodes that reached the goal."""
        return float(np.mean(self.reached))

    @property
    def median_steps(self) -> float:
        """Median over all episodes, failures counted as ``max_steps``."""
        return float(np.median(self.steps))

    @property
    def median_success_steps(self) -> float | None:
        """Median over the successful episodes only (None if there are none)."""
        return float(np.median(self.steps[self.reached])) if self.reached.any() else None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary."""
        return {
            "n": self.n,
            "max_steps": self.max_steps,
            "success_rate": self.success_rate,
            "median_steps": self.median_steps,
            "median_success_steps": self.median_success_steps,
            "failures": int(self.n - int(self.reached.sum())),
        }


def time_to_goal(first_goal_step: ArrayLike, max_steps: int) -> TimeToGoal:
    """Bookkeeping of Fig 4.7: ``first_goal_step[i]`` is the step (1-based) at which episode ``i``
    reached the goal, or 0 if it did not within ``max_steps``; failures become ``max_steps``
    with ``reached = False``."""
    _check_count("max_steps", max_steps)
    raw = np.asarray(first_goal_step)
    if raw.ndim != 1:
        raise ShapeError(f"first_goal_step must be 1-D, got shape {raw.shape}")
    if raw.size and (not np.all(np.isfinite(raw)) or np.any(raw != np.round(raw))):
        raise ParameterError("first_goal_step must hold whole step counts")
    steps = raw.astype(np.int64)
    if np.any(steps < 0) or np.any(steps > max_steps):
        raise ParameterError(f"goal steps must lie in 0..{max_steps} (0 = not reached)")
    reached = steps > 0
    return TimeToGoal(np.where(reached, steps, max_steps).astype(np.int64), reached, int(max_steps))


BatchPolicy = Callable[[NDArray[np.float32]], ArrayLike]
"""``obs (n, d) -> actions (n, d_a)``."""


def _batch_actor(policy: Any) -> BatchPolicy:
    if hasattr(policy, "predict"):
        model = policy

        def act(obs: NDArray[np.float32]) -> ArrayLike:
            action, _ = model.predict(obs, deterministic=True)
            return np.asarray(action)

        return act
    if callable(policy):
        fn: BatchPolicy = policy
        return fn
    raise ParameterError(
        f"policy must be an SB3 model or a callable obs -> action, got {type(policy).__name__}"
    )


def evaluate_time_to_goal(
    policy: Any,
    env_id: str,
    n_episodes: int,
    *,
    max_steps: int,
    seed: int,
    env_kwargs: Mapping[str, Any] | None = None,
) -> TimeToGoal:
    """Run the deterministic ``policy`` for ``n_episodes`` episodes of the real ``env_id`` at
    once (a synchronous Gymnasium vector env, one batched policy call per step), each cut at
    ``max_steps`` steps; record the step at which each episode terminated (reached the goal)
    and each episode's return (``TimeToGoal.returns``).

    Episode ``i`` is reset with seed ``s_i`` drawn from ``default_rng(seed)``, so two policies
    evaluated with the same seed start from the same states.
    """
    _check_count("n_episodes", n_episodes)
    _check_count("max_steps", max_steps)
    actor = _batch_actor(policy)
    envs = make_vec_env(env_id, int(n_episodes), **dict(env_kwargs or {}))
    try:
        seeds = np.random.default_rng(seed).integers(0, 2**31 - 1, size=int(n_episodes))
        # SyncVectorEnv takes one seed per env (the stub says int | None).
        obs, _ = envs.reset(seed=[int(s) for s in seeds])  # type: ignore[arg-type]
        first = np.zeros(int(n_episodes), dtype=np.int64)
        done = np.zeros(int(n_episodes), dtype=np.bool_)
        returns = np.zeros(int(n_episodes), dtype=np.float64)
        space = envs.single_action_space
        for t in range(1, int(max_steps) + 1):
            action = np.asarray(actor(np.asarray(obs, dtype=np.float32)), dtype=np.float64)
            if isinstance(space, gym.spaces.Box):
                action = np.clip(action.reshape(int(n_episodes), -1), space.low, space.high)
                action = action.astype(space.dtype)
            obs, reward, terminated, truncated, _ = envs.step(action)
            returns += np.where(done, 0.0, np.asarray(reward, dtype=np.float64))
            hit = np.asarray(terminated, dtype=np.bool_) & ~done
            first[hit] = t
            done |= np.asarray(terminated, dtype=np.bool_) | np.asarray(truncated, dtype=np.bool_)
            if done.all():
                break
    finally:
        envs.close()
    return replace(time_to_goal(first, int(max_steps)), returns=returns)
