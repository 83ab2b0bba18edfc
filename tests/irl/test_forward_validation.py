"""Forward validation of a learned reward (frugalrl.irl.forward_validation, issue 18 part 1).

The system is the one of examples/irl_own_system.py: a 2-D lightly damped oscillator with one
actuator and an LQR expert (γ = 0.9) acting with Gaussian noise 0.05.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np
import pytest

from frugalrl.data import Triplets
from frugalrl.envs.lqg import optimal_gain
from frugalrl.envs.lqg_env import LQGEnv
from frugalrl.errors import EmptyDataError, NonFiniteError, ParameterError, ShapeError
from frugalrl.features import RBFFeatures, make_features
from frugalrl.irl.forward_validation import (
    ForwardValidation,
    ForwardValidationConfig,
    forward_horizon,
    forward_validate,
)
from frugalrl.irl.validation import IRLValidation

A = np.array([[1.0, 0.2], [-0.1, 0.95]])
B = np.array([[0.0], [0.15]])
Q = np.diag([1.0, 0.3])
R = np.array([[0.2]])
GAMMA = 0.9
NOISE = 0.05

# make_features("quadratic") on [s1, s2, a]: s1², s2², a², s1 s2, s1 a, s2 a
THETA_TRUE = np.array([-1.0, -0.3, -0.2, 0.0, 0.0, 0.0])  # r = -sᵀQs - aᵀRa
THETA_WRONG = np.array([-1.0, -0.3, 0.2, 0.0, 0.0, 0.0])  # rewards large actions

GAIN_TOL = 0.05
"""Stated tolerance: the trained gain within 5 % (Frobenius, relative) of the expert's."""

SMALL = ForwardValidationConfig(samples=30_000, trajectories_per_update=50)
"""A small budget for the tests that only check that a result comes out."""


def make_env(horizon: int = 10) -> LQGEnv:
    return LQGEnv(A=A, B=B, Q=Q, R=R, horizon=horizon, dtype=np.float64)


@pytest.fixture(scope="module")
def expert_gain() -> np.ndarray:
    """``-K`` of the expert ``u = -K x`` (LQR at γ = 0.9)."""
    return -np.asarray(optimal_gain(make_env().system, GAMMA))


@pytest.fixture(scope="module")
def demos(expert_gain: np.ndarray) -> Triplets:
    """30 episodes of 10 steps of the noisy expert from x0 ~ U[-1, 1]² (seeded)."""
    rng = np.random.default_rng(0)
    x = rng.uniform(-1.0, 1.0, size=(30, 2))
    obs, acts, nxt = [], [], []
    for _ in range(10):
        u = x @ expert_gain.T + NOISE * rng.standard_normal((30, 1))
        x_next = x @ A.T + u @ B.T
        obs.append(x)
        acts.append(u)
        nxt.append(x_next)
        x = x_next
    return Triplets(np.vstack(obs), np.vstack(acts), np.vstack(nxt))


@pytest.fixture(scope="module")
def quadratic() -> Any:
    return make_features("quadratic")


def _gain(fv: ForwardValidation, states: np.ndarray) -> np.ndarray:
    """The linear part of the affine least-squares fit of the policy's actions on ``states``."""
    assert fv.policy is not None
    X = np.hstack([states, np.ones((states.shape[0], 1))])
    coef, *_ = np.linalg.lstsq(X, fv.policy(states), rcond=None)
    return np.asarray(coef[:-1].T)


def _finite_and_json(fv: ForwardValidation) -> None:
    d = fv.to_dict()
    json.dumps(d, allow_nan=False)  # no NaN / inf anywhere
    assert "\n" not in fv.message
    for name in ("gap_to_fit", "gain_error"):
        v = getattr(fv, name)
        assert v is None or math.isfinite(v)
    assert 0.0 <= fv.clipped_fraction <= 1.0


# -- recovery and flagging ------------------------------------------------------------------------


def test_true_reward_recovers_expert_gain(
    demos: Triplets, quadratic: Any, expert_gain: np.ndarray
) -> None:
    fv = forward_validate(quadratic, THETA_TRUE, GAMMA, demos, seed=0)
    _finite_and_json(fv)
    assert not fv.flagged, fv.message
    assert fv.gap_to_fit is not None and fv.gap_to_fit < fv.tolerance
    err = np.linalg.norm(_gain(fv, np.asarray(demos.obs)) - expert_gain) / np.linalg.norm(
        expert_gain
    )
    assert err < GAIN_TOL, (err, fv.message)
    assert fv.environment == "linear dynamics fitted to 300 demonstration rows"
    assert fv.horizon == forward_horizon(GAMMA) == 29
    assert 0 < fv.samples <= ForwardValidationConfig().samples
    assert fv.clipped_fraction == 0.0
    assert fv.message.startswith("the policy the forward learner")
    np.testing.assert_allclose(
        np.asarray(fv.policy_gain), _gain(fv, np.asarray(demos.obs)), atol=1e-12
    )
    v = fv.to_validation()
    assert v.method == "forward_learner" and not v.flagged and v.w2_relative == fv.gap_to_fit
    assert IRLValidation.from_dict(v.to_dict()).to_dict() == v.to_dict()


