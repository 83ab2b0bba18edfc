"""Tests of the linear Gaussian policy: closed-form density and score, layout, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.stats
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.errors import NonFiniteError, ParameterError, ShapeError
from frugalrl.features.quadratic import quadratic_features
from frugalrl.rl.policies import LinearGaussianPolicy


def test_scalar_thesis_policy_is_eta_times_s() -> None:
    pol = LinearGaussianPolicy(1, 1, params=np.array([-0.588]), std=0.3)
    s = np.array([[-1.0], [0.0], [0.5]])
    np.testing.assert_allclose(pol.mean(s), -0.588 * s)
    np.testing.assert_allclose(pol(s), pol.mean(s))
    assert pol.n_params == 1
    np.testing.assert_allclose(pol.stds, [0.3])


def test_parameter_layout_row_major_gain_then_log_std() -> None:
    eta = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, np.log(0.5), np.log(2.0)])
    pol = LinearGaussianPolicy(3, 2, params=eta, learn_std=True)
    np.testing.assert_array_equal(pol.gain, [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]])
    np.testing.assert_allclose(pol.stds, [0.5, 2.0])
    x = np.array([[1.0, 0.0, -1.0]])
    np.testing.assert_allclose(pol.mean(x), [[1.0 - 3.0, 4.0 - 6.0]])


def test_default_params_are_zero_gain_and_initial_std() -> None:
    pol = LinearGaussianPolicy(2, 1, std=0.7, learn_std=True)
    np.testing.assert_allclose(pol.params, [0.0, 0.0, np.log(0.7)])
    np.testing.assert_allclose(pol.stds, [0.7])


def test_log_prob_matches_scipy() -> None:
    rng = np.random.default_rng(0)
    pol = LinearGaussianPolicy(2, 2, params=rng.normal(size=4), std=np.array([0.3, 1.5]))
    obs = rng.normal(size=(7, 2))
    act = rng.normal(size=(7, 2))
    mu = obs @ pol.gain.T
    expected = scipy.stats.norm.logpdf(act, mu, [0.3, 1.5]).sum(axis=1)
    np.testing.assert_allclose(pol.log_prob(obs, act), expected, rtol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    k=st.integers(1, 3),
    m=st.integers(1, 2),
    learn_std=st.booleans(),
    seed=st.integers(0, 2**16),
)
def test_grad_log_prob_matches_finite_differences(
    k: int, m: int, learn_std: bool, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    n_params = m * k + (m if learn_std else 0)
    eta = rng.normal(size=n_params) * 0.5
    pol = LinearGaussianPolicy(k, m, params=eta, std=0.8, learn_std=learn_std)
    obs = rng.normal(size=(5, k))
    act = pol.sample(obs, rng)
    grad = pol.grad_log_prob(obs, act)
    assert grad.shape == (5, n_params)
    h = 1e-6
    for j in range(n_params):
        e = np.zeros(n_params)
        e[j] = h
        fd = (
            pol.with_params(eta + e).log_prob(obs, act)
            - pol.with_params(eta - e).log_prob(obs, act)
        ) / (2 * h)
        np.testing.assert_allclose(grad[:, j], fd, rtol=1e-5, atol=1e-6)


def test_sample_statistics_and_determinism() -> None:
    pol = LinearGaussianPolicy(1, 1, params=np.array([2.0]), std=0.5)
    obs = np.ones((20_000, 1))
    a = pol.sample(obs, np.random.default_rng(1))
    assert abs(a.mean() - 2.0) < 0.02
    assert abs(a.std() - 0.5) < 0.02
    np.testing.assert_array_equal(a, pol.sample(obs, np.random.default_rng(1)))
    assert not np.array_equal(a, pol.sample(obs, np.random.default_rng(2)))


def test_custom_features() -> None:
    pol = LinearGaussianPolicy(
        3,
        1,
        params=np.array([1.0, 0.0, 2.0]),
        features=lambda x: quadratic_features(x, linear=True),
    )
    # quadratic_features of a scalar with linear=True: [s², s]; wrong k=3 must be caught.
    with pytest.raises(ShapeError, match="features must map"):
        pol.mean(np.array([[1.0]]))
    pol2 = LinearGaussianPolicy(
        2, 1, params=np.array([1.0, 2.0]), features=lambda x: quadratic_features(x, linear=True)
    )
    np.testing.assert_allclose(pol2.mean(np.array([[3.0]])), [[9.0 + 6.0]])


def test_one_dimensional_obs_is_one_column() -> None:
    pol = LinearGaussianPolicy(1, 1, params=np.array([0.5]))
    np.testing.assert_allclose(pol.mean(np.array([1.0, 2.0])), [[0.5], [1.0]])


def test_with_params_returns_new_policy_and_is_frozen() -> None:
    pol = LinearGaussianPolicy(1, 1)
    new = pol.with_params([1.5])
    assert pol.params[0] == 0.0 and new.params[0] == 1.5
    with pytest.raises(ValueError):
        pol.params[0] = 3.0  # read-only array


def test_to_dict_is_json_ready() -> None:
    import json

    d = LinearGaussianPolicy(2, 1, params=np.array([1.0, -1.0]), std=0.2).to_dict()
    assert json.loads(json.dumps(d))["params"] == [1.0, -1.0]


def test_bad_input() -> None:
    with pytest.raises(ParameterError, match="std must be > 0"):
        LinearGaussianPolicy(1, 1, std=0.0)
    with pytest.raises(ParameterError, match=">= 1"):
        LinearGaussianPolicy(0, 1)
    with pytest.raises(ShapeError, match="params must have 2 entries"):
        LinearGaussianPolicy(1, 1, params=np.array([1.0]), learn_std=True)
    pol = LinearGaussianPolicy(2, 1)
    with pytest.raises(NonFiniteError):
        pol.mean(np.array([[np.nan, 1.0]]))
    with pytest.raises(ShapeError, match="features must map"):
        pol.mean(np.ones((3, 3)))
    with pytest.raises(ShapeError, match="act has"):
        pol.log_prob(np.ones((3, 2)), np.ones((2, 1)))
    with pytest.raises(ShapeError, match="column"):
        pol.log_prob(np.ones((3, 2)), np.ones((3, 2)))
