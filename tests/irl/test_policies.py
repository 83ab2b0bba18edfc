"""Learner policy classes, expert fitting and the thesis's LQG settings builders."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.envs.lqg import LQGSystem, affine_policy_q, optimal_gain
from frugalrl.errors import EmptyDataError, IllConditionedError, ParameterError, ShapeError
from frugalrl.irl import (
    InnerOptions,
    expert_and_features,
    fit_expert_policy,
    lqg_irl_problem,
    potential_grid,
    scalar_lqg_irl_problem,
    solve_irl_grid_refine,
)
from frugalrl.irl.features import QuadraticFormFeatures
from frugalrl.irl.policies import LinearPolicyClass, ParametricPolicy


@settings(max_examples=25, deadline=None)
@given(d_s=st.integers(1, 3), d_a=st.integers(1, 2), offset=st.booleans(), seed=st.integers(0, 99))
def test_linear_policy_jacobian_by_finite_differences(
    d_s: int, d_a: int, offset: bool, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    cls = LinearPolicyClass.identity(d_s, d_a, offset=offset)
    assert isinstance(cls, ParametricPolicy)
    eta = rng.normal(size=cls.n_params)
    s = rng.normal(size=(5, d_s))
    J = cls.jacobian(eta, s)
    assert J.shape == (5, d_a, cls.n_params)
    h = 1e-6
    for k in range(cls.n_params):
        e = np.zeros(cls.n_params)
        e[k] = h
        fd = (cls.action(eta + e, s) - cls.action(eta - e, s)) / (2 * h)
        np.testing.assert_allclose(J[:, :, k], fd, atol=1e-8)


def test_fit_expert_policy_recovers_linear_expert() -> None:
    rng = np.random.default_rng(0)
    s = rng.normal(size=(50, 2))
    eta = np.array([[0.5, -1.0, 0.2]])
    a = np.hstack([s, np.ones((50, 1))]) @ eta.T
    pol = fit_expert_policy(s, a, LinearPolicyClass.identity(2, 1, offset=True))
    np.testing.assert_allclose(pol.eta, eta.reshape(-1), atol=1e-12)
    np.testing.assert_allclose(pol(s), a, atol=1e-12)
    plain = fit_expert_policy(s[:, 0], a[:, 0])
    assert plain.eta.shape == (1,)


def test_fit_expert_policy_bad_input() -> None:
    with pytest.raises(EmptyDataError):
        fit_expert_policy(np.zeros((0, 1)), np.zeros((0, 1)))
    with pytest.raises(ShapeError, match="rows"):
        fit_expert_policy(np.zeros((3, 1)), np.zeros((4, 1)))
    with pytest.raises(IllConditionedError, match="rank"):
        fit_expert_policy(
            np.ones((5, 1)), np.ones((5, 1)), LinearPolicyClass.identity(1, 1, offset=True)
        )
    with pytest.raises(ParameterError):
        LinearPolicyClass(0, 1)


def test_expert_and_features_of_the_scalar_setting() -> None:
    sys1 = LQGSystem(1.0, 1.0, 1.0, 1.0)
    expert, phi, info = expert_and_features(sys1, 0.0)
    K = optimal_gain(sys1, 0.9)[0, 0]
    assert abs(K - 0.588) < 1e-3  # (3.58)
    s, a = np.array([[0.4], [-0.9]]), np.array([[0.2], [0.1]])
    np.testing.assert_allclose(expert(s), -K * s)
    values = phi(s, a)
    np.testing.assert_allclose(values[:, 0], -(s[:, 0] ** 2) - a[:, 0] ** 2)
    q = affine_policy_q(sys1, np.array([[K]]), 0.9)
    np.testing.assert_allclose(values[:, 1], q(s, a))
    # The shifted expert: same gain, offset K·x̄ (ū = 0 when A = B = 1); its Q has linear terms.
    _, phi2, info2 = expert_and_features(sys1, 0.4)
    assert info2["shifted_gain"][0][0] == pytest.approx(K)
    assert info2["shifted_offset"][0] == pytest.approx(0.4 * K)
    H = phi2.matrices[1]
    assert abs(H[0, 2]) > 1e-3 and abs(H[2, 2]) > 1e-3
    _, phi3, _ = expert_and_features(sys1, 0.4, q_feature_policy="expert")
    assert not np.allclose(phi3.matrices[1], H)
    assert info["q_feature_gamma"] == 0.9


def test_scalar_builder_matches_fig31_setting() -> None:
    p = scalar_lqg_irl_problem(0.1, preset="thesis-literal", rng=np.random.default_rng(0))
    assert len(p.lstd) == 40 * 5 and p.irl_states.shape == (200, 1) and p.N == 200
    assert np.all(np.abs(p.irl_states) <= 1)
    assert np.all(np.abs(p.lstd.obs[:40]) <= 1)
    # Noise-free dynamics s' = s + a.
    np.testing.assert_allclose(p.lstd.next_obs, p.lstd.obs + p.lstd.acts)
    # The action noise has std 0.05 by default, std √0.05 when read as a variance.
    resid = p.lstd.acts - p.expert(p.lstd.obs)
    assert 0.035 < resid.std() < 0.065
    pv = scalar_lqg_irl_problem(
        0.1, preset="thesis-literal", rng=np.random.default_rng(0), noise_is_variance=True
    )
    assert 0.17 < (pv.lstd.acts - pv.expert(pv.lstd.obs)).std() < 0.28
    assert isinstance(p.reward_features, QuadraticFormFeatures)
    assert p.info["goal"] == [0.1] and p.info["action_noise_std"] == 0.05
    with pytest.raises(ParameterError, match="horizon"):
        scalar_lqg_irl_problem(
            0.1, preset="thesis-literal", rng=np.random.default_rng(0), horizon=0
        )
    with pytest.raises(ParameterError, match="process_noise"):
        scalar_lqg_irl_problem(
            0.1, preset="thesis-literal", rng=np.random.default_rng(0), process_noise=-1.0
        )


def test_options_change_the_features_and_policy_class() -> None:
    p = scalar_lqg_irl_problem(
        0.2, rng=np.random.default_rng(0), psi_linear=True, psi_constant=True, policy_offset=True
    )
    assert p.q_dim == 6 and p.n_params == 2
    np.testing.assert_allclose(p.fitted_expert_eta, [-0.5884, 0.0], atol=1e-3)


def test_pitch_control_like_system() -> None:
    """A 3-D LQG (the printed discretized pitch dynamics 3.61) runs end to end."""
    A = np.array([[-0.0639, 0.0165, 0.0], [-0.1150, -0.0792, 0.0], [-0.5565, 0.1773, 1.0]])
    B = np.array([[0.9745], [1.9913], [1.9599]])
    system = LQGSystem(A, B, np.diag([0.0, 0.0, 500.0]), np.eye(1))
    # An equilibrium goal of the printed system: pitch angle only, with ū = 0 (as envs.pitch
    # explains, the printed goal [0.7854, 0, 0.5236] is no equilibrium but costs the same).
    goal = np.array([0.0, 0.0, 0.5236])
    p = lqg_irl_problem(
        system,
        goal,
        rng=np.random.default_rng(0),
        psi_linear=True,
        psi_constant=True,
        policy_offset=False,
    )
    assert p.info["goal_action"] == [pytest.approx(0.0, abs=1e-12)]
    assert (p.state_dim, p.action_dim, p.q_dim, p.n_params) == (3, 1, 15, 3)
    grid = potential_grid(p, [0.0, 0.5], [0.0, 1.0])
    assert grid.solver == "exact"  # W₂ with d_η = 3: the cell enumeration
    general = potential_grid(
        p, [0.0, 0.5], [0.0, 1.0], solver="general", options=InnerOptions(n_restarts=3)
    )
    assert not np.any(np.isnan(grid.values))
    finite = np.isfinite(grid.values)
    assert np.all(general.values[finite] <= grid.values[finite] * (1 + 1e-6) + 1e-9)
    sq = lqg_irl_problem(
        system,
        goal,
        rng=np.random.default_rng(0),
        psi_linear=True,
        psi_constant=True,
        policy_offset=False,
        distance="w2_squared",
    )
    exact = potential_grid(sq, np.linspace(0, 0.9, 10), np.linspace(0, 1, 11))
    assert exact.solver == "exact" and np.all(np.isfinite(exact.values))
    res = solve_irl_grid_refine(sq, grid=exact)
    assert res.value <= exact.best()[2] + 1e-9