def test_wrong_reward_is_flagged(demos: Triplets, quadratic: Any) -> None:
    fv = forward_validate(quadratic, THETA_WRONG, GAMMA, demos, seed=0)
    _finite_and_json(fv)
    assert fv.flagged
    assert fv.gap_to_fit is not None and fv.gap_to_fit > 0.5
    assert fv.message.startswith("FLAGGED")


def test_non_quadratic_features_give_a_finite_result(demos: Triplets) -> None:
    rbf = RBFFeatures.grid([-1.0, -1.0, -1.5], [1.0, 1.0, 1.5], 3, width=0.8)  # on [s; a]
    theta = np.random.default_rng(1).normal(size=27)
    fv = forward_validate(rbf, theta, 0.8, demos, config=SMALL, seed=0)
    _finite_and_json(fv)
    assert fv.policy is not None and fv.gap_to_fit is not None
    assert np.all(np.isfinite(fv.policy(np.asarray(demos.obs))))
    assert isinstance(fv.flagged, bool)


def test_gamma_zero_is_one_step(demos: Triplets, quadratic: Any) -> None:
    fv = forward_validate(quadratic, THETA_TRUE, 0.0, demos, config=SMALL, seed=0)
    _finite_and_json(fv)
    assert fv.horizon == 1
    # γ = 0: the greedy action of -sᵀQs - 0.2 a² is a = 0, far from the expert
    assert fv.flagged
    assert fv.policy is not None
    assert np.max(np.abs(fv.policy(np.asarray(demos.obs)))) < 0.1


def test_same_seed_same_result(demos: Triplets, quadratic: Any) -> None:
    a = forward_validate(quadratic, THETA_TRUE, GAMMA, demos, config=SMALL, seed=3)
    b = forward_validate(quadratic, THETA_TRUE, GAMMA, demos, config=SMALL, seed=3)
    c = forward_validate(quadratic, THETA_TRUE, GAMMA, demos, config=SMALL, seed=4)
    assert a.policy is not None and b.policy is not None
    s = np.asarray(demos.obs)
    np.testing.assert_array_equal(a.policy(s), b.policy(s))
    assert a.to_dict() == b.to_dict()
    assert a.policy_params != c.policy_params


def test_diverging_learner_is_flagged_without_nan(demos: Triplets) -> None:
    def phi(s: np.ndarray, a: np.ndarray) -> np.ndarray:
        with np.errstate(over="ignore"):
            return np.hstack([np.exp(300.0 * s[:, :1]), -(a**2)])  # inf once s1 > ~2.4

    fv = forward_validate(phi, np.array([1.0, 0.1]), GAMMA, demos, config=SMALL, seed=0)
    _finite_and_json(fv)
    assert fv.flagged and fv.policy is None and fv.gap_to_fit is None
    assert "diverged" in fv.message
    v = fv.to_validation()
    assert v.flagged and v.w2_mean is None and v.policy_gain is None


def test_states_are_clipped_to_the_box(demos: Triplets) -> None:
    quad_lin = make_features("quadratic", linear=True)
    # a reward for driving s1 far away: the model clips the states instead of overflowing
    theta = np.zeros(9)
    theta[6] = 10.0  # + 10 s1
    theta[2] = -0.01  # - 0.01 a²
    config = ForwardValidationConfig(samples=30_000, trajectories_per_update=50, box_scale=1.2)
    fv = forward_validate(quad_lin, theta, GAMMA, demos, config=config, seed=0)
    _finite_and_json(fv)
    assert fv.clipped_fraction > 0
    assert "clipped" in fv.message
    assert fv.flagged


# -- a user env -----------------------------------------------------------------------------------


def test_env_path_on_lqg_env(demos: Triplets, quadratic: Any) -> None:
    env = make_env()
    config = ForwardValidationConfig(samples=2_000, trajectories_per_update=10, horizon=10)
    fv = forward_validate(quadratic, THETA_TRUE, GAMMA, demos, config=config, env=env, seed=0)
    _finite_and_json(fv)
    assert fv.environment == "the env LQGEnv"
    assert fv.policy is not None and fv.samples == 2_000
    assert fv.clipped_fraction == 0.0
    assert env.state is None  # the env passed is copied, never stepped


