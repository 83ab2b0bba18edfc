"""Real-system episodes of a controller, and their summary (issue 16).

:func:`run_episodes` runs any policy with SB3's ``predict`` (a
:class:`~frugalrl.control.MPCPolicy`, an SB3 model) on a real Gymnasium env for N episodes with
seeded resets and returns an
:class:`EpisodeBatch` (returns, steps, successes, state trajectories, planning times);
:func:`summarize_episodes` turns it into the numbers ``frugalrl control`` reports.

Success is the task's own: an episode *succeeds* when it ends in a terminal state (Mountain Car:
the goal). A task that never terminates (Pendulum, LQG) has no success rate (None); judge it by
its return.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from frugalrl._validation import FloatArray
from frugalrl.data.types import Triplets
from frugalrl.errors import ParameterError

__all__ = ["EpisodeBatch", "run_episodes", "summarize_episodes"]


@dataclass(frozen=True, eq=False)
class EpisodeBatch:
    """N real episodes of one controller."""

    returns: FloatArray
    """(N,) undiscounted returns."""
    steps: np.ndarray[Any, np.dtype[np.int64]]
    """(N,) steps taken."""
    terminated: np.ndarray[Any, np.dtype[np.bool_]]
    """(N,) whether the episode ended in a terminal state (success where the task has one)."""
    trajectories: tuple[FloatArray, ...]
    """N arrays (steps + 1, d_s) of the visited observations."""
    plan_seconds: FloatArray
    """Wall time of every control step (seconds; empty for a policy that does not record it)."""
    actions: tuple[FloatArray, ...] = ()
    """N arrays (steps, d_a) of the actions sent to the env."""

    @property
    def episodes(self) -> int:
        """Number of episodes."""
        return int(self.returns.size)

    def triplets(self) -> Triplets:
        """Every real transition ``(s, a, s')`` of the batch (to refit a model on)."""
        if len(self.actions) != len(self.trajectories):
            raise ParameterError("this batch did not record its actions")
        return Triplets(
            np.concatenate([t[:-1] for t in self.trajectories]),
            np.concatenate(self.actions),
            np.concatenate([t[1:] for t in self.trajectories]),
        )


def run_episodes(
    policy: Any,
    env: gym.Env[Any, Any],
    episodes: int,
    *,
    seed: int = 0,
    progress: bool = False,
    label: str = "episodes",
) -> EpisodeBatch:
    """Run ``policy.predict`` on ``env`` for ``episodes`` episodes; episode ``i`` resets with a
    seed drawn from ``SeedSequence(seed)`` (same seed → same episodes for a deterministic
    policy). ``policy.reset()`` is called before each episode if it has one."""
    if not callable(getattr(policy, "predict", None)):
        raise ParameterError(f"policy needs predict(obs, ...), got {type(policy).__name__}")
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ParameterError(f"episodes must be a positive integer, got {episodes!r}")
    if not isinstance(env.action_space, gym.spaces.Box):
        raise ParameterError(
            f"planning needs a continuous (Box) action space, got {env.action_space}"
        )
    seeds = np.random.SeedSequence(seed).generate_state(episodes)
    returns = np.zeros(episodes)
    steps = np.zeros(episodes, dtype=np.int64)
    terminated = np.zeros(episodes, dtype=np.bool_)
    trajectories: list[FloatArray] = []
    acts_of: list[FloatArray] = []
    t0 = len(getattr(policy, "plan_seconds", []))
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=episodes, desc=label, unit="episode", leave=False)
    for i in range(episodes):
        if callable(getattr(policy, "reset", None)):
            policy.reset()
        obs, _ = env.reset(seed=int(seeds[i]))
        visited = [np.asarray(obs, dtype=np.float64)]
        sent: list[FloatArray] = []
        start = True
        while True:
            action, _ = policy.predict(obs, None, np.array([start]), True)
            start = False
            sent.append(np.asarray(action, dtype=np.float64).reshape(-1))
            obs, reward, term, trunc, _ = env.step(action)
            visited.append(np.asarray(obs, dtype=np.float64))
            returns[i] += float(reward)
            steps[i] += 1
            if term or trunc:
                terminated[i] = bool(term)
                break
        trajectories.append(np.stack(visited))
        acts_of.append(np.stack(sent))
        if bar is not None:
            bar.update(1)
            bar.set_postfix(success=f"{terminated[: i + 1].mean():.0%}", ret=f"{returns[i]:.1f}")
    if bar is not None:
        bar.close()
    times = np.asarray(getattr(policy, "plan_seconds", [])[t0:], dtype=np.float64)
    return EpisodeBatch(returns, steps, terminated, tuple(trajectories), times, tuple(acts_of))


def summarize_episodes(
    batch: EpisodeBatch, *, can_terminate: bool = True, seed: int = 0
) -> dict[str, Any]:
    """``success_rate`` (None for a task without terminal states: pass
    ``can_terminate=task.terminates``), ``episodes``, ``median_steps``, ``mean_return`` with a
    95 % percentile-bootstrap CI over episodes (None for one episode), per-step planning time
    (median and 95th percentile, ms)."""
    from frugalrl.evaluation.stats import bootstrap_ci

    mean, lo, hi = bootstrap_ci(batch.returns, seed=seed, allow_single=True)
    ci = [float(lo), float(hi)] if batch.episodes > 1 else None  # one episode: no interval
    success = batch.terminated
    out: dict[str, Any] = {
        "episodes": batch.episodes,
        "success_rate": float(success.mean()) if can_terminate else None,
        "successes": int(success.sum()) if can_terminate else None,
        "median_steps": float(np.median(batch.steps)),
        "median_steps_to_goal": (
            float(np.median(batch.steps[success])) if can_terminate and success.any() else None
        ),
        "mean_return": float(mean),
        "mean_return_ci95": ci,
        "returns": batch.returns.tolist(),
        "steps": batch.steps.tolist(),
    }
    if batch.plan_seconds.size:
        out["plan_ms_median"] = float(np.median(batch.plan_seconds) * 1e3)
        out["plan_ms_p95"] = float(np.percentile(batch.plan_seconds, 95) * 1e3)
    else:
        out["plan_ms_median"] = out["plan_ms_p95"] = None
    return out
