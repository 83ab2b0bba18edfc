"""tl-control's real-env learning curves and §4.2.3 transfer metrics."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from frugalrl.errors import ConfigError
from frugalrl.experiments import get_experiment
from frugalrl.experiments.transfer_common import model_label
from frugalrl.experiments.transfer_control import (
    REAL,
    ControlConfig,
    _train_and_test,
    control_groups,
    curve_point,
)

TINY = ControlConfig(
    ddpg_iterations=2,
    ddpg_steps_per_iteration=60,
    ddpg_learning_starts=50,
    ddpg_gradient_steps=1,
    train_episode_steps=100,
    eval_episodes=2,
    eval_max_steps=60,
    curve_eval_episodes=3,
)


def test_curve_starts_at_the_untrained_policy() -> None:
    from frugalrl.rl.ddpg import make_ddpg

    env = gym.make(TINY.target_env, max_episode_steps=TINY.train_episode_steps)
    _, _, _, real = _train_and_test(TINY, env, seed=7, run_seed=3, progress=False)
    assert real.shape == (TINY.ddpg_iterations + 1, 2) and np.all(np.isfinite(real))
    assert np.all((real[:, 0] >= 0) & (real[:, 0] <= 1))
    untrained = make_ddpg(gym.make(TINY.target_env), TINY.ddpg(), seed=7)
    assert tuple(real[0]) == curve_point(TINY, untrained, 3)
    # fixed start states: the same policy evaluated twice gives the same point
    assert curve_point(TINY, untrained, 3) == curve_point(TINY, untrained, 3)


def _fake(config: ControlConfig, curves: dict[str, list[list[float]]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for group, labels in control_groups(config).items():
        for sd in range(len(next(iter(curves.values())))):
            r: dict[str, Any] = {"labels": labels}
            for i, lab in enumerate(labels):
                y = np.asarray(curves[lab][sd], dtype=np.float64)
                r[f"p{i}_curve"] = np.linspace(-1.0, 0.0, config.ddpg_iterations)
                r[f"p{i}_steps"] = np.full(4, 100)
                r[f"p{i}_reached"] = np.ones(4, dtype=bool)
                r[f"p{i}_eval_success"] = y
                r[f"p{i}_eval_return"] = -10.0 * (1 - y)
            out[f"train={group}/seed={sd}"] = r
    return out


def test_metrics_table_against_hand_computed_curves() -> None:
    config = ControlConfig(ddpg_iterations=2, ultimate_last=2)
    small = model_label(config.small_target)
    labels = [lab for labs in control_groups(config).values() for lab in labs]
    curves = {lab: [[0.2, 0.6, 1.0], [0.0, 1.0, 1.0]] for lab in labels}
    curves[small] = [[0.0, 0.0, 0.2], [0.0, 0.2, 0.2]]
    outcome = get_experiment("tl-control").aggregate(config, _fake(config, curves))
    pairs = {(p["policy"], p["baseline"]): p for p in outcome.results["transfer_metrics"]["pairs"]}
    row = pairs[("T_pend_300^5000", small)]
    assert row["n_runs"] == 2
    assert row["jumpstart"]["mean"] == pytest.approx(0.1)  # (0.2 + 0.0) / 2
    # AUCs: transfer 0.4 + 0.8 = 1.2 and 0.5 + 1 = 1.5; T_300 0.1 and 0.1 + 0.2 = 0.3
    assert row["auc_policy"]["mean"] == pytest.approx(1.35)
    assert row["auc_baseline"]["mean"] == pytest.approx(0.2)
    assert row["transfer_efficiency"]["mean"] == pytest.approx((11.0 + 4.0) / 2)
    assert row["ultimate_policy"]["mean"] == pytest.approx((0.8 + 1.0) / 2)
    assert row["ttt_policy"]["mean"] == pytest.approx(1.5) and row["ttt_baseline"]["mean"] is None
    lo, hi = row["auc_policy"]["ci"]
    assert 1.2 <= lo <= hi <= 1.5
    assert (REAL, small) not in pairs and (small, REAL) in pairs
    header, rows = outcome.tables["tl_metrics"]
    assert len(rows) == len(pairs) and len(header) == len(rows[0])
    assert "real_success_curves" in outcome.figures
    assert f"{'T_pend_300^5000'} vs {small} jumpstart" in outcome.key_numbers
    assert "efficiency +7.50" in outcome.measured


def test_results_without_curves_still_aggregate() -> None:
    config = ControlConfig(ddpg_iterations=2)
    labels = [lab for labs in control_groups(config).values() for lab in labs]
    res = _fake(config, {lab: [[0.0, 0.5, 1.0]] for lab in labels})
    for r in res.values():
        for k in [k for k in r if "_eval_" in k]:
            del r[k]
    outcome = get_experiment("tl-control").aggregate(config, res)
    assert "tl_metrics" not in outcome.tables and "real_success_curves" not in outcome.figures


def test_new_fields_are_validated() -> None:
    with pytest.raises(ConfigError, match="ultimate_last"):
        ControlConfig(ddpg_iterations=2, ultimate_last=4)
    with pytest.raises(ConfigError, match="success_threshold"):
        ControlConfig(success_threshold=1.5)
    with pytest.raises(ConfigError, match="curve_eval_episodes"):
        ControlConfig(curve_eval_episodes=0)
