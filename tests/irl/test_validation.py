"""Validation of learned rewards: the Riccati policy of (r_θ, γ) beside the expert, the flag, the
further starts, and the recover-expert / thesis-literal presets."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.data.types import Triplets
from frugalrl.envs.lqg import LQGSystem, affine_policy_q, optimal_policy
from frugalrl.envs.pitch import pitch_control_system
from frugalrl.errors import IllConditionedError, ParameterError
from frugalrl.irl import (
    IRL_PRESETS,
    IRLProblem,
    IRLValidation,
    LinearDynamics,
    OuterOptions,
    fit_linear_dynamics,
    lqg_optimal_affine_policy,
    scalar_lqg_irl_problem,
    solve_irl_grid_refine,
)


def _dyn(system: LQGSystem) -> LinearDynamics:
    return LinearDynamics(system.A, system.B, np.zeros(system.state_dim))


@pytest.mark.parametrize("gamma", [0.5, 0.9, 0.99])
def test_riccati_policy_of_the_real_reward_is_the_lqg_optimum(gamma: float) -> None:
    for system in (LQGSystem(1.0, 1.0, 1.0, 1.0), pitch_control_system()):
        K, k = lqg_optimal_affine_policy(_dyn(system), -system.reward_matrix(), gamma)
        K_ref, k_ref = optimal_policy(system, gamma)
        np.testing.assert_allclose(K, K_ref, rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(k, k_ref, atol=1e-9)


def test_riccati_policy_with_a_goal_has_the_goal_offset() -> None:
    """A shifted reward -(s - x̄)ᵀQ(s - x̄) - (u - ū)ᵀR(u - ū): linear terms and cross terms."""
    A = np.array([[0.9, 0.2], [0.1, 1.1]])
    system = LQGSystem(A, np.array([[0.0], [1.0]]), np.eye(2), 1.0)
    shifted = system.with_goal(np.array([0.4, 0.2]))  # (I - A) x̄ = B·(-0.06)
    K, k = lqg_optimal_affine_policy(_dyn(system), -shifted.reward_matrix(), 0.8)
    K_ref, k_ref = optimal_policy(shifted, 0.8)
    np.testing.assert_allclose(K, K_ref, rtol=1e-8)
    np.testing.assert_allclose(k, k_ref, rtol=1e-8)


def test_greedy_policy_of_a_q_function_reward_is_its_policy() -> None:
    """γ = 0 with r = Q^π (a Q-function as reward, Fig 3.1 at x̄ = 0): the greedy policy is π."""
    system = LQGSystem(1.0, 1.0, 1.0, 1.0)
    K, _ = optimal_policy(system, 0.9)
    q = affine_policy_q(system, K, 0.9)
    K0, k0 = lqg_optimal_affine_policy(_dyn(system), q.H, 0.0)
    np.testing.assert_allclose(K0, K, rtol=1e-10)
    np.testing.assert_allclose(k0, 0.0, atol=1e-12)


def test_reward_convex_in_the_action_has_no_optimum() -> None:
    system = LQGSystem(1.0, 1.0, 1.0, 1.0)
    with pytest.raises(ParameterError, match="concave"):
        lqg_optimal_affine_policy(_dyn(system), system.reward_matrix(), 0.5)


def test_fit_linear_dynamics() -> None:
    rng = np.random.default_rng(0)
    A, B, c = np.array([[0.9, 0.1], [0.0, 0.8]]), np.array([[0.5], [1.0]]), np.array([0.1, -0.2])
    s, a = rng.normal(size=(50, 2)), rng.normal(size=(50, 1))
    dyn = fit_linear_dynamics(Triplets(s, a, s @ A.T + a @ B.T + c))
    np.testing.assert_allclose(dyn.A, A, atol=1e-10)
    np.testing.assert_allclose(dyn.B, B, atol=1e-10)
    np.testing.assert_allclose(dyn.c, c, atol=1e-10)
    assert dyn.source == "fitted"
    with pytest.raises(IllConditionedError, match="rank"):
        fit_linear_dynamics(Triplets(s, s[:, :1], s))


def test_presets() -> None:
    assert set(IRL_PRESETS) == {"recover-expert", "thesis-literal"}
    rng = np.random.default_rng
    default = scalar_lqg_irl_problem(0.4, rng=rng(0))
    literal = scalar_lqg_irl_problem(0.4, rng=rng(0), preset="thesis-literal")
    assert (default.q_dim, default.n_params) == (6, 2)  # ψ lin + const, π = η[s; 1]
    assert (literal.q_dim, literal.n_params) == (3, 1)  # ψ = [s², a², sa], π = ηs
    assert default.info["preset"] == "recover-expert" and literal.info["preset"] == "thesis-literal"
    assert default.distance == literal.distance == "w2"
    over = scalar_lqg_irl_problem(0.4, rng=rng(0), preset="thesis-literal", policy_offset=True)
    assert (over.q_dim, over.n_params) == (3, 2)
    with pytest.raises(ParameterError, match="preset"):
        scalar_lqg_irl_problem(0.4, rng=rng(0), preset="printed")  # type: ignore[arg-type]


def test_literal_spurious_zero_is_flagged_and_recover_expert_is_not() -> None:
    """Issue 9's measured case: literal x̄ = 0.4, data seed 1 → γ* = 0, F* ≈ 0, greedy gain
    ≈ -0.116 vs the expert's -0.588: flagged (after further starts). The default formulation on
    the same data recovers the expert."""
    lit = solve_irl_grid_refine(
        scalar_lqg_irl_problem(0.4, rng=np.random.default_rng(1), preset="thesis-literal")
    )
    assert lit.value < 1e-4 and lit.flagged
    v = lit.validation
    assert v is not None and v.gain_error is not None and v.gain_error > 0.25
    assert v.policy_gain is not None and v.policy_gain[0][0] == pytest.approx(-0.116, abs=0.01)
    assert "FLAGGED" in v.message and "F* ≈ 0" in v.message
    assert lit.settings["validation_restarts"]["tried"] > 0
    ok = solve_irl_grid_refine(scalar_lqg_irl_problem(0.4, rng=np.random.default_rng(1)))
    assert not ok.flagged
    assert ok.validation is not None and ok.validation.gain_error is not None
    assert ok.validation.gain_error < 0.01
    assert ok.gamma == pytest.approx(0.9, abs=0.02) and ok.theta[0] > 0.99


def test_no_further_starts_when_disabled() -> None:
    lit = solve_irl_grid_refine(
        scalar_lqg_irl_problem(0.4, rng=np.random.default_rng(1), preset="thesis-literal"),
        options=OuterOptions(validation_restarts=0),
    )
    assert lit.flagged and lit.settings["validation_restarts"]["tried"] == 0


def _with(p: IRLProblem, **over: object) -> IRLProblem:
    import dataclasses

    kw = {f.name: getattr(p, f.name) for f in dataclasses.fields(p) if f.init}
    kw.update(over)
    return IRLProblem(**kw)  # type: ignore[arg-type]


def test_forward_learner_oracle_and_unavailable() -> None:
    base = scalar_lqg_irl_problem(0.0, rng=np.random.default_rng(0), preset="thesis-literal")
    expert = base.expert

    p = _with(base, dynamics=None, policy_oracle=lambda theta, gamma: expert)
    v = p.validate(np.array([0.0, 1.0]), 0.0, 1e-6)
    assert v.method == "forward_learner" and not v.flagged and v.w2_mean == pytest.approx(0.0)
    bad = _with(base, dynamics=None, policy_oracle=lambda theta, gamma: lambda s: 0.0 * s)
    v = bad.validate(np.array([0.0, 1.0]), 0.0, 1e-6)
    assert v.flagged and v.w2_relative == pytest.approx(1.0)
    none = _with(base, dynamics=None).validate(np.array([0.0, 1.0]), 0.0, 1.0)
    assert none.method == "unavailable" and not none.flagged
    with pytest.raises(ParameterError, match="validation_tol"):
        _with(base, validation_tol=0.0)
    with pytest.raises(ParameterError, match="dynamics"):
        _with(base, dynamics="A")


def test_validation_dict_round_trip_and_type_checks() -> None:
    p = scalar_lqg_irl_problem(0.0, rng=np.random.default_rng(0))
    v = p.validate(np.array([0.0, 1.0]), 0.0, 1e-6)
    assert v.method == "lqg_riccati" and not v.flagged
    assert IRLValidation.from_dict(v.to_dict()) == v
    d = v.to_dict()
    for key, bad in (("flagged", "false"), ("tolerance", -1), ("w2_mean", "0"), ("method", 1)):
        with pytest.raises(ParameterError):
            IRLValidation.from_dict({**d, key: bad})
    with pytest.raises(ParameterError, match="keys"):
        IRLValidation.from_dict({k: x for k, x in d.items() if k != "message"})


@pytest.mark.slow
def test_recover_expert_default_recovers_the_expert_on_20_seeds() -> None:
    """Issue 9: the default formulation gets 20/20 data seeds right at x̄ = 0.4 (W₂)."""
    for seed in range(20):
        r = solve_irl_grid_refine(scalar_lqg_irl_problem(0.4, rng=np.random.default_rng(seed)))
        assert not r.flagged, (seed, r.validation)
