"""Evaluation (SPEC §8): returns of episodes, policy evaluation in Gymnasium envs, confidence
intervals over runs (Student t, and percentile bootstrap, which stays in the values' range) and
aggregated learning curves, the transfer metrics of learning curves (thesis §4.2.3), time to goal
of control policies (Fig 4.7, :mod:`frugalrl.evaluation.goal`), and prediction-error summaries
with the protocol tables and verdict of the transfer experiments
(:mod:`frugalrl.evaluation.protocol`)."""

from __future__ import annotations

from frugalrl.evaluation.goal import TimeToGoal, evaluate_time_to_goal, time_to_goal
from frugalrl.evaluation.protocol import (
    PROTOCOL_HEADER,
    error_summary,
    protocol_table,
    transfer_verdict,
)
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
    "PROTOCOL_HEADER",
    "CurveStats",
    "EpisodeStats",
    "TimeToGoal",
    "TransferMetrics",
    "area_under_curve",
    "bootstrap_ci",
    "discounted_returns",
    "error_summary",
    "evaluate_policy",
    "evaluate_time_to_goal",
    "jumpstart",
    "mean_ci",
    "protocol_table",
    "rewards_to_go",
    "seed_ci",
    "seed_ci_label",
    "time_to_goal",
    "time_to_threshold",
    "trajectory_returns",
    "transfer_efficiency",
    "transfer_verdict",
    "ultimate_performance",
    "undiscounted_returns",
]
