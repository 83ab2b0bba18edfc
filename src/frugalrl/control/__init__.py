"""Controllers for the real system from a learned model: model-predictive control (issue 16).

A learned model of the system (:mod:`frugalrl.models`: linear least squares, MLPs, ensembles,
transfer-trained models) and the known task (:class:`~frugalrl.models.TaskSpec`: reward,
termination, bounds) give a controller without any policy training:

- :class:`MPCPolicy`: CEM or MPPI receding-horizon planning (:class:`PlannerConfig`), batched
  over candidate sequences, warm-started, inside the action bounds, with PETS-style trajectory
  sampling and an optional disagreement penalty for ensembles; SB3's ``predict`` interface;
- :func:`run_episodes` / :func:`summarize_episodes`: real-system episodes and their numbers;
- ``frugalrl control`` (:mod:`frugalrl.control.entry`): fit or load a model, plan, evaluate.

See ``docs/control.md``.
"""

from __future__ import annotations

from frugalrl.control.config import PLANNERS, PlannerConfig
from frugalrl.control.evaluate import EpisodeBatch, run_episodes, summarize_episodes
from frugalrl.control.planners import (
    ModelRollout,
    MPCPolicy,
    cem_refit,
    mppi_refit,
    planned_returns,
)

__all__ = [
    "PLANNERS",
    "EpisodeBatch",
    "MPCPolicy",
    "ModelRollout",
    "PlannerConfig",
    "cem_refit",
    "mppi_refit",
    "planned_returns",
    "run_episodes",
    "summarize_episodes",
]
