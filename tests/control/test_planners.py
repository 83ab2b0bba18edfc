"""Model-predictive control on learned models (frugalrl.control): closed forms and bad input."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from frugalrl.control import (
    ModelRollout,
    MPCPolicy,
    PlannerConfig,
    cem_refit,
    mppi_refit,
    planned_returns,
    run_episodes,
    summarize_episodes,
)
from frugalrl.data import Triplets
from frugalrl.envs.lqg import LQGSystem, optimal_gain
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError
from frugalrl.models import (
    LinearPredictor,
    ModelEnv,
    PredictorSpec,
    fit_predictor,
    lqg_task,
    mountain_car_task,
    pendulum_task,
    save_predictor,
    task_for,
)

SMALL = PlannerConfig(horizon=20, samples=64, iterations=3, elites=8)


def _scalar_system() -> LQGSystem:
    return LQGSystem(np.array([[1.0]]), np.array([[1.0]]), np.eye(1), np.eye(1))


def _exact_linear(system: LQGSystem) -> LinearPredictor:
    n, m = system.state_dim, system.action_dim
    w = np.vstack([system.A.T, system.B.T, np.zeros((1, n))])
    return LinearPredictor(w, n, m)


def _cost(system: LQGSystem, policy: Any, x0: float, steps: int, gamma: float) -> float:
    x, total = np.array([x0]), 0.0
    for t in range(steps):
        u = np.asarray(policy(x), dtype=np.float64).reshape(1)
        total += gamma**t * float(x @ system.Q @ x + u @ system.R @ u)
        x = system.A @ x + system.B @ u
    return total


@pytest.mark.parametrize("planner", ["cem", "mppi"])
def test_mpc_on_the_exact_lqg_model_approaches_the_riccati_cost(planner: str) -> None:
    system, gamma, steps = _scalar_system(), 0.95, 25
    K = optimal_gain(system, gamma)
    # A 10-step plan: the finite-horizon optimum's first action is K to 1e-4 ((1 − K)^10), and a
    # sampling planner is accurate in 10 dimensions (in 30 it is not: docs/control.md).
    cfg = PlannerConfig(
        planner=planner,
        horizon=10,
        samples=400,
        iterations=8,
        elites=40,
        discount=gamma,
        smoothing=0.0,
        min_std=0.01,
        temperature=0.05,
    )
    mpc = MPCPolicy(_exact_linear(system), lqg_task(system, init_low=-2, init_high=2), cfg)
    for x0 in (2.0, -1.5):
        mpc.reset()
        riccati = _cost(system, lambda x: -K @ x, x0, steps, gamma)
        planned = _cost(system, lambda x: mpc.plan(x), x0, steps, gamma)
        assert planned <= 1.01 * riccati  # near-optimal ...
        assert planned >= 0.999 * riccati  # ... and not better than optimal (a bug would be)


def test_the_first_action_matches_the_riccati_gain() -> None:
    system, gamma = _scalar_system(), 0.95
    K = float(optimal_gain(system, gamma)[0, 0])
    cfg = PlannerConfig(
        horizon=10,
        samples=400,
        iterations=8,
        elites=40,
        discount=gamma,
        smoothing=0.0,
        min_std=0.01,
    )
    mpc = MPCPolicy(_exact_linear(system), lqg_task(system), cfg, seed=3)
    assert mpc.plan(np.array([1.0]))[0] == pytest.approx(-K, abs=0.03)


def test_planned_returns_charge_reward_until_termination_and_the_terminal_value() -> None:
    task = mountain_car_task(shaping="height")
    rollout = ModelRollout(_StandStill(), task)
    s0 = np.array([0.5, 0.01])  # at the goal already: x >= 0.45, v >= 0
    acts = np.full((2, 4, 1), 0.5)
    ret = planned_returns(rollout, s0, acts)
    # the first step terminates: +100 − 0.1·0.25, nothing afterwards, no terminal value
    np.testing.assert_allclose(ret, 100 - 0.025)
    low = np.array([-0.5, 0.0])
    ret = planned_returns(rollout, low, acts)
    np.testing.assert_allclose(ret, -0.1 * 0.25 * 4 + 10 * np.sin(3 * -0.5))


class _StandStill:
    obs_dim, act_dim = 2, 1

    def predict(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        return np.array(obs, dtype=np.float64)


def test_refits() -> None:
    seqs = np.arange(12, dtype=float).reshape(4, 3, 1)
    ret = np.array([0.0, 3.0, 1.0, 2.0])
    mean, std = cem_refit(seqs, ret, 2)
    np.testing.assert_allclose(mean, seqs[[1, 3]].mean(axis=0))
    np.testing.assert_allclose(std, seqs[[1, 3]].std(axis=0))
    greedy = mppi_refit(seqs, ret, 1e-6)
    np.testing.assert_allclose(greedy, seqs[1])
    flat = mppi_refit(seqs, np.zeros(4), 1.0)
    np.testing.assert_allclose(flat, seqs.mean(axis=0))


def test_actions_stay_inside_the_bounds_and_same_seed_same_actions() -> None:
    task = pendulum_task()
    model = _Random(3, 1)
    acts = []
    for _ in range(2):
        mpc = MPCPolicy(model, task, SMALL, seed=7)
        obs = np.array([1.0, 0.0, 0.0])
        acts.append([mpc.plan(obs) for _ in range(3)])
    np.testing.assert_array_equal(acts[0], acts[1])
    flat = np.concatenate(acts[0])
    assert np.all(flat >= -2.0) and np.all(flat <= 2.0) and flat.dtype == np.float32
    other = MPCPolicy(model, task, SMALL, seed=8).plan(np.array([1.0, 0.0, 0.0]))
    assert not np.array_equal(other, acts[0][0])


class _Random:
    def __init__(self, d_s: int, d_a: int) -> None:
        rng = np.random.default_rng(0)
        self.obs_dim, self.act_dim = d_s, d_a
        self.W = rng.normal(size=(d_s + d_a, d_s)) * 0.3

    def predict(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        return np.hstack([obs, acts]) @ self.W


class _NaN(_StandStill):
    def predict(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        return np.full_like(np.asarray(obs, dtype=float), np.nan)


def test_bad_input_is_refused_with_one_line() -> None:
    task = mountain_car_task()
    with pytest.raises(ParameterError, match="records no task"):
        MPCPolicy(_StandStill())
    with pytest.raises(ShapeError, match="task"):
        MPCPolicy(_Random(3, 1), task)
    with pytest.raises(ParameterError, match="predict"):
        MPCPolicy(object(), task)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="PlannerConfig"):
        MPCPolicy(_StandStill(), task, {"horizon": 3})  # type: ignore[arg-type]
    mpc = MPCPolicy(_StandStill(), task, SMALL)
    with pytest.raises(ShapeError, match="2 entries"):
        mpc.plan(np.zeros(3))
    with pytest.raises(NonFiniteError):
        mpc.plan(np.array([np.nan, 0.0]))
    with pytest.raises(NonFiniteError, match="predicted NaN or infinite next states"):
        MPCPolicy(_NaN(), task, SMALL).plan(np.array([-0.5, 0.0]))
    for bad in ({"horizon": 0}, {"samples": 2.5}, {"planner": "ilqr"}, {"elites": 500}):
        with pytest.raises(ParameterError, match="PlannerConfig"):
            PlannerConfig(**bad)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="shaping"):
        task_for("Pendulum-v1", shaping="height")
    with pytest.raises(ParameterError, match="no task is known"):
        task_for("CartPole-v1")


def _ensemble(mc: Triplets, size: int) -> Any:
    spec = PredictorSpec("linear", ensemble_size=size)
    return fit_predictor(spec, mc, seed=0, task="MountainCarContinuous-v0")


def _mc_rows(n: int = 60) -> Triplets:
    from frugalrl.data.cache import exploration_triplets

    return exploration_triplets("MountainCarContinuous-v0", n, 0, use_cache=False)


def test_ensembles_sample_trajectories_and_pay_for_disagreement() -> None:
    ens = _ensemble(_mc_rows(), 3)
    assert ens.members == 3 and ens.member_predictions(
        np.zeros((4, 2)), np.zeros((4, 1))
    ).shape == (
        3,
        4,
        2,
    )
    rollout = ModelRollout(ens, task_for("MountainCarContinuous-v0"))
    assert rollout.members == 3
    s0, acts = np.array([-0.5, 0.0]), np.ones((3, 10, 1))
    member = np.array([0, 1, 2])
    per_member = planned_returns(rollout, s0, acts, member=member)
    np.testing.assert_allclose(per_member, per_member[0])  # no goal: only the action cost
    paid = planned_returns(rollout, s0, acts, member=member, disagreement_penalty=1e3)
    assert np.all(paid < per_member)
    # the compiled fast path equals the bundle's own predict (env units)
    s, a = np.random.default_rng(1).normal(size=(5, 2)) * 0.1, np.ones((5, 1))
    np.testing.assert_allclose(rollout._fn(s, a), ens.member_predictions(s, a), rtol=1e-10)


def test_the_planner_runs_under_sb3_evaluate_policy_and_run_episodes() -> None:
    from stable_baselines3.common.evaluation import evaluate_policy

    model = _ensemble(_mc_rows(), 1)
    mpc = MPCPolicy(model, config=PlannerConfig(horizon=5, samples=16, iterations=1, elites=4))
    assert mpc.task.name == "MountainCarContinuous-v0"  # recorded by fit_predictor(task=...)
    env = gym.make("MountainCarContinuous-v0", max_episode_steps=15)
    from stable_baselines3.common.monitor import Monitor

    mean, _ = evaluate_policy(mpc, Monitor(env), n_eval_episodes=1)  # type: ignore[arg-type]
    assert np.isfinite(mean)
    batch = run_episodes(mpc, env, 2, seed=0)
    assert batch.episodes == 2 and list(batch.steps) == [15, 15]
    assert batch.trajectories[0].shape == (16, 2) and batch.plan_seconds.size == 30
    summary = summarize_episodes(batch)
    assert summary["success_rate"] == 0.0 and summary["median_steps"] == 15
    assert (
        summary["mean_return_ci95"][0] <= summary["mean_return"] <= summary["mean_return_ci95"][1]
    )
    with pytest.raises(ParameterError, match="episodes"):
        run_episodes(mpc, env, 0)
    with pytest.raises(ParameterError, match="Box"):
        run_episodes(mpc, gym.make("CartPole-v1"), 1)


def test_bundles_record_their_task_and_unknown_tasks_are_refused(tmp_path: Any) -> None:
    rows = _mc_rows()
    with_task = fit_predictor(
        PredictorSpec("linear"), rows, seed=0, task="MountainCarContinuous-v0"
    )
    save_predictor(tmp_path / "mc", with_task)
    env = ModelEnv.load(tmp_path / "mc")
    assert env.task.name == "MountainCarContinuous-v0"
    save_predictor(tmp_path / "none", fit_predictor(PredictorSpec("linear"), rows, seed=0))
    with pytest.raises(ParameterError, match="records no task") as info:
        ModelEnv.load(tmp_path / "none")
    assert "\n" not in str(info.value) and "none" in str(info.value)
    ModelEnv.load(tmp_path / "none", task=mountain_car_task())  # explicit: fine
    odd = fit_predictor(PredictorSpec("linear"), rows, seed=0, task="MyOscillator-v0")
    save_predictor(tmp_path / "odd", odd)
    with pytest.raises(ParameterError, match="no built-in spec"):
        ModelEnv.load(tmp_path / "odd")
    with pytest.raises(ParameterError, match="records no task"):
        ModelEnv(fit_predictor(PredictorSpec("linear"), rows, seed=0))


def test_shapings_are_named_and_recorded() -> None:
    plain = task_for("MountainCarContinuous-v0")
    assert plain.shaping == "none" and plain.terminal_value is None
    assert plain.objective == "MountainCarContinuous-v0 reward"
    for name in ("height", "energy"):
        shaped = task_for("MountainCarContinuous-v0", shaping=name)
        assert shaped.objective.startswith("MountainCarContinuous-v0 reward + terminal " + name)
    energy = task_for("MountainCarContinuous-v0", shaping="energy").terminal_value
    assert energy is not None
    np.testing.assert_allclose(energy(np.array([[0.0, 0.07]])), 10 * 600 * 0.07**2)
    lqg = task_for("frugalrl/ScalarLQG-v0")
    assert lqg.name == "frugalrl/ScalarLQG-v0" and lqg.max_episode_steps == 50
    pend = task_for("Pendulum-v1")
    real = gym.make("Pendulum-v1")
    obs, _ = real.reset(seed=0)
    nxt, r, *_ = real.step(np.array([1.5], dtype=np.float32))
    got = pend.reward(
        obs[None].astype(float), np.array([[1.5]]), nxt[None].astype(float), np.zeros(1, bool)
    )
    np.testing.assert_allclose(got, [r], rtol=1e-5)


def test_the_compiled_network_equals_the_bundle_predict() -> None:
    from frugalrl.models import NetworkConfig, TransitionModelConfig

    small = TransitionModelConfig(network=NetworkConfig(branch_hidden=(8,), trunk_hidden=(8,)))
    for kind, size in (("mlp_delta", 1), ("linear_residual", 1), ("mlp", 2)):
        spec = PredictorSpec(kind, transition=small, ensemble_size=size)  # type: ignore[arg-type]
        model = fit_predictor(spec, _mc_rows(), seed=0, task="MountainCarContinuous-v0")
        rollout = ModelRollout(model, task_for("MountainCarContinuous-v0"))
        s = np.column_stack([np.linspace(-1.1, 0.5, 7), np.linspace(-0.06, 0.06, 7)])
        a = np.linspace(-1, 1, 7)[:, None]
        np.testing.assert_allclose(rollout._fn(s, a), model.member_predictions(s, a), atol=1e-6)


def test_refitting_on_the_visited_transitions_counts_every_row() -> None:
    from frugalrl.control.online import control_with_refits

    env = gym.make("MountainCarContinuous-v0", max_episode_steps=12)
    rows = _mc_rows(30)
    cfg = PlannerConfig(horizon=5, samples=16, iterations=1, elites=4)
    records, model, batch = control_with_refits(
        env,
        task_for("MountainCarContinuous-v0"),
        rows,
        spec=PredictorSpec("linear"),
        episodes=3,
        config=cfg,
        seed=0,
    )
    assert [r.model_rows for r in records] == [30, 42, 54]
    assert model.info["train_rows"] == 54 and model.task == "MountainCarContinuous-v0"
    trip = batch.triplets()
    assert len(trip) == 36 and trip.acts.shape == (36, 1)
    np.testing.assert_array_equal(trip.obs[1:12], trip.next_obs[:11])  # consecutive steps
    again = control_with_refits(
        env,
        task_for("MountainCarContinuous-v0"),
        rows,
        spec=PredictorSpec("linear"),
        episodes=3,
        config=cfg,
        seed=0,
    )
    np.testing.assert_array_equal(again[2].returns, batch.returns)  # same seed, same episodes
    with pytest.raises(ParameterError, match="episodes"):
        control_with_refits(
            env,
            task_for("MountainCarContinuous-v0"),
            rows,
            spec=PredictorSpec("linear"),
            episodes=0,
        )
