"""Tests of REINFORCE: the gradient estimator against hand-computed values and a closed form,
learnability on the scalar LQG, the sample budget, determinism, both rollout back-ends and bad
input."""

from __future__ import annotations

import json
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from frugalrl.envs.lqg import BatchedLQG, LQGSystem, lqg_reward, optimal_gain
from frugalrl.errors import ConfigError, NonFiniteError, ParameterError, ShapeError
from frugalrl.rl.policies import LinearGaussianPolicy
from frugalrl.rl.reinforce import (
    BatchRollout,
    GymnasiumRollout,
    LearningCurve,
    ReinforceConfig,
    policy_gradient,
    reinforce,
)

SCALAR = LQGSystem(1.0, 1.0, 1.0, 1.0)


def scalar_env() -> BatchedLQG:
    return BatchedLQG(SCALAR)


def imitation_reward(kappa: float) -> Any:
    """``r = -(a - κ s)²``: maximized by ``π(s) = κ s``."""

    def reward(obs: np.ndarray, act: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        return np.asarray(-((act[:, 0] - kappa * obs[:, 0]) ** 2))

    return reward


# -- the estimator --------------------------------------------------------------------------------


def test_policy_gradient_hand_computed() -> None:
    # n = 2 trajectories, H = 2 steps, one parameter.
    scores = np.array([[[1.0], [2.0]], [[-1.0], [0.5]]])
    rewards = np.array([[1.0, 2.0], [0.0, 4.0]])
    gamma = 0.5
    R = np.array([1.0 + 0.5 * 2.0, 0.0 + 0.5 * 4.0])  # [2, 2]
    S = np.array([3.0, -0.5])
    none = policy_gradient(scores, rewards, gamma, baseline="none")
    np.testing.assert_allclose(none, [np.mean(R * S)])  # (2.43): (6 - 1) / 2
    np.testing.assert_allclose(none, [2.5])
    # Equal returns: both batch baselines remove them entirely.
    np.testing.assert_allclose(policy_gradient(scores, rewards, gamma, baseline="mean"), [0.0])
    np.testing.assert_allclose(policy_gradient(scores, rewards, gamma, baseline="optimal"), [0.0])
    # G(PO)MDP without baseline: Σ_t γ^t r_t · Σ_{k≤t} score_k, averaged over trajectories.
    g0 = 1.0 * 1.0 + 0.5 * 2.0 * (1.0 + 2.0)
    g1 = 0.0 * -1.0 + 0.5 * 4.0 * (-1.0 + 0.5)
    np.testing.assert_allclose(
        policy_gradient(scores, rewards, gamma, baseline="none", estimator="gpomdp"),
        [(g0 + g1) / 2],
    )


def test_policy_gradient_optimal_baseline_formula() -> None:
    scores = np.array([[[1.0]], [[2.0]], [[-1.0]]])
    rewards = np.array([[1.0], [3.0], [-2.0]])
    S, R = scores[:, 0, 0], rewards[:, 0]
    b = np.sum(S**2 * R) / np.sum(S**2)
    np.testing.assert_allclose(
        policy_gradient(scores, rewards, 0.9, baseline="optimal"), [np.mean((R - b) * S)]
    )


def test_policy_gradient_mask_ignores_ended_steps() -> None:
    scores = np.array([[[1.0], [100.0]]])
    rewards = np.array([[2.0, 1e6]])
    valid = np.array([[True, False]])
    np.testing.assert_allclose(
        policy_gradient(scores, rewards, 0.9, valid=valid, baseline="none"), [2.0]
    )


@pytest.mark.parametrize("estimator", ["reinforce", "gpomdp"])
@pytest.mark.parametrize("baseline", ["none", "mean", "optimal"])
def test_gradient_matches_closed_form(estimator: str, baseline: str) -> None:
    """H = 1, r = -(a - κ s)², s ~ U[-1, 1], a ~ N(η s, σ²): ∇J = -2 (η - κ) E[s²] = -2(η - κ)/3."""
    from frugalrl.rl.reinforce import _rollout, _scores

    eta, kappa = 0.2, -0.3
    pol = LinearGaussianPolicy(1, 1, params=np.array([eta]), std=0.5)
    env = scalar_env()
    rng = np.random.default_rng(3)
    batch = _rollout(
        env,
        pol,
        env.reset(200_000, rng),
        1,
        rng,
        imitation_reward(kappa),
        deterministic=False,
        what="test",
    )
    g = policy_gradient(
        _scores(pol, batch), batch.rewards, 0.9, baseline=baseline, estimator=estimator
    )  # type: ignore[arg-type]
    assert g[0] == pytest.approx(-2 * (eta - kappa) / 3, abs=0.02)


def test_policy_gradient_bad_shapes() -> None:
    with pytest.raises(ShapeError, match="rewards have shape"):
        policy_gradient(np.ones((2, 3, 1)), np.ones((2, 2)), 0.9)
    with pytest.raises(ShapeError, match="valid has shape"):
        policy_gradient(np.ones((2, 3, 1)), np.ones((2, 3)), 0.9, valid=np.ones((2, 2)))
    with pytest.raises(ParameterError, match="gamma"):
        policy_gradient(np.ones((2, 3, 1)), np.ones((2, 3)), 1.5)


# -- learnability ---------------------------------------------------------------------------------

#: Learnability preset for the scalar LQG (A = B = Q = R = 1, γ = 0.9, η* = -0.5884): 20 fixed
#: initial states as in §3.4.3.1, H = 30 (the H-step optimum with σ = 0.3 is -0.5873, within
#: 0.002 of η*), plain gradient ascent (2.38) with clipping (the gradient at η = 0 is ≈ -135,
#: near η* ≈ 1) and an exponentially decaying step.
LQG_PRESET = ReinforceConfig(
    sample_budget=120_000,
    horizon=30,
    trajectories_per_update=20,
    gamma=0.9,
    learning_rate=0.02,
    lr_schedule="exponential",
    lr_decay=0.99,
    max_grad_norm=10.0,
    fixed_init_states=20,
    eval_every=10,
)


def test_learns_optimal_lqg_gain() -> None:
    """REINFORCE recovers the expert gain of the scalar LQG (3.58): |η - η*| < 0.05.

    Budget 120 000 samples (200 updates of 20 trajectories × 30 steps) from η = 0, σ = 0.3.
    Measured (seeds 0-9): final error ≤ 0.027, every run within 0.05 for good after at most
    80 400 samples; ≈ 0.35 s per run on one core (timed in benchmarks/, not here).
    """
    eta_star = -float(optimal_gain(SCALAR, 0.9)[0, 0])
    assert eta_star == pytest.approx(-0.588, abs=1e-3)
    pol = LinearGaussianPolicy(1, 1, std=0.3)
    for seed in range(3):
        res = reinforce(scalar_env(), pol, LQG_PRESET, seed=seed)
        assert res.samples_used == LQG_PRESET.sample_budget
        assert abs(res.policy.params[0] - eta_star) < 0.05
        # the evaluation return improves from the initial (marginally stable) policy
        assert res.curve.eval_return[-1] > res.curve.eval_return[0] + 1.0


def test_trains_on_custom_reward_and_evaluates_on_another() -> None:
    """Learning on ``-(a + 0.3 s)²`` with γ = 0, H = 1 drives η to -0.3 in 2 000 samples, while
    the curve records the real LQG return (γ = 0.9, 10 steps) of the mean policy, exactly.

    Measured over seeds 0-29 with this preset: final |η + 0.3| ≤ 0.015 (0.02 s per run)."""
    cfg = ReinforceConfig(
        sample_budget=2_000,
        horizon=1,
        trajectories_per_update=20,
        gamma=0.0,
        learning_rate=0.5,
        lr_schedule="exponential",
        lr_decay=0.97,
        eval_every=5,
        eval_horizon=10,
        eval_gamma=0.9,
    )
    eval_states = np.linspace(-1, 1, 7).reshape(-1, 1)
    res = reinforce(
        scalar_env(),
        LinearGaussianPolicy(1, 1, std=0.1),
        cfg,
        seed=0,
        reward_fn=imitation_reward(-0.3),
        eval_states=eval_states,
    )
    assert res.policy.params[0] == pytest.approx(-0.3, abs=0.03)
    # Noise-free LQG, deterministic policy u = ηs: s_t = (1+η)^t s_0, r_t = -(1+η²) s_t².
    t = np.arange(10)
    for eta, value in zip(res.curve.params[:, 0], res.curve.eval_return, strict=True):
        expected = (
            -np.mean(eval_states[:, 0] ** 2) * (1 + eta**2) * np.sum(0.9**t * (1 + eta) ** (2 * t))
        )
        assert value == pytest.approx(expected, rel=1e-10)


def test_eval_reward_fn_is_used() -> None:
    cfg = ReinforceConfig(
        sample_budget=40, horizon=2, trajectories_per_update=10, eval_horizon=3, eval_gamma=1.0
    )
    res = reinforce(
        scalar_env(),
        LinearGaussianPolicy(1, 1),
        cfg,
        seed=0,
        eval_reward_fn=lambda o, a, n: np.full(o.shape[0], 2.0),
    )
    np.testing.assert_allclose(res.curve.eval_return, 6.0)


@pytest.mark.parametrize("optimizer", ["sgd", "adam"])
@pytest.mark.parametrize("estimator", ["reinforce", "gpomdp"])
def test_optimizers_and_estimators_converge_on_imitation(optimizer: str, estimator: str) -> None:
    """Measured over seeds 0-29: final |η + 0.3| ≤ 0.016 for every combination."""
    cfg = ReinforceConfig(
        sample_budget=2_000,
        horizon=1,
        trajectories_per_update=20,
        gamma=0.0,
        learning_rate=0.5 if optimizer == "sgd" else 0.05,
        lr_schedule="exponential",
        lr_decay=0.97,
        optimizer=optimizer,  # type: ignore[arg-type]
        estimator=estimator,  # type: ignore[arg-type]
        eval_every=50,
    )
    res = reinforce(
        scalar_env(),
        LinearGaussianPolicy(1, 1, std=0.1),
        cfg,
        seed=1,
        reward_fn=imitation_reward(-0.3),
    )
    assert res.policy.params[0] == pytest.approx(-0.3, abs=0.03)


def test_learns_std_too() -> None:
    cfg = ReinforceConfig(
        sample_budget=4_000,
        horizon=1,
        trajectories_per_update=40,
        gamma=0.0,
        learning_rate=0.1,
        eval_every=100,
    )
    pol = LinearGaussianPolicy(1, 1, std=0.5, learn_std=True)
    res = reinforce(scalar_env(), pol, cfg, seed=0, reward_fn=imitation_reward(0.4))
    # The imitation reward penalizes the variance: σ must shrink.
    assert res.policy.stds[0] < 0.5
    assert res.policy.params[0] == pytest.approx(0.4, abs=0.1)


# -- budget, schedule, bookkeeping ----------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(
    budget=st.integers(1, 400),
    horizon=st.integers(1, 12),
    n=st.integers(1, 9),
    every=st.integers(1, 4),
)
def test_budget_is_never_exceeded(budget: int, horizon: int, n: int, every: int) -> None:
    if budget < horizon:
        with pytest.raises(ParameterError, match="sample_budget"):
            ReinforceConfig(sample_budget=budget, horizon=horizon)
        return
    cfg = ReinforceConfig(
        sample_budget=budget,
        horizon=horizon,
        trajectories_per_update=n,
        eval_every=every,
        n_eval_states=2,
        learning_rate=1e-3,
    )
    res = reinforce(scalar_env(), LinearGaussianPolicy(1, 1), cfg, seed=0)
    assert res.samples_used <= budget
    assert res.samples_used == horizon * (budget // horizon)  # only whole trajectories are left
    s = res.curve.samples
    assert s[0] == 0 and s[-1] == res.samples_used and np.all(np.diff(s) > 0)
    assert res.curve.updates[-1] == res.n_updates
    assert res.curve.params.shape == (s.size, 1)


def test_step_size_schedules() -> None:
    c = ReinforceConfig(learning_rate=0.4)
    assert c.step_size(7) == 0.4
    c = replace(c, lr_schedule="inv_sqrt")
    assert c.step_size(3) == pytest.approx(0.2)
    c = replace(c, lr_schedule="exponential", lr_decay=0.5)
    assert c.step_size(2) == pytest.approx(0.1)


def test_gradient_clipping_bounds_the_step() -> None:
    cfg = ReinforceConfig(
        sample_budget=30,
        horizon=30,
        trajectories_per_update=1,
        learning_rate=0.01,
        max_grad_norm=1.0,
        baseline="none",
    )
    res = reinforce(scalar_env(), LinearGaussianPolicy(1, 1, std=0.3), cfg, seed=0)
    assert res.grad_norm[0] > 1.0  # the raw gradient at η = 0 is large ...
    assert abs(res.policy.params[0]) <= 0.01 + 1e-12  # ... the step is α · 1


def test_determinism() -> None:
    cfg = ReinforceConfig(
        sample_budget=1_200,
        horizon=10,
        trajectories_per_update=10,
        learning_rate=0.005,
        max_grad_norm=10.0,
    )
    pol = LinearGaussianPolicy(1, 1, std=0.3)
    a = reinforce(scalar_env(), pol, cfg, seed=7)
    b = reinforce(scalar_env(), pol, cfg, seed=7)
    c = reinforce(scalar_env(), pol, cfg, seed=8)
    np.testing.assert_array_equal(a.curve.params, b.curve.params)
    np.testing.assert_array_equal(a.curve.eval_return, b.curve.eval_return)
    np.testing.assert_array_equal(a.train_return, b.train_return)
    assert not np.array_equal(a.curve.params, c.curve.params)


class RecordingRollout:
    """A user-defined :class:`BatchRollout` that records the first states of every batch."""

    def __init__(self) -> None:
        self.inner = scalar_env()
        self.starts: list[np.ndarray] = []
        self._t = 0

    @property
    def state_dim(self) -> int:
        return 1

    @property
    def action_dim(self) -> int:
        return 1

    def reset(self, n: int, rng: np.random.Generator) -> np.ndarray:
        return self.inner.reset(n, rng)

    def step(self, x: np.ndarray, u: np.ndarray, rng: np.random.Generator) -> Any:
        if self._t == 0:
            self.starts.append(x.copy())
        self._t = (self._t + 1) % 3  # horizon 3 below
        return self.inner.step(x, u, rng)


def test_fixed_initial_states_through_custom_rollout() -> None:
    rec = RecordingRollout()
    assert isinstance(rec, BatchRollout)
    cfg = ReinforceConfig(
        sample_budget=60,
        horizon=3,
        trajectories_per_update=4,
        fixed_init_states=2,
        n_eval_states=1,
        eval_every=100,
        eval_horizon=3,
    )
    reinforce(rec, LinearGaussianPolicy(1, 1), cfg, seed=0)
    # evaluation batches (1 state) and training batches (4 states) interleave.
    train = [s for s in rec.starts if s.shape[0] == 4]
    assert len(train) == 5
    for s in train:
        np.testing.assert_array_equal(s, train[0])  # the same set every update ...
        np.testing.assert_array_equal(s[:2], s[2:])  # ... trajectory i from state i mod 2
    assert s[0, 0] != s[1, 0]


def test_explicit_init_states() -> None:
    rec = RecordingRollout()
    cfg = ReinforceConfig(
        sample_budget=9, horizon=3, trajectories_per_update=3, n_eval_states=1, eval_horizon=3
    )
    reinforce(rec, LinearGaussianPolicy(1, 1), cfg, seed=0, init_states=[[0.25], [-0.5]])
    train = [s for s in rec.starts if s.shape[0] == 3]
    np.testing.assert_array_equal(train[0][:, 0], [0.25, -0.5, 0.25])


def test_result_to_dict_round_trip() -> None:
    cfg = ReinforceConfig(sample_budget=60, horizon=3, trajectories_per_update=4)
    res = reinforce(scalar_env(), LinearGaussianPolicy(1, 1), cfg, seed=0)
    d = json.loads(json.dumps(res.to_dict()))
    assert d["samples_used"] == 60
    curve = LearningCurve.from_dict(d["curve"])
    np.testing.assert_array_equal(curve.params, res.curve.params)
    np.testing.assert_array_equal(curve.samples, res.curve.samples)
    with pytest.raises(ConfigError, match="lacks the key"):
        LearningCurve.from_dict({"samples": [0]})


# -- Gymnasium back-end ---------------------------------------------------------------------------


def test_gymnasium_pendulum_tiny_budget() -> None:
    cfg = ReinforceConfig(
        sample_budget=200,
        horizon=20,
        trajectories_per_update=4,
        gamma=0.9,
        learning_rate=1e-3,
        n_eval_states=2,
        eval_every=2,
    )
    pol = LinearGaussianPolicy(3, 1, std=0.5)
    a = reinforce(gym.make("Pendulum-v1"), pol, cfg, seed=0)
    b = reinforce(gym.make("Pendulum-v1"), pol, cfg, seed=0)
    assert a.samples_used == 200
    np.testing.assert_array_equal(a.curve.params, b.curve.params)
    np.testing.assert_array_equal(a.curve.eval_return, b.curve.eval_return)
    assert np.all(a.curve.eval_return < 0)  # Pendulum rewards are <= 0


def test_gymnasium_fixed_initial_states_are_fixed_seeds() -> None:
    env = gym.make("Pendulum-v1")
    rollout = GymnasiumRollout(env)
    x0 = rollout.reset_from_seeds([3, 3, 4])
    np.testing.assert_array_equal(x0[0], x0[1])
    assert not np.array_equal(x0[0], x0[2])
    cfg = ReinforceConfig(
        sample_budget=40, horizon=5, trajectories_per_update=4, fixed_init_states=2, n_eval_states=1
    )
    res = reinforce(rollout, LinearGaussianPolicy(3, 1), cfg, seed=0)
    assert res.samples_used == 40


class Countdown(gym.Env[np.ndarray, np.ndarray]):
    """Terminates after exactly 3 steps; reward ``-(a - 1)²``."""

    observation_space = gym.spaces.Box(-np.inf, np.inf, (1,), np.float64)
    action_space = gym.spaces.Box(-2.0, 2.0, (1,), np.float64)

    def reset(self, *, seed: int | None = None, options: Any = None) -> Any:
        super().reset(seed=seed)
        self.t = 0
        return np.array([1.0]), {}

    def step(self, action: np.ndarray) -> Any:
        self.t += 1
        reward = -float((action[0] - 1.0) ** 2)
        return np.array([1.0]), reward, self.t >= 3, False, {}


def test_gymnasium_early_termination_counts_only_real_steps() -> None:
    cfg = ReinforceConfig(
        sample_budget=30, horizon=5, trajectories_per_update=2, n_eval_states=2, learning_rate=0.05
    )
    res = reinforce(Countdown(), LinearGaussianPolicy(1, 1, std=0.5), cfg, seed=0)
    # each trajectory ends after 3 of its 5 steps: 6 samples per update, then one of 3.
    np.testing.assert_array_equal(res.curve.samples, [0, 6, 12, 18, 24, 27])
    assert res.samples_used == 27


def test_gymnasium_clips_actions_and_accepts_sync_vector_env() -> None:
    seen: list[np.ndarray] = []

    def reward(o: np.ndarray, a: np.ndarray, n: np.ndarray) -> np.ndarray:
        seen.append(a.copy())
        return np.zeros(o.shape[0])

    venv = gym.vector.SyncVectorEnv([lambda: Countdown(), lambda: Countdown()])
    cfg = ReinforceConfig(sample_budget=15, horizon=3, trajectories_per_update=5, n_eval_states=1)
    pol = LinearGaussianPolicy(1, 1, params=np.array([10.0]), std=0.1)
    reinforce(venv, pol, cfg, seed=0, reward_fn=reward)
    assert max(float(np.max(np.abs(a))) for a in seen) <= 2.0


# -- bad input ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"sample_budget": 5, "horizon": 10}, ParameterError, "smaller than one trajectory"),
        ({"learning_rate": 0.0}, ParameterError, "learning_rate"),
        ({"learning_rate": -1.0}, ParameterError, "learning_rate"),
        ({"gamma": 1.0}, ParameterError, "gamma"),
        ({"gamma": -0.1}, ParameterError, "gamma"),
        ({"eval_gamma": 1.5}, ParameterError, "eval_gamma"),
        ({"horizon": 0}, ParameterError, "horizon"),
        ({"trajectories_per_update": 0}, ParameterError, "trajectories_per_update"),
        ({"lr_decay": 0.0}, ParameterError, "lr_decay"),
        ({"max_grad_norm": -1.0}, ParameterError, "max_grad_norm"),
        ({"fixed_init_states": 0}, ParameterError, "fixed_init_states"),
        ({"optimizer": "rmsprop"}, ConfigError, "optimizer"),
        ({"baseline": "value"}, ConfigError, "baseline"),
        ({"lr_schedule": "cosine"}, ConfigError, "lr_schedule"),
    ],
)
def test_bad_config(kwargs: dict[str, Any], error: type[Exception], match: str) -> None:
    with pytest.raises(error, match=match):
        ReinforceConfig(**kwargs)


