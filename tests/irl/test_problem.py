"""IRLProblem validation, ε (3.52), projections and the per-γ LSTDQ estimate (§3.4.2.4)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from frugalrl.data.types import Triplets
from frugalrl.errors import (
    EmptyDataError,
    IllConditionedError,
    NonFiniteError,
    ParameterError,
    ShapeError,
)
from frugalrl.irl import IRLProblem, QuadraticQFeatures, epsilon, expert_q, scalar_lqg_irl_problem
from frugalrl.irl.problem import epsilon_dgamma, project_ball, project_gamma, project_simplex
from frugalrl.rl.lstdq import lstdq_factorize

# ---------------------------------------------------------------------------------- ε (3.52)


def test_epsilon_closed_form() -> None:
    assert epsilon(200, 0.9, 0.01) == pytest.approx(0.9 * 0.01 / (0.1 * math.sqrt(200)))
    assert epsilon(200, 0.0, 0.01) == 0.0
    assert epsilon(math.inf, 0.9, 0.01) == 0.0
    arr = epsilon(4, np.array([0.0, 0.5]), 2.0)
    np.testing.assert_allclose(arr, [0.0, 0.5 * 2.0 / (0.5 * 2.0)])


def test_epsilon_derivative_matches_finite_differences() -> None:
    for g in (0.0, 0.3, 0.9):
        h = 1e-6
        fd = (epsilon(50, g + h, 0.1) - epsilon(50, max(g - h, 0.0), 0.1)) / (g + h - max(g - h, 0))
        assert epsilon_dgamma(50, g, 0.1) == pytest.approx(fd, rel=1e-5)
    assert epsilon_dgamma(math.inf, 0.5, 0.1) == 0.0


@pytest.mark.parametrize(
    ("n", "gamma", "c", "match"),
    [
        (0, 0.5, 0.1, "sample count"),
        (10, 1.0, 0.1, "gamma"),
        (10, -0.1, 0.1, "gamma"),
        (10, 0.5, 0.0, "constant c"),
        (10, 0.5, math.inf, "constant c"),
    ],
)
def test_epsilon_bad_input(n: float, gamma: float, c: float, match: str) -> None:
    with pytest.raises(ParameterError, match=match):
        epsilon(n, gamma, c)


# ---------------------------------------------------------------------------------- projections


@settings(max_examples=60, deadline=None)
@given(arrays(np.float64, st.integers(1, 6), elements=st.floats(-10, 10)))
def test_simplex_projection_properties(v: np.ndarray) -> None:
    p = project_simplex(v)
    assert np.all(p >= 0)
    assert p.sum() == pytest.approx(1.0)
    # Idempotent, and no other simplex point is closer (checked against the vertices).
    np.testing.assert_allclose(project_simplex(p), p, atol=1e-12)
    d = np.linalg.norm(v - p)
    for e in np.eye(v.size):
        assert d <= np.linalg.norm(v - e) + 1e-9


def test_simplex_projection_known_values() -> None:
    np.testing.assert_allclose(project_simplex([0.2, 0.8]), [0.2, 0.8])
    np.testing.assert_allclose(project_simplex([2.0, 0.0]), [1.0, 0.0])
    np.testing.assert_allclose(project_simplex([0.5, 0.5, 3.0]), [0.0, 0.0, 1.0])
    np.testing.assert_allclose(
        project_simplex(np.array([[1.0, 1.0], [3.0, 1.0]])), [[0.5, 0.5], [1.0, 0.0]]
    )


def test_ball_and_gamma_projection() -> None:
    np.testing.assert_allclose(project_ball([3.0, 4.0]), [0.6, 0.8])
    np.testing.assert_allclose(project_ball([0.3, 0.4]), [0.3, 0.4])
    assert project_gamma(-0.2, 0.99) == 0.0
    assert project_gamma(1.5, 0.99) == 0.99
    assert project_gamma(0.5, 0.99) == 0.5


# ---------------------------------------------------------------------------------- LSTDQ per γ


def test_expert_q_matches_lstdq_factorization(scalar0: IRLProblem) -> None:
    p = scalar0
    phi = np.asarray(p.reward_features(p.lstd.obs, p.lstd.acts))
    for g in (0.0, 0.5, 0.9):
        eq = expert_q(p, g)
        ref = lstdq_factorize(p.psi, p.psi_next, g).solve(phi)
        np.testing.assert_allclose(eq.weights, ref, rtol=1e-9, atol=1e-9)
        theta = np.array([0.3, 0.7])
        np.testing.assert_allclose(eq.omega(theta), ref @ theta, rtol=1e-9, atol=1e-9)


def test_expert_q_recovers_exact_q_at_expert_discount(scalar0: IRLProblem) -> None:
    """Noise-free dynamics and ψ spanning Q^{π^E}: LSTDQ on r^E at γ^E is exact (§3.4.3.1)."""
    from frugalrl.envs.lqg import LQGSystem, affine_policy_q

    sys1 = LQGSystem(1.0, 1.0, 1.0, 1.0)
    K = -scalar0.fitted_expert_eta.reshape(1, 1)
    q = affine_policy_q(sys1, K, 0.9)
    omega = expert_q(scalar0, 0.9).omega(np.array([1.0, 0.0]))
    np.testing.assert_allclose(
        omega, q.feature_coefficients(linear=False, constant=False), rtol=1e-6
    )


def test_weights_derivative_matches_finite_differences(scalar0: IRLProblem) -> None:
    g, h = 0.6, 1e-6
    fd = (expert_q(scalar0, g + h).weights - expert_q(scalar0, g - h).weights) / (2 * h)
    np.testing.assert_allclose(expert_q(scalar0, g).weights_dgamma, fd, rtol=1e-5, atol=1e-6)


def test_ill_conditioned_lstd_raises() -> None:
    # Noise-free expert data: a = -K s exactly, so [s², a², sa] are collinear.
    with pytest.raises(IllConditionedError, match="condition number"):
        p = scalar_lqg_irl_problem(
            0.0, preset="thesis-literal", rng=np.random.default_rng(0), expert_noise=0.0
        )
        expert_q(p, 0.5)


# ---------------------------------------------------------------------------------- validation


def _kwargs(p: IRLProblem, **over: Any) -> dict[str, Any]:
    kw: dict[str, Any] = {
        "expert": p.expert,
        "lstd": p.lstd,
        "irl_states": p.irl_states,
        "reward_features": p.reward_features,
        "q_features": p.q_features,
        "policy": p.policy,
    }
    kw.update(over)
    return kw


def test_derived_fields(scalar0: IRLProblem) -> None:
    p = scalar0
    assert (p.state_dim, p.action_dim, p.reward_dim, p.q_dim, p.n_params) == (1, 1, 2, 3, 1)
    assert p.N == 200 and math.isinf(p.M) and p.c2 == p.c1 == 0.01
    assert p.expert_representable
    assert p.fitted_expert_eta[0] == pytest.approx(-0.5884, abs=1e-3)  # (3.58)
    assert p.quadratic is not None
    assert p.slack_value(0.0) == 0.0
    assert p.slack_value(0.9) == pytest.approx(2 * epsilon(200, 0.9, 0.01))
    import json

    json.dumps(p.summary(), allow_nan=False)


def test_slack_scaling_options(scalar0: IRLProblem) -> None:
    per_state = IRLProblem(**_kwargs(scalar0, slack="per_state"))
    assert per_state.slack_value(0.5) == pytest.approx(200 * scalar0.slack_value(0.5))
    mean = IRLProblem(**_kwargs(scalar0, aggregate="mean", slack="per_state"))
    assert mean.slack_value(0.5) == pytest.approx(scalar0.slack_value(0.5))
    assert mean.weight == pytest.approx(1 / 200)
    np.testing.assert_allclose(mean.expert_q_features * 200, scalar0.expert_q_features)
    finite_m = IRLProblem(**_kwargs(scalar0, M=100.0, c1=0.02, c2=0.01))
    assert finite_m.slack_value(0.5) == pytest.approx(
        2 * (epsilon(100, 0.5, 0.02) + epsilon(200, 0.5, 0.01))
    )


@pytest.mark.parametrize(
    ("over", "err", "match"),
    [
        ({"gamma_max": 1.0}, ParameterError, "gamma_max"),
        ({"gamma_max": 1.2}, ParameterError, "gamma_max"),
        ({"c1": 0.0}, ParameterError, "c1"),
        ({"c2": -1.0}, ParameterError, "c2"),
        ({"N": 0}, ParameterError, "N"),
        ({"N": 2.5}, ParameterError, "N"),
        ({"M": 0.0}, ParameterError, "M"),
        ({"M": math.nan}, ParameterError, "M"),
        ({"aggregate": "median"}, ParameterError, "aggregate"),
        ({"distance": "w1"}, ParameterError, "distance"),
        ({"slack": "twice"}, ParameterError, "slack"),
        ({"theta_set": "cube"}, ParameterError, "theta_set"),
        ({"lstd_ridge": -1.0}, ParameterError, "lstd_ridge"),
        ({"irl_states": np.zeros((0, 1))}, EmptyDataError, "D_IRL is empty"),
        ({"irl_states": np.zeros((5, 2))}, ShapeError, "columns"),
        ({"irl_states": np.array([[np.nan]])}, NonFiniteError, "irl_states"),
        ({"expert": lambda s: np.full((s.shape[0], 1), np.nan)}, NonFiniteError, "expert"),
        ({"expert": lambda s: np.zeros((s.shape[0], 2))}, ShapeError, "expert policy returned"),
        ({"expert": lambda s: np.zeros(3)}, ShapeError, "expert policy returned"),
        ({"expert": "pi"}, ParameterError, "callable"),
        ({"expert_eta": [1.0, 2.0]}, ShapeError, "expert_eta"),
        (
            {"lstd": (np.zeros((0, 1)), np.zeros((0, 1)), np.zeros((0, 1)))},
            EmptyDataError,
            "D_LSTD is empty",
        ),
        ({"lstd": "data"}, ParameterError, "Triplets"),
    ],
)
def test_bad_problem_input(
    scalar0: IRLProblem, over: dict[str, Any], err: type, match: str
) -> None:
    with pytest.raises(err, match=match):
        IRLProblem(**_kwargs(scalar0, **over))


def test_feature_dimension_mismatches(scalar0: IRLProblem) -> None:
    def psi_varying(s: np.ndarray, a: np.ndarray) -> np.ndarray:
        # A different number of columns on different batches (e.g. a buggy feature function).
        return np.hstack([s * s, a * a, s * a] + ([s] if s.shape[0] == 200 else []))

    with pytest.raises(ShapeError, match="columns"):
        IRLProblem(**_kwargs(scalar0, q_features=psi_varying))
    with pytest.raises(ShapeError, match="rows"):
        IRLProblem(**_kwargs(scalar0, reward_features=lambda s, a: np.zeros((3, 2))))
    with pytest.raises(NonFiniteError, match="reward features"):
        IRLProblem(**_kwargs(scalar0, reward_features=lambda s, a: np.full((len(s), 2), np.inf)))
    with pytest.raises(ParameterError, match="failed"):
        IRLProblem(**_kwargs(scalar0, q_features=lambda s, a: 1 / 0))


def test_quadratic_detection(scalar0: IRLProblem) -> None:
    def cubic(s: np.ndarray, a: np.ndarray) -> np.ndarray:
        return np.hstack([s * s, a * a, s * a, a**3])

    p = IRLProblem(**_kwargs(scalar0, q_features=cubic, lstd_ridge=1e-3))
    assert p.quadratic is None
    q = IRLProblem(**_kwargs(scalar0, q_features=QuadraticQFeatures(linear=True, constant=True)))
    assert q.quadratic is not None
    # Exactness of the identified polynomial in η.
    qd = q.quadratic
    for eta in (-0.3, 0.7):
        e = np.array([eta])
        np.testing.assert_allclose(
            qd.const + qd.lin @ e + np.einsum("kij,i,j->k", qd.quad, e, e),
            q.learner_q_features(e),
            rtol=1e-10,
            atol=1e-10,
        )


def test_builder_is_deterministic() -> None:
    a = scalar_lqg_irl_problem(0.2, preset="thesis-literal", rng=np.random.default_rng(7))
    b = scalar_lqg_irl_problem(0.2, preset="thesis-literal", rng=np.random.default_rng(7))
    c = scalar_lqg_irl_problem(0.2, preset="thesis-literal", rng=np.random.default_rng(8))
    np.testing.assert_array_equal(a.lstd.obs, b.lstd.obs)
    np.testing.assert_array_equal(a.irl_states, b.irl_states)
    np.testing.assert_array_equal(a.lstd_reward_moments, b.lstd_reward_moments)
    assert not np.array_equal(a.lstd.obs, c.lstd.obs)


def test_lstd_terminated_zeroes_next_features(scalar0: IRLProblem) -> None:
    term = np.zeros(len(scalar0.lstd), dtype=bool)
    term[::5] = True
    p = IRLProblem(**_kwargs(scalar0, lstd_terminated=term))
    assert np.all(p.psi_next[term] == 0)
    assert not np.all(p.psi_next[~term] == 0)
    assert isinstance(p.lstd, Triplets)


def test_info_must_be_json_able(scalar0: IRLProblem) -> None:
    with pytest.raises(ParameterError, match="JSON"):
        IRLProblem(**_kwargs(scalar0, info={"system": object()}))