# -- bad input ------------------------------------------------------------------------------------


def _one_line(exc: pytest.ExceptionInfo[BaseException]) -> None:
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    ("theta", "gamma", "error"),
    [
        (np.zeros(5), GAMMA, ShapeError),
        (np.zeros(7), GAMMA, ShapeError),
        (np.array([]), GAMMA, ShapeError),
        (THETA_TRUE, 1.0, ParameterError),
        (THETA_TRUE, -0.1, ParameterError),
        (THETA_TRUE, float("nan"), ParameterError),
        (THETA_TRUE, True, ParameterError),
        (np.r_[np.nan, THETA_TRUE[1:]], GAMMA, NonFiniteError),
        (np.r_[np.inf, THETA_TRUE[1:]], GAMMA, NonFiniteError),
    ],
)
def test_bad_theta_or_gamma(
    demos: Triplets, quadratic: Any, theta: np.ndarray, gamma: float, error: type[Exception]
) -> None:
    with pytest.raises(error) as exc:
        forward_validate(quadratic, theta, gamma, demos, config=SMALL, seed=0)
    _one_line(exc)


@pytest.mark.parametrize("seed", [-1, 1.5, True, None])
def test_bad_seed(demos: Triplets, quadratic: Any, seed: Any) -> None:
    with pytest.raises(ParameterError) as exc:
        forward_validate(quadratic, THETA_TRUE, GAMMA, demos, config=SMALL, seed=seed)
    _one_line(exc)


def test_bad_policy_features_and_env(demos: Triplets, quadratic: Any) -> None:
    from frugalrl.errors import ConfigError
    from frugalrl.irl.policies import LinearPolicyClass

    with pytest.raises(ShapeError):
        forward_validate(
            quadratic,
            THETA_TRUE,
            GAMMA,
            demos,
            policy_features=LinearPolicyClass.identity(2, 2),
            config=SMALL,
            seed=0,
        )
    bad: Any = object()
    with pytest.raises(ParameterError):
        forward_validate(
            quadratic, THETA_TRUE, GAMMA, demos, policy_features=bad, config=SMALL, seed=0
        )
    with pytest.raises(ConfigError):
        forward_validate(quadratic, THETA_TRUE, GAMMA, demos, env=bad, config=SMALL, seed=0)
    with pytest.raises(ShapeError):  # a 3-D state env for 2-D demonstrations
        three = LQGEnv(A=np.eye(3), B=np.ones((3, 1)), Q=np.eye(3), R=np.eye(1))
        forward_validate(quadratic, THETA_TRUE, GAMMA, demos, env=three, config=SMALL, seed=0)


def test_empty_demonstrations(quadratic: Any) -> None:
    empty = Triplets(np.zeros((0, 2)), np.zeros((0, 1)), np.zeros((0, 2)))
    with pytest.raises(EmptyDataError) as exc:
        forward_validate(quadratic, THETA_TRUE, GAMMA, empty, seed=0)
    _one_line(exc)


def test_budget_below_one_trajectory(demos: Triplets, quadratic: Any) -> None:
    with pytest.raises(ParameterError) as exc:
        forward_validate(
            quadratic,
            THETA_TRUE,
            GAMMA,
            demos,
            config=ForwardValidationConfig(samples=10),
            seed=0,
        )
    _one_line(exc)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"samples": 0},
        {"samples": 1.5},
        {"horizon": 0},
        {"max_horizon": True},
        {"trajectories_per_update": 0},
        {"learning_rate": 0.0},
        {"learning_rate": float("nan")},
        {"learning_rate": 0.01, "final_learning_rate": 0.1},
        {"policy_std": -1.0},
        {"average_last": 0.0},
        {"average_last": 1.5},
        {"baseline_decay": 1.0},
        {"box_scale": 0.5},
        {"tolerance": 0.0},
        {"process_noise": 1},
        {"learning_rate": "fast"},
        {"box_scale": float("inf")},
        {"average_last": None},
    ],
)
def test_bad_config(kwargs: dict[str, Any]) -> None:
    with pytest.raises(ParameterError) as exc:
        ForwardValidationConfig(**kwargs)
    _one_line(exc)


def test_forward_horizon() -> None:
    assert forward_horizon(0.0) == 1
    assert forward_horizon(0.5) == 5  # 0.5^5 < 0.05 <= 0.5^4
    assert forward_horizon(0.9) == 29
    assert forward_horizon(0.99) == 30
    assert forward_horizon(0.99, max_horizon=50) == 50
    with pytest.raises(ParameterError):
        forward_horizon(1.0)