def test_nan_from_reward_fn_is_a_clear_error() -> None:
    cfg = ReinforceConfig(sample_budget=20, horizon=2, trajectories_per_update=2)
    with pytest.raises(NonFiniteError, match="reward_fn returned NaN"):
        reinforce(
            scalar_env(),
            LinearGaussianPolicy(1, 1),
            cfg,
            seed=0,
            reward_fn=lambda o, a, n: np.full(o.shape[0], np.nan),
        )
    with pytest.raises(ShapeError, match="one reward per row"):
        reinforce(
            scalar_env(),
            LinearGaussianPolicy(1, 1),
            cfg,
            seed=0,
            reward_fn=lambda o, a, n: np.zeros(3),
        )


def test_divergence_is_a_clear_error() -> None:
    cfg = ReinforceConfig(
        sample_budget=30_000,
        horizon=30,
        trajectories_per_update=20,
        learning_rate=1.0,
        baseline="none",
    )
    with pytest.raises(NonFiniteError, match="rollout diverged"):
        reinforce(scalar_env(), LinearGaussianPolicy(1, 1, std=0.3), cfg, seed=0)


def test_inconsistent_inputs() -> None:
    cfg = ReinforceConfig(sample_budget=20, horizon=2, trajectories_per_update=2)
    with pytest.raises(ShapeError, match="action"):
        reinforce(scalar_env(), LinearGaussianPolicy(1, 2), cfg, seed=0)
    with pytest.raises(ShapeError, match="init_states"):
        reinforce(
            scalar_env(), LinearGaussianPolicy(1, 1), cfg, seed=0, init_states=np.ones((2, 3))
        )
    with pytest.raises(ConfigError, match="env must be"):
        reinforce(object(), LinearGaussianPolicy(1, 1), cfg, seed=0)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="Box"):
        reinforce(gym.make("CartPole-v1"), LinearGaussianPolicy(4, 1), cfg, seed=0)
    with pytest.raises(ConfigError, match="eval_states"):
        reinforce(
            gym.make("Pendulum-v1"),
            LinearGaussianPolicy(3, 1),
            cfg,
            seed=0,
            eval_states=np.zeros((2, 3)),
        )
    with pytest.raises(ConfigError, match="explicit initial states"):
        reinforce(
            gym.make("Pendulum-v1"),
            LinearGaussianPolicy(3, 1),
            cfg,
            seed=0,
            init_states=np.zeros((2, 3)),
        )


def test_lqg_reward_is_env_reward() -> None:
    """The LQG back-end's reward is the real one: without eval_reward_fn, eval is the LQG return."""
    env = scalar_env()
    x = np.array([[0.5]])
    u = np.array([[-0.2]])
    _, r = env.step(x, u, np.random.default_rng(0))
    np.testing.assert_allclose(r, lqg_reward(SCALAR, x, u))


def test_gymnasium_scalar_lqg_env() -> None:
    import frugalrl.envs  # noqa: F401  (registers the frugalrl ids)

    cfg = ReinforceConfig(sample_budget=200, horizon=10, trajectories_per_update=5, n_eval_states=3)
    res = reinforce(
        gym.make("frugalrl/ScalarLQG-v0"), LinearGaussianPolicy(1, 1, std=0.3), cfg, seed=0
    )
    assert res.samples_used == 200
    assert np.all(res.curve.eval_return < 0)  # LQG rewards are <= 0
