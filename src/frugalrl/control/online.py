"""Plan, act on the real system, refit: model-based control that spends real transitions
deliberately (issue 16).

A model fitted on a few hundred rows of random exploration near the start knows the system only
there. Mountain Car shows why that matters: its force ``−0.0025 cos(3x)`` (A.13) is nearly linear
around the valley, so linear least squares on 20-300 valley rows is the best *predictor* there
(``docs/transfer.md``); but in that linear model the restoring force keeps growing up the hill,
and with the speed limit 0.07 and the left wall the goal ``x ≥ 0.45`` is *unreachable*: a
planner on it cannot find a way up and, measured, rarely gets there on the real car
(``docs/control.md``). The remedy of model-based RL (PILCO, PETS, MBPO) is to refit on the
transitions the controller itself visits:

:func:`control_with_refits`: start from ``rows``; for each of ``episodes`` real episodes fit a
model of class ``spec`` on all rows so far, plan with :class:`~frugalrl.control.MPCPolicy`, run
one real episode, add its transitions. Every row counts as a real transition spent; the
:class:`RefitRecord` of each episode says how many the model had seen.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from frugalrl.control.config import PlannerConfig
from frugalrl.control.evaluate import EpisodeBatch, run_episodes
from frugalrl.control.planners import MPCPolicy
from frugalrl.data.types import Triplets
from frugalrl.errors import ParameterError
from frugalrl.models.target_models import PredictorSpec, TargetModel, fit_predictor
from frugalrl.models.tasks import TaskSpec

__all__ = ["RefitRecord", "control_with_refits"]


@dataclass(frozen=True)
class RefitRecord:
    """One real episode of :func:`control_with_refits`."""

    episode: int
    """Index of the episode (0-based)."""
    model_rows: int
    """Real transitions the model was fitted on before this episode."""
    steps: int
    """Steps of the episode (real transitions it adds)."""
    success: bool
    """Whether it ended in a terminal state (the goal)."""
    episode_return: float
    """Its undiscounted return."""


def control_with_refits(
    env: gym.Env[Any, Any],
    task: TaskSpec,
    rows: Triplets,
    *,
    spec: PredictorSpec,
    episodes: int,
    config: PlannerConfig | None = None,
    seed: int = 0,
    refit: bool = True,
    progress: bool = False,
) -> tuple[list[RefitRecord], TargetModel, EpisodeBatch]:
    """Run ``episodes`` real episodes, refitting the model on every real row before each one
    (``refit=False``: one model fitted on ``rows`` for all). Returns the per-episode records,
    the last model, and the episodes (with actions)."""
    if not isinstance(rows, Triplets):
        raise ParameterError(f"rows must be Triplets, got {type(rows).__name__}")
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ParameterError(f"episodes must be a positive integer, got {episodes!r}")
    seeds = np.random.SeedSequence(seed).generate_state(2 * episodes)
    data = rows
    records: list[RefitRecord] = []
    batches: list[EpisodeBatch] = []
    model = fit_predictor(spec, data, seed=int(seeds[0]), task=task.name)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=episodes, desc="plan, act, refit", unit="episode", leave=False)
    for i in range(episodes):
        if refit and i > 0:
            model = fit_predictor(spec, data, seed=int(seeds[2 * i]), task=task.name)
        policy = MPCPolicy(model, task, config, seed=int(seeds[2 * i + 1]))
        batch = run_episodes(policy, env, 1, seed=int(seeds[2 * i + 1]))
        batches.append(batch)
        records.append(
            RefitRecord(
                i,
                len(data),
                int(batch.steps[0]),
                bool(batch.terminated[0]),
                float(batch.returns[0]),
            )
        )
        data = Triplets.concatenate([data, batch.triplets()])
        if bar is not None:
            bar.update(1)
            bar.set_postfix(rows=len(data), success=sum(r.success for r in records))
    if bar is not None:
        bar.close()
    merged = EpisodeBatch(
        np.concatenate([b.returns for b in batches]),
        np.concatenate([b.steps for b in batches]),
        np.concatenate([b.terminated for b in batches]),
        tuple(t for b in batches for t in b.trajectories),
        np.concatenate([b.plan_seconds for b in batches]),
        tuple(a for b in batches for a in b.actions),
    )
    return records, model, merged
