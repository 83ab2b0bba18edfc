"""Evaluation (SPEC §8): returns of episodes, policy evaluation in Gymnasium envs, confidence
intervals over runs (Student t, and percentile bootstrap, which stays in the values' range) and
aggregated learning curves, and the transfer metrics of learning curves (thesis §4.2.3)."""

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
from frugalrl.evaluation.transfer_metrics import (
    TransferMetrics,
    area_under_curve,
    jumpstart,
    time_to_threshold,
    transfer_efficiency,
    ultimate_performance,
)

__all__ = [
    "CurveStats",
    "EpisodeStats",
    "TransferMetrics",
    "area_under_curve",
    "bootstrap_ci",
    "discounted_returns",
    "evaluate_policy",
    "jumpstart",
    "mean_ci",
    "rewards_to_go",
    "seed_ci",
    "seed_ci_label",
    "time_to_threshold",
    "trajectory_returns",
    "transfer_efficiency",
    "ultimate_performance",
    "undiscounted_returns",
]
