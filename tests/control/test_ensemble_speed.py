"""Trajectory sampling on an ensemble runs each member on its own candidates only (no penalty):
the same next states and the same plans as the full (K, N) computation."""

from __future__ import annotations

from dataclasses import replace
from functools import cache
from typing import Any

import numpy as np
import pytest

from frugalrl.control import ModelRollout, MPCPolicy, PlannerConfig, planned_returns
from frugalrl.models import (
    NetworkConfig,
    PredictorSpec,
    TransitionModelConfig,
    fit_predictor,
    task_for,
)

TASK = "MountainCarContinuous-v0"
SMALL = TransitionModelConfig(network=NetworkConfig(branch_hidden=(32,), trunk_hidden=(64,)))
PLAN = PlannerConfig(horizon=8, samples=48, iterations=3, elites=6)


@cache
def _ensemble(kind: str = "mlp_delta") -> Any:
    from frugalrl.data.cache import exploration_triplets

    rows = exploration_triplets(TASK, 60, 0, use_cache=False)
    spec = PredictorSpec(kind, transition=SMALL, ensemble_size=3)  # type: ignore[arg-type]
    return fit_predictor(spec, rows, seed=0, task=TASK)


def _full(rollout: ModelRollout, s: np.ndarray, a: np.ndarray, member: Any) -> np.ndarray:
    """The full computation: every member on every row, then each row's member."""
    preds = rollout._fn(s, a)
    nxt = preds[member, np.arange(s.shape[0])]
    assert rollout.task.clip_state is not None  # Mountain Car: bounds and the left wall
    return np.asarray(rollout.task.clip_state(nxt), dtype=np.float64)


def _refuse(*_: Any) -> np.ndarray:
    raise AssertionError("this path must not run")


def _candidates(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    s = np.column_stack([rng.uniform(-1.2, 0.6, n), rng.uniform(-0.07, 0.07, n)])
    return s, rng.uniform(-1, 1, (n, 1))


@pytest.mark.parametrize("kind", ["mlp_delta", "linear"])
def test_each_member_on_its_own_rows_gives_the_full_computations_rows(kind: str) -> None:
    rollout = ModelRollout(_ensemble(kind), task_for(TASK))
    assert rollout.members == 3 and rollout._member_fns is not None
    rng = np.random.default_rng(0)
    for seed, member in enumerate(
        [
            rng.integers(0, 3, size=37),
            rng.choice(np.array([0, 2]), size=37),  # member 1 gets no rows
            np.full(37, 1),  # one member gets them all
        ]
    ):
        s, a = _candidates(37, seed)
        expected = _full(rollout, s, a, member)
        full = rollout._fn
        rollout._fn = _refuse  # the grouped path never computes every member
        try:
            nxt, spread = rollout.step(s, a, member, disagreement=False)
        finally:
            rollout._fn = full
        # the networks run in float32 (as trained): grouping the rows changes the BLAS blocking,
        # so the rows agree to float32 rounding, far below a wrong member's error (≈ 1e-2)
        np.testing.assert_allclose(nxt, expected, rtol=0, atol=1e-6)
        assert not spread.any()
        # with the disagreement the full path runs, as before
        nxt, spread = rollout.step(s, a, member)
        preds = rollout._fn(s, a)
        np.testing.assert_allclose(nxt, expected, rtol=0, atol=0)
        np.testing.assert_allclose(spread, np.linalg.norm(preds.std(axis=0), axis=1), atol=0)
    # members outside 0..K-1 are left to the full computation (−1 is the last member there)
    s, a = _candidates(5, 9)
    odd = np.array([-1, 0, 1, 2, -1])
    np.testing.assert_array_equal(
        rollout.step(s, a, odd, disagreement=False)[0], _full(rollout, s, a, odd)
    )


def _plans(mpc: MPCPolicy, steps: int = 3) -> tuple[np.ndarray, list[float]]:
    obs, acts, returns = np.array([-0.5, 0.0]), [], []
    for _ in range(steps):
        acts.append(mpc.plan(obs))
        returns.append(mpc.last_planned_return)
        obs = obs + np.array([0.01, 0.001])
    return np.array(acts), returns


@pytest.mark.parametrize("planner", ["cem", "mppi"])
def test_trajectory_sampling_plans_the_same_actions_as_the_full_computation(
    planner: str,
) -> None:
    cfg = replace(PLAN, planner=planner)  # type: ignore[arg-type]
    fast = MPCPolicy(_ensemble(), config=cfg, seed=4)
    full = MPCPolicy(_ensemble(), config=cfg, seed=4)
    full.rollout._member_fns = None  # forces every member on every candidate (the old path)
    fast.rollout._fn = _refuse
    got, got_ret = _plans(fast)
    want, want_ret = _plans(full)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(got_ret, want_ret, rtol=0, atol=1e-9)


def test_the_penalty_and_the_ensemble_mean_still_use_every_member() -> None:
    for cfg in (
        replace(PLAN, disagreement_penalty=5.0),
        replace(PLAN, trajectory_sampling=False),
    ):
        new = MPCPolicy(_ensemble(), config=cfg, seed=2)
        new.rollout._member_fns = [_refuse] * 3  # the per-member path must not run
        ref = MPCPolicy(_ensemble(), config=cfg, seed=2)
        ref.rollout._member_fns = None
        got, got_ret = _plans(new)
        want, want_ret = _plans(ref)
        np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(got_ret, want_ret)
    # the penalty is charged: the spread of the full computation lowers every return
    rollout = ModelRollout(_ensemble(), task_for(TASK))
    member = np.array([0, 1, 2, 0])
    acts = np.random.default_rng(3).uniform(-1, 1, (4, 6, 1))
    free = planned_returns(rollout, np.array([-0.5, 0.0]), acts, member=member)
    paid = planned_returns(
        rollout, np.array([-0.5, 0.0]), acts, member=member, disagreement_penalty=1.0
    )
    assert np.all(paid < free)
