"""Evaluation (SPEC §8): returns of episodes, policy evaluation in Gymnasium envs, confidence
intervals over runs (Student t, and percentile bootstrap, which stays in the values' range) and
aggregated learning curves."""

from __future__ import annotations

from frugalrl.evaluation.returns import (
    EpisodeStats,
    discounted_returns,
    evaluate_policy,
    rewards_to_go,
    trajectory_returns,
    undiscounted_returns,
)
from frugalrl.evaluation.stats import CurveStats, bootstrap_ci, mean_ci, seed_ci, seed_ci_label

__all__ = [
    "CurveStats",
    "EpisodeStats",
    "bootstrap_ci",
    "discounted_returns",
    "evaluate_policy",
    "mean_ci",
    "rewards_to_go",
    "seed_ci",
    "seed_ci_label",
    "trajectory_returns",
    "undiscounted_returns",
]
