"""GIRL and Σ-GIRL against closed forms and on the scalar LQG."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.errors import EmptyDataError, ShapeError
from frugalrl.irl import scalar_lqg_irl_problem
from frugalrl.irl.baselines import (
    behavioural_cloning,
    demonstrations_from_problem,
    girl,
    policy_gradient_jacobians,
    sigma_girl,
)


def test_girl_closed_form_two_features() -> None:
    # D = [d0, d1] columns; ω = (λ, 1-λ) minimizes ‖λ d0 + (1-λ) d1‖²:
    d0, d1 = np.array([1.0, 0.0]), np.array([-1.0, 2.0])
    lam = float((d1 @ (d1 - d0)) / ((d0 - d1) @ (d0 - d1)))
    res = girl(np.stack([d0, d1], axis=1))
    np.testing.assert_allclose(res.weights, [lam, 1 - lam], atol=1e-6)
    # A feature with a zero gradient gets all the weight.
    res = girl(np.array([[0.0, 1.0], [0.0, 2.0]]))
    np.testing.assert_allclose(res.weights, [1.0, 0.0], atol=1e-6)
    assert res.gradient_norm < 1e-6


def test_sigma_girl_weighs_gradients_by_their_uncertainty() -> None:
    rng = np.random.default_rng(0)
    x = rng.standard_normal((200, 2))
    noise = np.vstack([x, -x])  # exactly zero-mean
    # Feature 0: gradient (0.2, 0) estimated with std 3 (statistically zero); feature 1: a
    # smaller gradient (0.05, 0) estimated with std 0.01 (certainly non-zero).
    J0 = np.array([0.2, 0.0]) + 3.0 * noise
    J1 = np.array([0.05, 0.0]) + 0.01 * noise
    jac = np.stack([J0, J1], axis=2)
    np.testing.assert_allclose(girl(jac).weights, [0.0, 1.0], atol=1e-6)
    res = sigma_girl(jac)
    np.testing.assert_allclose(res.weights, [1.0, 0.0], atol=1e-3)
    assert res.method == "sigma_girl"


def test_girl_on_scalar_lqg_recovers_the_real_reward() -> None:
    # At γ^E the expert is optimal for r₀ = -s² - a², not for its Q-function used as a reward.
    p = scalar_lqg_irl_problem(
        0.0, rng=np.random.default_rng(0), psi_linear=True, psi_constant=True, policy_offset=True
    )
    d = demonstrations_from_problem(p)
    s, a = d.flat()
    pol = behavioural_cloning(s, a, offset=True).to_policy()
    jac = policy_gradient_jacobians(d, pol.grad_log_prob, p.reward_features, 0.9)
    assert jac.shape == (40, 2, 2)
    assert girl(jac).weights[0] > 0.9
    assert sigma_girl(jac).weights[0] > 0.8


def test_girl_bad_input() -> None:
    with pytest.raises(EmptyDataError):
        girl(np.zeros((0, 0)))
    with pytest.raises(ShapeError):
        sigma_girl(np.zeros((2, 2)))
    with pytest.raises(ShapeError):
        sigma_girl(np.zeros((1, 2, 2)))
