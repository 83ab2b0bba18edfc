"""``irl-mountaincar``: REINFORCE on the almost sparse real reward r₀ against the dense imitation
reward r₁ on continuous Mountain Car (thesis §3.4.3.3, eqs. 3.65-3.67, Fig 3.6; SPEC §7).

Environment: Gymnasium's ``MountainCarContinuous-v0`` used as it is; the rewards replace its own
through :class:`frugalrl.envs.RewardFunctionWrapper` (no copy of the environment):

- r₀ (3.65) ``= 200·1[goal] - a²``: the goal indicator is 1 on the step that reaches the goal
  (the env's termination: position ≥ 0.45 with velocity ≥ 0); learned with γ = 0.99 ("the real
  reward requires a large γ") over horizons of 500 steps;
- r₁ (3.66) ``= -(a - π̃(s))²``: imitate π̃, a perturbed version of the expert; learned with a
  small γ = 0.9 over horizons of 50 steps.

Policies are clipped linear maps of the normalized features ``x(s) = [(p + 0.3)/0.9, v/0.07, 1]``
(position p ∈ [-1.2, 0.6] and velocity v ∈ [-0.07, 0.07] scaled to [-1, 1]). The expert is
``π^E(s) = clip(w^E·x(s), -1, 1)`` with ``w^E = (-0.5, 5, -0.2)``: the best point of a grid search
(:func:`search_expert`, 8 velocity gains × 3 offsets × 3 position gains, 20 episodes each) for the
discounted r₀ return at γ = 0.99 — an energy-pumping controller (push in the direction of
motion) that reaches the goal in ≈ 94 steps. ``π̃`` perturbs its parameters to
``w̃ = (0, 2, 0.2)``: a weaker, offset pump that still reaches the goal, in ≈ 190 steps.

REINFORCE (Gaussian policy with mean ``w·x(s)`` from w = 0, Adam steps, G(PO)MDP estimator,
Gymnasium rollouts) on each reward; the learned policy is evaluated at checkpoints on the plain
environment: discounted r₀ return, success rate and time to goal (5 runs, 95 % bootstrap CI).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.config import (
    Count,
    Discount,
    FiniteFloat,
    LearningRate,
    NonNegativeFloat,
    Samples,
    StdDev,
    check_memory,
)
from frugalrl.envs.ids import EnvId, make_env
from frugalrl.envs.wrappers import RewardFunctionWrapper
from frugalrl.errors import ConfigError, ShapeError
from frugalrl.evaluation.plotting import band_figure
from frugalrl.evaluation.returns import evaluate_policy
from frugalrl.evaluation.stats import CurveStats, seed_ci_label
from frugalrl.experiments.base import (
    Aggregation,
    Experiment,
    Outcome,
    Unit,
    UnitContext,
    UnitResult,
    register,
)
from frugalrl.experiments.irl_common import (
    curve_at,
    curves_table,
    find_crossover,
    fmt_samples,
    select_runs,
)
from frugalrl.experiments.verdicts import Verdict
from frugalrl.rl.policies import LinearGaussianPolicy
from frugalrl.rl.reinforce import ReinforceConfig, reinforce

__all__ = [
    "ClippedLinearPolicy",
    "GoalActionReward",
    "ImitationReward",
    "MountainCarConfig",
    "MountainCarFeatures",
    "MountainCarStats",
    "mountaincar_verdict",
    "search_expert",
]

REWARDS = ("r0", "r1")


@dataclass(frozen=True)
class MountainCarFeatures:
    """``x(s) = [(p + 0.3)/0.9, v/0.07, 1]``: Mountain Car's position and velocity scaled to
    [-1, 1], and a constant (the state features of every policy of this experiment)."""

    def out_dim(self, *part_dims: int) -> int:
        """3 features of a 2-D observation."""
        return 3

    def __call__(self, obs: Any) -> FloatArray:
        """(n, 3) features of (n, 2) observations."""
        o = as_float_array("obs", obs, ndim=2)
        if o.shape[1] != 2:
            raise ShapeError(f"Mountain Car observations have 2 columns, got {o.shape}")
        x = np.stack([(o[:, 0] + 0.3) / 0.9, o[:, 1] / 0.07, np.ones(o.shape[0])], axis=1)
        return np.asarray(x, dtype=np.float64)


@dataclass(frozen=True)
class ClippedLinearPolicy:
    """``π(s) = clip(w·x(s), -1, 1)`` on :class:`MountainCarFeatures`: the parametric form of the
    expert π^E and of its perturbation π̃."""

    weights: tuple[float, float, float]
    """``w`` (position gain, velocity gain, offset) on the normalized features."""

    def __call__(self, obs: Any) -> FloatArray:
        """(n, 1) actions of (n, 2) observations."""
        x = MountainCarFeatures()(np.atleast_2d(np.asarray(obs, dtype=np.float64)))
        a = np.clip(x @ np.asarray(self.weights, dtype=np.float64), -1.0, 1.0)
        return np.asarray(a, dtype=np.float64).reshape(-1, 1)


@dataclass(frozen=True)
class GoalActionReward:
    """r₀ (3.65) ``= bonus·1[goal reached] - a²`` as a batched ``reward_fn(obs, act, next_obs)``;
    the goal is reached when the next state has position ≥ ``goal_position`` and velocity ≥
    ``goal_velocity`` (the environment's termination)."""

    bonus: float = 200.0
    """Reward for reaching the goal."""
    goal_position: float = 0.45
    """Goal position of ``MountainCarContinuous-v0``."""
    goal_velocity: float = 0.0
    """Goal velocity of ``MountainCarContinuous-v0``."""

    def __call__(self, obs: FloatArray, act: FloatArray, next_obs: FloatArray) -> FloatArray:
        """(n,) rewards."""
        goal = (next_obs[:, 0] >= self.goal_position) & (next_obs[:, 1] >= self.goal_velocity)
        return np.asarray(self.bonus * goal - np.sum(act**2, axis=1), dtype=np.float64)


@dataclass(frozen=True)
class ImitationReward:
    """r₁ (3.66) ``= -(a - π̃(s))²`` as a batched ``reward_fn(obs, act, next_obs)``."""

    target: ClippedLinearPolicy
    """The policy to imitate, π̃."""

    def __call__(self, obs: FloatArray, act: FloatArray, next_obs: FloatArray) -> FloatArray:
        """(n,) rewards."""
        return np.asarray(-np.sum((act - self.target(obs)) ** 2, axis=1), dtype=np.float64)


@dataclass(frozen=True)
class MountainCarConfig:
    """Settings of Fig 3.6 (the thesis gives the rewards and 5 runs; the rest are choices, see
    the module docstring)."""

    env_id: EnvId = "MountainCarContinuous-v0"
    """Gymnasium environment, used as it is."""
    expert_weights: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = (-0.5, 5.0, -0.2)
    """π^E: weights of clip(w·x(s)) (from :func:`search_expert`)."""
    perturbed_weights: tuple[FiniteFloat, FiniteFloat, FiniteFloat] = (0.0, 2.0, 0.2)
    """π̃: the perturbed expert imitated by r₁."""
    goal_bonus: NonNegativeFloat = 200.0
    """Goal reward of r₀ (3.65)."""
    r0_gamma: Discount = 0.99
    """Training discount on r₀ (and of the evaluation return)."""
    r0_horizon: Count = 500
    """REINFORCE horizon on r₀ (the expert needs ≈ 90 steps, π̃ ≈ 190; exploration finds the
    goal far more often in 500-step than in 300-step trajectories: 3/4 vs 1/4 seeds by 300 000
    samples)."""
    r0_std: StdDev = 1.0
    """Policy std on r₀ (broad exploration: the goal must be found by chance first)."""
    r1_gamma: Discount = 0.9
    """Training discount on r₁ (small: r₁ is dense and π̃ maximizes it at every step)."""
    r1_horizon: Count = 50
    """REINFORCE horizon on r₁ (≈ 5/(1 - γ))."""
    r1_std: StdDev = 0.3
    """Policy std on r₁."""
    sample_budget: Samples = 600_000
    """Learning samples per run (environment steps)."""
    trajectories_per_update: Count = 10
    """Trajectories per gradient estimate."""
    optimizer: Literal["sgd", "adam"] = "adam"
    """Update rule."""
    learning_rate: LearningRate = 0.05
    """Step size (constant)."""
    estimator: Literal["reinforce", "gpomdp"] = "gpomdp"
    """Gradient estimator (G(PO)MDP: each reward weighted by the scores before it)."""
    n_checkpoints: Count = 13
    """Policies evaluated along each run (evenly spaced in samples, including 0 and the end)."""
    eval_episodes: Count = 10
    """Episodes per checkpoint evaluation (same reset seeds for every checkpoint of a seed)."""

    def __post_init__(self) -> None:
        for name in ("r0_horizon", "r1_horizon", "sample_budget", "trajectories_per_update"):
            if int(getattr(self, name)) < 1:
                raise ConfigError(f"{name} must be >= 1")
        if self.n_checkpoints < 2 or self.eval_episodes < 1:
            raise ConfigError("n_checkpoints must be >= 2 and eval_episodes >= 1")
        update = self.trajectories_per_update * max(self.r0_horizon, self.r1_horizon)
        if self.sample_budget < update:
            raise ConfigError(
                f"sample_budget ({self.sample_budget}) is less than one REINFORCE update "
                f"(trajectories_per_update × max(r0_horizon, r1_horizon) = {update} samples); "
                "raise it"
            )
        check_memory({"trajectories_per_update × max(r0_horizon, r1_horizon)": 80.0 * update})


def _goal_reward(config: MountainCarConfig) -> GoalActionReward:
    env = make_env(config.env_id)
    try:
        u = env.unwrapped
        return GoalActionReward(
            config.goal_bonus,
            float(getattr(u, "goal_position", 0.45)),
            float(getattr(u, "goal_velocity", 0.0)),
        )
    finally:
        env.close()


def _evaluate(
    config: MountainCarConfig, policy: Any, seed: int, r0: GoalActionReward
) -> dict[str, float]:
    env = make_env(config.env_id)
    try:
        st = evaluate_policy(
            env, policy, config.eval_episodes, seed=seed, gamma=config.r0_gamma, reward_fn=r0
        )
    finally:
        env.close()
    return {
        "discounted_r0": st.mean_discounted,
        "r0": st.mean_return,
        "success": float(np.mean(st.terminated)),
        "time_to_goal": float(np.mean(st.lengths)),
    }


def search_expert(
    *,
    env_id: str = "MountainCarContinuous-v0",
    velocity_gains: Sequence[float] = (1, 2, 3, 5, 8, 12, 20, 50),
    offsets: Sequence[float] = (-0.2, 0.0, 0.2),
    position_gains: Sequence[float] = (-0.5, 0.0, 0.5),
    n_episodes: int = 20,
    seed: int = 0,
    gamma: float = 0.99,
    bonus: float = 200.0,
) -> list[tuple[float, tuple[float, float, float]]]:
    """Grid search of the expert ``clip(w·x(s))``: the discounted r₀ return (γ = 0.99) of every
    ``w = (position gain, velocity gain, offset)`` over ``n_episodes`` seeded episodes, best
    first. With the defaults the best is ``(-0.5, 5, -0.2)`` (return ≈ 42.8, 94 steps)."""
    r0 = GoalActionReward(bonus)
    env = make_env(env_id)
    out = []
    try:
        for kv, k0, kp in itertools.product(velocity_gains, offsets, position_gains):
            w = (float(kp), float(kv), float(k0))
            st = evaluate_policy(
                env, ClippedLinearPolicy(w), n_episodes, seed=seed, gamma=gamma, reward_fn=r0
            )
            out.append((st.mean_discounted, w))
    finally:
        env.close()
    return sorted(out, key=lambda t: -t[0])


def _units(config: MountainCarConfig, seeds: Sequence[int]) -> list[Unit]:
    units = [Unit(key="reference", seed=min(seeds), params={"reward": "reference"})]
    units += [
        Unit(key=f"reward={r}/seed={s}", seed=s, params={"reward": r})
        for r in REWARDS
        for s in seeds
    ]
    return units


def _run_unit(config: MountainCarConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    kind = str(unit.params["reward"])
    r0 = _goal_reward(config)
    eval_seed = int(np.random.default_rng([unit.seed, 31337]).integers(2**31 - 1))
    pert = ClippedLinearPolicy(config.perturbed_weights)
    if kind == "reference":
        expert = _evaluate(config, ClippedLinearPolicy(config.expert_weights), eval_seed, r0)
        tilde = _evaluate(config, pert, eval_seed, r0)
        return {
            "reward": kind,
            "expert": np.array(list(expert.values())),
            "perturbed": np.array(list(tilde.values())),
        }
    reward: Any = r0 if kind == "r0" else ImitationReward(pert)
    gamma = config.r0_gamma if kind == "r0" else config.r1_gamma
    horizon = config.r0_horizon if kind == "r0" else config.r1_horizon
    std = config.r0_std if kind == "r0" else config.r1_std
    env = RewardFunctionWrapper(make_env(config.env_id), reward)
    rcfg = ReinforceConfig(
        sample_budget=config.sample_budget,
        horizon=horizon,
        trajectories_per_update=config.trajectories_per_update,
        gamma=gamma,
        learning_rate=config.learning_rate,
        optimizer=config.optimizer,
        estimator=config.estimator,
        baseline="optimal",
        eval_every=1,
        # The built-in evaluation only records the parameters at every update; the policies
        # are evaluated at the checkpoints below on the plain environment.
        n_eval_states=1,
        eval_horizon=1,
    )
    policy = LinearGaussianPolicy(3, 1, std=np.full(1, std), features=MountainCarFeatures())
    try:
        res = reinforce(env, policy, rcfg, seed=ctx.seed, progress=ctx.progress)
    finally:
        env.close()
    samples = res.curve.samples.astype(np.float64)
    targets = np.linspace(0.0, samples[-1], config.n_checkpoints)
    idx = np.unique(np.searchsorted(samples, targets).clip(0, samples.size - 1))
    evals = np.array(
        [
            list(_evaluate(config, policy.with_params(res.curve.params[i]), eval_seed, r0).values())
            for i in idx
        ]
    )
    return {
        "reward": kind,
        "samples": samples[idx],
        "evals": evals,  # columns: discounted r0, r0, success, time to goal
        "final_params": np.asarray(res.curve.params[-1], dtype=np.float64),
    }


_COLUMNS = ("discounted_r0", "r0", "success", "time_to_goal")


@dataclass(frozen=True)
class MountainCarStats:
    """What :func:`mountaincar_verdict` uses (mean discounted r₀ return curves over runs)."""

    early_return_r1: float
    """Mean discounted r₀ return of the r₁ runs at the early checkpoint (the third sample
    count)."""
    early_return_r0: float
    """The same for the r₀ runs."""
    crossover_kind: str
    """:func:`~frugalrl.experiments.irl_common.find_crossover`'s kind for the mean r₀ curve
    against the mean r₁ curve (``"crossover"``: r₀ overtakes r₁ for good)."""


def mountaincar_verdict(stats: MountainCarStats) -> Verdict:
    """Whether Fig 3.6's claim (thesis §3.4.3.3) holds: r₁ (imitate the perturbed expert) learns
    faster early, and the real reward r₀ eventually leads to the better policy.

    Rule: reproduced iff r₁'s mean discounted r₀ return is strictly above r₀'s at the early
    checkpoint and the mean r₀ curve overtakes the mean r₁ curve for good (crossover kind
    ``"crossover"``); otherwise not reproduced (there is no "no verdict" case).
    """
    r1_early = bool(stats.early_return_r1 > stats.early_return_r0)
    overtakes = stats.crossover_kind == "crossover"
    return Verdict(
        reproduced=bool(r1_early and overtakes),
        reason=f"r₁ ahead early: {r1_early}; r₀ overtakes r₁ for good: {overtakes}",
        checks={"r1_early": r1_early, "r0_overtakes": overtakes},
    )


@dataclass(frozen=True)
class MountainCarSummary:
    """What :func:`summarize` computes from the unit results: the statistics the verdict and the
    rendering use."""

    labels: Mapping[str, str]
    """Reward key → the curve label in the figure and tables."""
    curves: Mapping[str, dict[str, CurveStats]]
    """Evaluation column (``_COLUMNS``) → curve label → the curve over samples."""
    stats: Mapping[str, Any]
    """The statistics written to ``results.json``: the expert's and π̃'s evaluations, the mean
    and per-run crossovers, and per reward the final values, samples to full success and the
    mean final parameters."""
    end: float
    """Samples at the end of the shortest run (the curves' common end)."""
    early_samples: float
    """The early checkpoint (the third sample count of the common grid)."""
    early_return: Mapping[str, float]
    """Reward key → mean discounted r₀ return at the early checkpoint."""
    median_samples_to_success: Mapping[str, float]
    """Reward key → median samples to the first checkpoint with 100 % success (``inf``: never)."""
    run_crossovers: Sequence[float]
    """Sample counts where single r₀ runs overtake the mean r₁ curve for good (those that do)."""
    n_seeds: int
    """Runs of the reward with the fewest runs."""

    def verdict_stats(self) -> MountainCarStats:
        """The numbers :func:`mountaincar_verdict` decides on."""
        return MountainCarStats(
            early_return_r1=self.early_return["r1"],
            early_return_r0=self.early_return["r0"],
            crossover_kind=self.stats["crossover"]["kind"],
        )


def _reward_stats(
    curves: Mapping[str, dict[str, CurveStats]], label: str, runs: Sequence[UnitResult], end: float
) -> dict[str, Any]:
    """One reward's final values per column, samples to full success and mean final params."""
    out: dict[str, Any] = {c: {"final": curve_at(curves[c][label], end)} for c in _COLUMNS}
    first_success = []
    for r in runs:
        ok = np.flatnonzero(np.asarray(r["evals"])[:, 2] >= 1.0)
        first_success.append(float(np.asarray(r["samples"])[ok[0]]) if ok.size else math.inf)
    out["samples_to_full_success"] = first_success
    out["final_params_mean"] = np.mean(
        [np.asarray(r["final_params"]) for r in runs], axis=0
    ).tolist()
    return out


def summarize(config: MountainCarConfig, results: Mapping[str, UnitResult]) -> MountainCarSummary:
    """Curves over runs per reward and column, crossovers (mean and per run), final values."""
    ref = results["reference"]
    runs = {k: select_runs(results, reward=k) for k in REWARDS}
    single = min(len(v) for v in runs.values()) < 2
    labels = {
        "r0": f"r₀ real reward (γ = {config.r0_gamma:g})",
        "r1": f"r₁ imitate the perturbed expert (γ = {config.r1_gamma:g})",
    }
    end = min(float(np.asarray(r["samples"])[-1]) for v in runs.values() for r in v)
    grid = np.unique(np.concatenate([np.asarray(r["samples"]) for v in runs.values() for r in v]))
    grid = grid[grid <= end]
    curves: dict[str, dict[str, CurveStats]] = {c: {} for c in _COLUMNS}
    for k in REWARDS:
        for j, c in enumerate(_COLUMNS):
            curves[c][labels[k]] = CurveStats.from_runs(
                [np.asarray(r["samples"]) for r in runs[k]],
                [np.asarray(r["evals"])[:, j] for r in runs[k]],
                grid=grid,
                allow_single=single,
            )
    ret = curves["discounted_r0"]
    cross = find_crossover(grid, ret[labels["r1"]].mean, ret[labels["r0"]].mean, atol=1e-9)
    # Per run: does this r₀ run overtake the mean r₁ curve for good?
    per_run = [
        find_crossover(grid, ret[labels["r1"]].mean, values, atol=1e-9)
        for values in ret[labels["r0"]].values
    ]
    stats: dict[str, Any] = {
        "expert": dict(zip(_COLUMNS, np.asarray(ref["expert"]).tolist(), strict=True)),
        "perturbed": dict(zip(_COLUMNS, np.asarray(ref["perturbed"]).tolist(), strict=True)),
        "crossover": {"kind": cross.kind, "samples": cross.x, "text": cross.describe("r₁", "r₀")},
        "per_run_crossover": [{"kind": c.kind, "samples": c.x} for c in per_run],
    }
    for k in REWARDS:
        stats[k] = _reward_stats(curves, labels[k], runs[k], end)
    early_x = float(grid[min(2, grid.size - 1)])
    return MountainCarSummary(
        labels=labels,
        curves=curves,
        stats=stats,
        end=end,
        early_samples=early_x,
        early_return={k: curve_at(ret[labels[k]], early_x)[0] for k in REWARDS},
        median_samples_to_success={
            k: float(np.median(stats[k]["samples_to_full_success"])) for k in REWARDS
        },
        run_crossovers=[c.x for c in per_run if c.kind == "crossover" and c.x is not None],
        n_seeds=min(len(v) for v in runs.values()),
    )


def decide(config: MountainCarConfig, summary: MountainCarSummary) -> Verdict:
    """:func:`mountaincar_verdict` on the summary's numbers."""
    return mountaincar_verdict(summary.verdict_stats())


_MEASURED = (
    "Expert π^E: discounted r₀ {expert_return:.1f}, {expert_success:.0%} success in "
    "{expert_time:.0f} steps; π̃: {tilde_return:.1f}, {tilde_success:.0%} in {tilde_time:.0f} "
    "steps. At {early} samples: discounted r₀ r₁ {early_r1:.1f} vs r₀ {early_r0:.1f}. At the end "
    "({end}): r₁ {r1_return}, success {r1_success}, {r1_time} steps; r₀ {r0_return}, success "
    "{r0_success}, {r0_time} steps (brackets: {ci_label}). Median samples to the first "
    "checkpoint with 100 % success: r₁ {r1_to_success}, r₀ {r0_to_success}; mean curves: "
    "{crossover}; single r₀ runs overtake the mean r₁ curve for good in {n_overtake}/{n_runs} "
    "runs{overtake_median}."
)
"""The measured prose; :func:`render` fills it."""

_NOTES = (
    "Checkpoint policies are the mean (deterministic) policies, clipped to [-1, 1], each "
    "run for {episodes} episodes of at most 999 steps from the same reset "
    "seeds. The expert and π̃ are evaluated on the same episodes. 'reproduced' needs r₁ "
    "ahead early and r₀ ahead (for good) by the end of the budget."
)


def _final_text(summary: MountainCarSummary, k: str, c: str, digits: int = 1) -> str:
    """Reward ``k``'s final value of column ``c``, with its interval when there are several runs."""
    m, lo, hi = summary.stats[k][c]["final"]
    return f"{m:.{digits}f}" + (
        f" ({lo:.{digits}f} to {hi:.{digits}f})" if math.isfinite(lo) else ""
    )


def _figure(summary: MountainCarSummary) -> Any:
    """Fig 3.6: discounted r₀ return, success rate and time to goal over samples."""
    expert, tilde = summary.stats["expert"], summary.stats["perturbed"]
    fig = band_figure(
        [
            (
                "Discounted r₀ return (γ = 0.99)",
                summary.curves["discounted_r0"],
                "samples",
                "return",
            ),
            ("Success rate", summary.curves["success"], "samples", "episodes reaching the goal"),
            (
                "Time to goal",
                summary.curves["time_to_goal"],
                "samples",
                "steps (999 = not reached)",
            ),
        ],
        hlines=[
            {
                f"π^E ({expert['discounted_r0']:.1f})": expert["discounted_r0"],
                f"perturbed expert ({tilde['discounted_r0']:.1f})": tilde["discounted_r0"],
            },
            {},
            {
                f"π^E ({expert['time_to_goal']:.0f})": expert["time_to_goal"],
                f"perturbed expert ({tilde['time_to_goal']:.0f})": tilde["time_to_goal"],
            },
        ],
        suptitle="Mountain Car: REINFORCE on r₀ (3.65) vs r₁ (3.66) (Fig 3.6)",
    )
    fig.axes[1].set_ylim(-0.05, 1.05)
    fig.axes[2].set_ylim(0.0, 1050.0)
    return fig


def render(config: MountainCarConfig, summary: MountainCarSummary, verdict: Verdict) -> Outcome:
    """Fig 3.6, the curve tables, key numbers and the measured prose."""
    expert, tilde = summary.stats["expert"], summary.stats["perturbed"]
    cross = summary.stats["crossover"]
    run_x = summary.run_crossovers
    n_runs = len(summary.stats["per_run_crossover"])
    med = summary.median_samples_to_success
    measured = _MEASURED.format(
        expert_return=expert["discounted_r0"],
        expert_success=expert["success"],
        expert_time=expert["time_to_goal"],
        tilde_return=tilde["discounted_r0"],
        tilde_success=tilde["success"],
        tilde_time=tilde["time_to_goal"],
        early=fmt_samples(summary.early_samples),
        early_r1=summary.early_return["r1"],
        early_r0=summary.early_return["r0"],
        end=fmt_samples(summary.end),
        r1_return=_final_text(summary, "r1", "discounted_r0"),
        r1_success=_final_text(summary, "r1", "success", 2),
        r1_time=_final_text(summary, "r1", "time_to_goal", 0),
        r0_return=_final_text(summary, "r0", "discounted_r0"),
        r0_success=_final_text(summary, "r0", "success", 2),
        r0_time=_final_text(summary, "r0", "time_to_goal", 0),
        ci_label=seed_ci_label(summary.n_seeds),
        r1_to_success=fmt_samples(med["r1"]),
        r0_to_success=fmt_samples(med["r0"]),
        crossover=cross["text"],
        n_overtake=len(run_x),
        n_runs=n_runs,
        overtake_median=(
            f" (median at {fmt_samples(float(np.median(run_x)))} samples)" if run_x else ""
        ),
    )
    return Outcome(
        results=dict(summary.stats),
        measured=measured,
        figures={"mountaincar": _figure(summary)},
        tables={f"{c}_curves": curves_table(summary.curves[c], label="reward") for c in _COLUMNS},
        key_numbers={
            "r₁ final success": _final_text(summary, "r1", "success", 2),
            "r₀ final success": _final_text(summary, "r0", "success", 2),
            "r₀ overtakes r₁ at": (
                fmt_samples(cross["samples"]) if cross["samples"] is not None else cross["kind"]
            ),
            "r₀ runs overtaking r₁": f"{len(run_x)}/{n_runs}",
        },
        reproduced=verdict.reproduced,
        notes=_NOTES.format(episodes=config.eval_episodes),
    )


register(
    Experiment(
        name="irl-mountaincar",
        title="Mountain Car: almost sparse real reward vs dense imitation reward",
        thesis_ref="Fig 3.6",
        claim="The real reward r₀ (needs a large γ) leads to the optimal policy and is preferable "
        "with many samples; the dense reward r₁ imitating a perturbed expert is sub-optimal but "
        "easy to learn with a small γ, and preferable when samples are few.",
        config_cls=MountainCarConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={"sample_budget": 15_000, "n_checkpoints": 3, "eval_episodes": 2},
        default_seeds=5,
        quick_seeds=1,
    )
)
