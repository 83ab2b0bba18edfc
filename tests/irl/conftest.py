"""Fixtures of the sample-aware IRL tests: the Fig 3.1 scalar setting and random LQG-like
problems with quadratic features (for exact-vs-general solver comparisons)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from frugalrl.data.types import Triplets
from frugalrl.irl import (
    IRLProblem,
    LinearPolicy,
    QuadraticFormFeatures,
    QuadraticQFeatures,
    scalar_lqg_irl_problem,
)
from frugalrl.irl.policies import LinearPolicyClass


@pytest.fixture(scope="module")
def scalar0() -> IRLProblem:
    """Fig 3.1 setting at x̄ = 0 as printed (the ``thesis-literal`` preset), seed 0."""
    return scalar_lqg_irl_problem(0.0, rng=np.random.default_rng(0), preset="thesis-literal")


def make_random_problem(
    seed: int,
    *,
    d_s: int = 2,
    d_a: int = 1,
    offset: bool = False,
    distance: str = "w2_squared",
    n_theta: int = 3,
    concave: bool = True,
    theta_set: str = "simplex",
) -> IRLProblem:
    """A random linear system with a linear expert, random quadratic-form reward features (concave
    when ``concave``) and ψ quadratic with linear and constant terms."""
    rng = np.random.default_rng(seed)
    K = 0.5 * rng.normal(size=(d_a, d_s))
    A = 0.9 * np.eye(d_s) + 0.05 * rng.normal(size=(d_s, d_s))
    B = rng.normal(size=(d_s, d_a))
    expert = LinearPolicy(LinearPolicyClass.identity(d_s, d_a), (-K).reshape(-1))
    s = rng.uniform(-1, 1, (300, d_s))
    a = expert(s) + 0.3 * rng.normal(size=(300, d_a))
    s_next = s @ A.T + a @ B.T
    D = d_s + d_a + 1
    mats = []
    for _ in range(n_theta):
        X = rng.normal(size=(D, D))
        mats.append((-1.0 if concave else 1.0) * X @ X.T / D)
    return IRLProblem(
        expert=expert,
        lstd=Triplets(s, a, s_next),
        irl_states=rng.uniform(-1, 1, (50, d_s)),
        reward_features=QuadraticFormFeatures(np.stack(mats), d_s),
        q_features=QuadraticQFeatures(linear=True, constant=True),
        policy=LinearPolicyClass.identity(d_s, d_a, offset=offset),
        distance=distance,  # type: ignore[arg-type]
        theta_set=theta_set,  # type: ignore[arg-type]
        aggregate="mean",
    )


@pytest.fixture
def random_problem() -> Callable[..., IRLProblem]:
    """Factory of random problems, see :func:`make_random_problem`."""
    return make_random_problem
