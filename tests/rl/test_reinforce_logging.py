"""REINFORCE learning curves through SB3's logger (TensorBoard / CSV), the way SB3 users log."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from frugalrl.envs import BatchedLQG, scalar_lqg_system
from frugalrl.rl import LinearGaussianPolicy, ReinforceConfig, reinforce

CFG = ReinforceConfig(sample_budget=200, horizon=5, trajectories_per_update=4, n_eval_states=3)


def _run(logger: object | None) -> object:
    return reinforce(
        BatchedLQG(scalar_lqg_system()),
        LinearGaussianPolicy(1, 1, std=0.3),
        CFG,
        seed=0,
        logger=logger,
    )


def test_csv_logger_records_the_learning_curve(tmp_path: Path) -> None:
    from stable_baselines3.common.logger import configure

    logger = configure(str(tmp_path), ["csv"])
    res = _run(logger)
    logger.close()
    rows = list(csv.DictReader((tmp_path / "progress.csv").open()))
    curve = res.curve  # type: ignore[attr-defined]
    assert len(rows) == curve.samples.size
    np.testing.assert_allclose([float(r["eval/return"]) for r in rows], curve.eval_return)
    assert rows[-1]["train/updates"] == str(res.n_updates)  # type: ignore[attr-defined]
    # Logging is a side effect only: the run is the same without a logger.
    plain = _run(None)
    np.testing.assert_array_equal(plain.curve.eval_return, curve.eval_return)  # type: ignore[attr-defined]


def test_tensorboard_logger_writes_events(tmp_path: Path) -> None:
    pytest.importorskip("tensorboard")
    from stable_baselines3.common.logger import configure
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    logger = configure(str(tmp_path), ["tensorboard"])
    res = _run(logger)
    logger.close()
    acc = EventAccumulator(str(tmp_path))
    acc.Reload()
    assert {"eval/return", "train/return", "train/grad_norm"} <= set(acc.Tags()["scalars"])
    events = acc.Scalars("eval/return")
    assert [e.step for e in events] == res.curve.samples.tolist()  # type: ignore[attr-defined]
