"""``irl-pitch``: REINFORCE on the real reward r₀ against the biased reward r₁ on aircraft pitch
control (thesis §3.4.3.2, eqs. 3.59-3.64, Fig 3.5; SPEC §7).

System: the 3-D pitch-control LQG sampled at 1 s (3.61), ``Q = diag(0, 0, 500)``, ``R = 1``
(:func:`frugalrl.envs.pitch_control_system`). Rewards:

- r₀ (3.62) ``= -sᵀQs - aᵀRa``, the real reward, learned with γ^E = 0.9 and horizon 10;
- r₁ (3.63)-(3.64): the reward the sample-aware IRL solver returns, ``r_θ* = θ*₀ r₀ + θ*₁
  Q_s̄^{π^E}`` with its discount γ*, solved for each forward budget M of ``irl_budgets`` (ε₁(M, γ)
  of 3.52) from the unit's own data: D_LSTD = 40 initial states U[-1, 1]³ × 5 expert steps with
  action noise N(0, 0.05²), D_IRL = 200 states, N = 200, c = 0.01, the learner class of the
  unit, ψ and the preset of ``irl_preset`` (:func:`frugalrl.irl.lqg_irl_problem`), W₂; the
  solve starts from the centre of Θ × [0, γ_max] and is validated (Riccati policy of the learned
  reward vs the expert, flagged when > 5 % away). ``Q_s̄^{π^E}`` is the exact Q-function of the
  expert of the *shifted* problem at γ^E; the printed goal ``s̄ = [0.7854, 0, 0.5236]`` is not an
  equilibrium (``docs/foundation.md``); the shifted problem uses the cost-equivalent equilibrium
  ``[0, 0, 0.5236]`` (same state cost for every state, since Q weighs only the pitch angle),
  whose expert is ``u = -K s + 0.267`` with the same gain K as the original expert. REINFORCE on
  r₁ uses horizon 1 when γ* = 0 (a Q-function as reward) and ``r1_horizon`` otherwise; the
  r₁(M) curve is read at M samples against r₀'s.

REINFORCE (Gaussian policy, mean linear in the state, from η = 0; 20 fixed initial states
U[-1, 1]³, one trajectory each per update; Adam steps) on each reward; the curve is the
cumulative real reward r₀ of the mean policy over 20 steps from 50 fixed states. Two learner
classes: ``linear`` (``a = η s``, "policy linear in the 3-D state") and ``offset``
(``a = η [s; 1]``). With ``linear`` the goal shift of r₁ reaches the learner only through the
non-zero mean of the 20 training states (its greedy policy's offset is projected onto the
state), so r₁'s bias is small; with ``offset`` the learner can follow the shifted expert and
holds the pitch at 0.52 rad, a large bias under r₀.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from frugalrl.config import (
    Count,
    Discount,
    LearningRate,
    NonNegativeFloat,
    PositiveFloat,
    Samples,
    StdDev,
    UnitInterval,
    check_memory,
)
from frugalrl.envs.lqg import BatchedLQG, affine_policy_q, optimal_policy
from frugalrl.envs.pitch import PITCH_SHIFTED_GOAL, cost_equivalent_goal, pitch_control_system
from frugalrl.errors import ConfigError
from frugalrl.evaluation.plotting import band_figure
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
from frugalrl.features.base import LinearFeatures
from frugalrl.irl import IRL_PRESETS, IRLResult, lqg_irl_problem, solve_irl
from frugalrl.rl.policies import LinearGaussianPolicy
from frugalrl.rl.reinforce import ReinforceConfig, reinforce

__all__ = [
    "PitchConfig",
    "PitchStats",
    "pitch_verdict",
    "r1_ahead",
    "reward_keys",
    "shifted_expert_q",
    "solve_pitch_irl",
]

POLICIES = ("linear", "offset")


@dataclass(frozen=True)
class PitchConfig:
    """Settings of Fig 3.5 (the thesis gives the system, the rewards and 5 runs; the learning
    settings are choices, see the module docstring and ``docs/irl.md``)."""

    gamma_expert: Discount = 0.9
    """Discount the expert of the shifted problem is optimal for, and of its Q-function r₁."""
    policies: tuple[str, ...] = ("linear", "offset")
    """Learner classes: ``linear`` (a = ηs) and/or ``offset`` (a = η[s; 1])."""
    r0_gamma: Discount = 0.9
    """Training discount on r₀ (the real reward needs the expert's discount)."""
    r0_horizon: Count = 10
    """REINFORCE horizon on r₀ (0.9¹⁰ ≈ 0.35; the closed loop settles in a few steps)."""
    irl_budgets: tuple[float, ...] = (2_000.0, 16_000.0, 100_000.0)
    """Forward budgets M of ε₁(M, γ) (3.52) for which r₁ = r_θ*(M) with γ*(M) is solved; each
    r₁(M) curve is compared with r₀ at M samples."""
    irl_preset: str = "recover-expert"
    """Formulation of the pitch IRL problem (:data:`frugalrl.irl.IRL_PRESETS`; the learner's
    offset follows ``policies``). ``thesis-literal`` (ψ without linear and constant terms) cannot
    represent Q_s̄'s constant: its solve stops at the iteration cap (docs/irl.md)."""
    irl_c: PositiveFloat = 0.01
    """Constant c of ε₁ and ε₂ (3.52)."""
    r1_horizon: Count = 10
    """REINFORCE horizon on r₁ when γ* > 0 (γ* = 0: one step, a Q-function as reward)."""
    sample_budget: Samples = 100_000
    """Learning samples per run (at least one update: ``n_init_states`` trajectories of the
    longer horizon)."""
    n_init_states: Count = 20
    """Fixed initial states U[-1, 1]³, drawn once per run (one trajectory each per update)."""
    policy_std: StdDev = 0.2
    """Std of the Gaussian policy (elevator angle, rad)."""
    optimizer: Literal["sgd", "adam"] = "adam"
    """Update rule (Adam: r₀ and r₁ have gradients of very different scales, Q = 500)."""
    learning_rate: LearningRate = 0.05
    """Initial step size."""
    lr_schedule: Literal["constant", "inv_sqrt", "exponential"] = "inv_sqrt"
    """Step-size schedule over updates."""
    eval_horizon: Count = 20
    """Steps of the evaluation rollouts (cumulative r₀ over this many steps)."""
    eval_gamma: UnitInterval = 1.0
    """Discount of the evaluation return (1: the cumulative reward of Fig 3.5)."""
    n_eval_states: Count = 50
    """Evaluation initial states U[-1, 1]³ (shared by both rewards of a run)."""
    eval_spacing: Samples = 400
    """Approximate learning samples between evaluations."""
    early_samples: Samples = 2_000
    """"Small sample size": where the two rewards' returns are compared."""
    thesis_crossover: NonNegativeFloat = 16_000
    """Sample count below which the thesis reports r₁ better (≈ 16 000)."""

    def __post_init__(self) -> None:
        if not self.policies or any(p not in POLICIES for p in self.policies):
            raise ConfigError(f"policies must be a non-empty subset of {POLICIES}")
        for name in ("r0_horizon", "r1_horizon", "sample_budget", "n_init_states"):
            if int(getattr(self, name)) < 1:
                raise ConfigError(f"{name} must be >= 1")
        if not self.irl_budgets or any(not float(m) > 0 for m in self.irl_budgets):
            raise ConfigError("irl_budgets must be a non-empty list of budgets M > 0")
        if len(set(self.irl_budgets)) != len(self.irl_budgets):
            raise ConfigError(f"irl_budgets lists a budget twice: {list(self.irl_budgets)}")
        if self.irl_preset not in IRL_PRESETS:
            raise ConfigError(f"irl_preset must be one of {list(IRL_PRESETS)}")
        if not (math.isfinite(self.irl_c) and self.irl_c > 0):
            raise ConfigError(f"irl_c must be a finite number > 0, got {self.irl_c}")
        if not 0 < self.early_samples < self.sample_budget:
            raise ConfigError("early_samples must lie between 0 and sample_budget")
        update = self.n_init_states * max(self.r0_horizon, self.r1_horizon)
        if self.sample_budget < update:
            raise ConfigError(
                f"sample_budget ({self.sample_budget}) is less than one REINFORCE update "
                f"(n_init_states × max(r0_horizon, r1_horizon) = {update} samples); raise it"
            )
        check_memory(
            {
                "n_init_states × max(r0_horizon, r1_horizon)": 80.0 * update,
                "n_eval_states × eval_horizon": 80.0 * self.n_eval_states * self.eval_horizon,
            }
        )


def shifted_expert_q(gamma_expert: float) -> tuple[Any, Any]:
    """``(Q_s̄^{π^E}, expert offset)``: the exact Q-function (3.63) of the expert of the shifted
    pitch problem (cost-equivalent goal of :data:`PITCH_SHIFTED_GOAL`) and that expert's offset
    ``k`` in ``u = -K s + k``."""
    shifted = pitch_control_system(goal=PITCH_SHIFTED_GOAL, equivalent_goal=True)
    Ks, ks = optimal_policy(shifted, gamma_expert)
    return affine_policy_q(shifted, Ks, gamma_expert, ks), ks


def reward_keys(config: PitchConfig) -> list[str]:
    """Unit reward keys: ``"r0"`` and ``"r1_M=<M>"`` for each budget of ``irl_budgets``."""
    return ["r0", *(f"r1_M={float(m):g}" for m in config.irl_budgets)]


def solve_pitch_irl(
    config: PitchConfig, budget: float, offset: bool, rng: np.random.Generator
) -> IRLResult:
    """The pitch IRL problem (3.62)-(3.64) for forward budget M = ``budget``, solved from data
    drawn with ``rng`` (module docstring)."""
    system = pitch_control_system()
    goal = cost_equivalent_goal(system.A, system.B, system.Q, PITCH_SHIFTED_GOAL)
    problem = lqg_irl_problem(
        system,
        goal,
        rng=rng,
        gamma_expert=config.gamma_expert,
        preset=config.irl_preset,  # type: ignore[arg-type]
        policy_offset=offset,
        M=float(budget),
        c1=config.irl_c,
        setting_name="pitch_control",
    )
    return solve_irl(problem)


@dataclass(frozen=True, eq=False)
class _Reward:
    reward: Any

    def __call__(self, obs: Any, act: Any, next_obs: Any) -> Any:
        return self.reward(obs, act)


def _units(config: PitchConfig, seeds: Sequence[int]) -> list[Unit]:
    return [
        Unit(key=f"policy={p}/reward={r}/seed={s}", seed=s, params={"policy": p, "reward": r})
        for p in config.policies
        for r in reward_keys(config)
        for s in seeds
    ]


def _run_unit(config: PitchConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    pol_kind, kind = str(unit.params["policy"]), str(unit.params["reward"])
    system = pitch_control_system()
    offset = pol_kind == "offset"
    policy = LinearGaussianPolicy(
        4 if offset else 3,
        1,
        std=np.full(1, config.policy_std),
        features=LinearFeatures(constant=True) if offset else None,
    )
    irl: dict[str, Any] = {}
    if kind.startswith("r1_M="):
        budget = float(kind.split("=", 1)[1])
        sol = solve_pitch_irl(config, budget, offset, ctx.rng)
        reward_fn: Any = _Reward(sol.reward_function())
        gamma = sol.gamma
        horizon = 1 if gamma <= 1e-9 else config.r1_horizon
        v = sol.validation
        irl = {
            "irl_budget": budget,
            "irl_theta": np.asarray(sol.theta, dtype=np.float64),
            "irl_gamma": float(sol.gamma),
            "irl_value": float(sol.value),
            "irl_converged": bool(sol.converged),
            "irl_iterations": int(sol.n_iterations),
            "irl_flagged": bool(sol.flagged),
            "irl_gain_error": math.nan if v is None or v.gain_error is None else v.gain_error,
            "irl_horizon": horizon,
        }
    else:
        reward_fn, gamma, horizon = None, config.r0_gamma, config.r0_horizon
    per_update = config.n_init_states * horizon
    rcfg = ReinforceConfig(
        sample_budget=config.sample_budget,
        horizon=horizon,
        trajectories_per_update=config.n_init_states,
        gamma=gamma,
        learning_rate=config.learning_rate,
        lr_schedule=config.lr_schedule,
        optimizer=config.optimizer,
        fixed_init_states=config.n_init_states,
        eval_every=max(1, round(config.eval_spacing / per_update)),
        n_eval_states=config.n_eval_states,
        eval_horizon=config.eval_horizon,
        eval_gamma=config.eval_gamma,
    )
    eval_states = np.random.default_rng([unit.seed, 31337]).uniform(
        -1.0, 1.0, size=(config.n_eval_states, 3)
    )
    res = reinforce(
        BatchedLQG(system),
        policy,
        rcfg,
        seed=ctx.seed,
        reward_fn=reward_fn,
        eval_states=eval_states,
        progress=ctx.progress,
    )
    K, _ = optimal_policy(system, config.gamma_expert)
    expert = LinearGaussianPolicy(3, 1, params=(-K).reshape(-1), std=np.full(1, config.policy_std))
    x = eval_states
    expert_return = 0.0
    for t in range(config.eval_horizon):
        u = expert.mean(x)
        x, r = BatchedLQG(system).step(x, u, ctx.rng)
        expert_return += config.eval_gamma**t * float(np.mean(r))
    return {
        "policy": pol_kind,
        "reward": kind,
        **irl,
        "expert_return": expert_return,
        "samples": res.curve.samples.astype(np.float64),
        "eval_return": np.asarray(res.curve.eval_return, dtype=np.float64),
        "final_params": np.asarray(res.curve.params[-1], dtype=np.float64),
    }


Interval = tuple[float, float, float]
"""``(mean, lo, hi)`` of a return over the runs (lo/hi: the seed confidence interval)."""


def r1_ahead(r1: Interval, r0: Interval) -> tuple[bool, bool]:
    """``(better, clearly better)``: r₁'s mean return is above r₀'s; r₁'s interval lies entirely
    above r₀'s (lower bound above the other's upper bound)."""
    return bool(r1[0] > r0[0]), bool(r1[1] > r0[2])


@dataclass(frozen=True)
class PitchStats:
    """What :func:`pitch_verdict` uses: returns of the first learner class of ``policies`` at
    the smallest and the largest IRL budget M (r₀ at the same number of samples)."""

    r1_small: Interval
    """Return of REINFORCE on the IRL reward r₁(M) at the smallest M."""
    r0_small: Interval
    """Return of REINFORCE on the real reward r₀ at the same samples."""
    r1_large: Interval
    """Return on r₁(M) at the largest M."""
    r0_large: Interval
    """Return on r₀ at the same samples."""
    single_budget: bool
    """Only one budget M (the smallest is the largest)."""


def pitch_verdict(stats: PitchStats) -> Verdict:
    """Whether Fig 3.5's claim (thesis §3.4.3.2) holds: with few samples the IRL reward r₁ beats
    the real reward r₀, and r₀ catches up as the sample budget grows.

    Rule: not reproduced when r₁'s mean return is not above r₀'s at the smallest M, or (with
    more than one M) r₁ is clearly ahead (intervals apart) at the largest M; reproduced when r₁
    is clearly ahead at the smallest M and (with more than one M) its mean is not above r₀'s
    at the largest; otherwise (means on the claim's side but overlapping intervals) no verdict.
    """
    small_better, small_clearly = r1_ahead(stats.r1_small, stats.r0_small)
    large_better, large_clearly = r1_ahead(stats.r1_large, stats.r0_large)
    reproduced: bool | None
    if not small_better or (not stats.single_budget and large_clearly):
        reproduced = False
        reason = "r₁ not ahead at the smallest budget, or clearly ahead at the largest"
    elif small_clearly and (stats.single_budget or not large_better):
        reproduced = True
        reason = "r₁ clearly ahead at the smallest budget and not ahead at the largest"
    else:
        reproduced = None
        reason = "means on the claim's side, but the intervals overlap"
    return Verdict(
        reproduced=reproduced,
        reason=reason,
        checks={
            "r1_better_small": small_better,
            "r1_clearly_better_small": small_clearly,
            "r1_better_large": large_better,
            "r1_clearly_better_large": large_clearly,
        },
    )


@dataclass(frozen=True)
class PitchPolicySummary:
    """One learner class's statistics (:class:`PitchSummary`)."""

    stats: dict[str, Any]
    """Per reward key: the IRL solves and the returns at M and at the end, r₁'s crossover, and
    the expert's return (``expert_return``), as written to ``results.json``."""
    return_curves: dict[str, CurveStats]
    """Curve label → the cumulative r₀ return over samples (the curve tables)."""
    cost_curves: dict[str, CurveStats]
    """Curve label → the cost ``-Σ r₀`` over samples (the figure)."""


@dataclass(frozen=True)
class PitchSummary:
    """What :func:`summarize` computes from the unit results: the statistics the verdict and the
    rendering use."""

    expert_gain: Sequence[Sequence[float]]
    """The expert's gain -K of the pitch problem at γ^E."""
    shifted_expert_offset: Sequence[float]
    """The offset k of the expert of the shifted problem (``u = -K s + k``)."""
    budgets: Mapping[str, float]
    """r₁ reward key → its forward budget M, in the order of ``irl_budgets``."""
    policies: Mapping[str, PitchPolicySummary]
    """Learner class → its statistics, in the order of ``policies``."""
    solver_rows: Sequence[tuple[Any, ...]]
    """One row per (learner class, M, run) of the IRL solves."""

    def verdict_stats(self, config: PitchConfig) -> PitchStats:
        """The numbers :func:`pitch_verdict` decides on: the first learner class, smallest and
        largest M."""
        main = self.policies[config.policies[0]].stats
        small = min(self.budgets, key=self.budgets.__getitem__)
        large = max(self.budgets, key=self.budgets.__getitem__)
        return PitchStats(
            r1_small=main[small]["return_at_budget"],
            r0_small=main[small]["r0_return_at_budget"],
            r1_large=main[large]["return_at_budget"],
            r0_large=main[large]["r0_return_at_budget"],
            single_budget=small == large,
        )


def _solve_stats(m: float, runs: Sequence[UnitResult]) -> dict[str, Any]:
    """The IRL solves of one budget M over the runs."""
    return {
        "budget": m,
        "gamma_star": [float(r["irl_gamma"]) for r in runs],
        "theta_star": np.stack([np.asarray(r["irl_theta"]) for r in runs]).tolist(),
        "value": [float(r["irl_value"]) for r in runs],
        "converged": int(sum(bool(r["irl_converged"]) for r in runs)),
        "flagged": int(sum(bool(r["irl_flagged"]) for r in runs)),
        "gain_error": [float(r["irl_gain_error"]) for r in runs],
        "horizon": [int(r["irl_horizon"]) for r in runs],
        "n_runs": len(runs),
    }


def _solver_rows(pol: str, m: float, runs: Sequence[UnitResult]) -> list[tuple[Any, ...]]:
    """The rows of the ``irl_solves`` table of one learner class and budget M."""
    return [
        (
            pol,
            m,
            i,
            float(r["irl_gamma"]),
            *np.asarray(r["irl_theta"]).tolist(),
            float(r["irl_value"]),
            bool(r["irl_converged"]),
            bool(r["irl_flagged"]),
            float(r["irl_gain_error"]),
        )
        for i, r in enumerate(runs)
    ]


def _returns_at_budget(
    curves: Mapping[str, CurveStats], r1: str, r0: str, grid: Any, m: float, end: float
) -> dict[str, Any]:
    """r₁(M)'s and r₀'s returns at M samples, r₁'s final return, their crossover and which is
    ahead at M."""
    at = min(m, end)
    cross = find_crossover(grid, curves[r1].mean, curves[r0].mean, atol=1e-9)
    r1_ret, r0_ret = curve_at(curves[r1], at), curve_at(curves[r0], at)
    better, clearly = r1_ahead(r1_ret, r0_ret)
    return {
        "return_at_budget": r1_ret,
        "r0_return_at_budget": r0_ret,
        "final_return": curve_at(curves[r1], end),
        "crossover": {
            "kind": cross.kind,
            "samples": cross.x,
            "text": cross.describe(f"r₁(M = {fmt_samples(m)})", "r₀"),
        },
        "r1_better_at_budget": better,
        # Better beyond doubt: the 95 % intervals over runs do not overlap.
        "r1_clearly_better_at_budget": clearly,
        "r0_clearly_better_at_budget": bool(r0_ret[1] > r1_ret[2]),
    }


def _policy_summary(
    config: PitchConfig, pol: str, results: Mapping[str, UnitResult], budgets: Mapping[str, float]
) -> tuple[PitchPolicySummary, list[tuple[Any, ...]]]:
    """One learner class's statistics and its rows of the ``irl_solves`` table."""
    keys = reward_keys(config)
    runs = {k: select_runs(results, policy=pol, reward=k) for k in keys}
    single = min(len(v) for v in runs.values()) < 2
    end = min(float(np.asarray(r["samples"])[-1]) for v in runs.values() for r in v)
    grid = np.unique(np.concatenate([np.asarray(r["samples"]) for v in runs.values() for r in v]))
    grid = grid[grid <= end]
    labels = {"r0": f"r₀ real reward (γ = {config.r0_gamma:g}, H = {config.r0_horizon})"}
    s: dict[str, Any] = {}
    rows: list[tuple[Any, ...]] = []
    for k, m in budgets.items():
        s[k] = _solve_stats(m, runs[k])
        labels[k] = (
            f"r₁ = IRL reward for M = {fmt_samples(m)} (median γ* = "
            f"{np.median(s[k]['gamma_star']):.2f}, θ*₀ = "
            f"{np.median(np.asarray(s[k]['theta_star'])[:, 0]):.2f})"
        )
        rows += _solver_rows(pol, m, runs[k])

    def curves_of(sign: float) -> dict[str, CurveStats]:
        return {
            labels[k]: CurveStats.from_runs(
                [np.asarray(r["samples"]) for r in runs[k]],
                [sign * np.asarray(r["eval_return"]) for r in runs[k]],
                grid=grid,
                allow_single=single,
            )
            for k in keys
        }

    curves, costs = curves_of(1.0), curves_of(-1.0)
    s["r0"] = {"final_return": curve_at(curves[labels["r0"]], end)}
    for k, m in budgets.items():
        s[k].update(_returns_at_budget(curves, labels[k], labels["r0"], grid, m, end))
    s["expert_return"] = float(
        np.mean([float(r["expert_return"]) for v in runs.values() for r in v])
    )
    return PitchPolicySummary(stats=s, return_curves=curves, cost_curves=costs), rows


def summarize(config: PitchConfig, results: Mapping[str, UnitResult]) -> PitchSummary:
    """Per learner class: return curves over runs per reward, the IRL solves per budget M, the
    returns at M samples and the crossovers; the expert's gain and the shifted expert's offset."""
    K, _ = optimal_policy(pitch_control_system(), config.gamma_expert)
    _, k_shift = shifted_expert_q(config.gamma_expert)
    budgets = {f"r1_M={float(m):g}": float(m) for m in config.irl_budgets}
    policies: dict[str, PitchPolicySummary] = {}
    solver_rows: list[tuple[Any, ...]] = []
    for pol in config.policies:
        policies[pol], rows = _policy_summary(config, pol, results, budgets)
        solver_rows += rows
    return PitchSummary(
        expert_gain=(-K).tolist(),
        shifted_expert_offset=k_shift.tolist(),
        budgets=budgets,
        policies=policies,
        solver_rows=solver_rows,
    )


def decide(config: PitchConfig, summary: PitchSummary) -> Verdict:
    """:func:`pitch_verdict` on the summary's numbers."""
    return pitch_verdict(summary.verdict_stats(config))


_MEASURED = (
    "{policies} (returns in brackets: {ci_label}) (thesis: r₁ better below ≈ {thesis} "
    "samples). Expert gain -K = {gain}, shifted expert offset {offset:.3f}."
)
"""The measured prose; :func:`render` fills it (``policies``: the :data:`_POLICY_PART` of each
learner class, joined by `` | ``)."""

_POLICY_PART = "{pol} learner (expert {expert:.0f}): {budgets}"
"""One learner class's part of the measured prose (``budgets``: its :data:`_BUDGET_PART`
sentences joined by ``; ``)."""

_BUDGET_PART = (
    "M = {m}: IRL γ* = {gamma:.2f}, θ*₀ = {theta0:.2f} (converged {converged}/{n}, flagged "
    "{flagged}/{n}); cumulative r₀ at {at} samples r₁ {r1} vs r₀ {r0}"
)
"""One budget M's sentence of the measured prose."""

_NOTES = (
    "r₁ comes from the sample-aware IRL solver (θ*, γ*) for each budget M, not from "
    "hand-set discounts. The verdict uses the first learner class of `policies`: "
    "reproduced "
    "when r₁ of the smallest M is above r₀ at M samples beyond the 95 % "
    "percentile-bootstrap CIs over runs (seeded, as printed) and "
    "not above it at the largest M; not reproduced when r₁ is behind at the smallest M or "
    "clearly ahead at the largest; no verdict when the means agree with the claim but the "
    "CIs overlap. The "
    "shifted goal is the cost-equivalent equilibrium [0, 0, 0.5236] of the printed "
    "[0.7854, 0, 0.5236]."
)


def _ret(v: Interval) -> str:
    """A return at M samples, with its interval when there are several runs."""
    m, lo, hi = v
    return f"{m:.0f}" + (f" ({lo:.0f} to {hi:.0f})" if np.isfinite(lo) else "")


def _policy_text(config: PitchConfig, summary: PitchSummary, pol: str) -> str:
    """One learner class's part of the measured prose."""
    s = summary.policies[pol].stats
    sentences = [
        _BUDGET_PART.format(
            m=fmt_samples(m),
            gamma=np.median(s[k]["gamma_star"]),
            theta0=np.median(np.asarray(s[k]["theta_star"])[:, 0]),
            converged=s[k]["converged"],
            flagged=s[k]["flagged"],
            n=s[k]["n_runs"],
            at=fmt_samples(min(m, config.sample_budget)),
            r1=_ret(s[k]["return_at_budget"]),
            r0=_ret(s[k]["r0_return_at_budget"]),
        )
        for k, m in summary.budgets.items()
    ]
    return _POLICY_PART.format(pol=pol, expert=s["expert_return"], budgets="; ".join(sentences))


def _figure(config: PitchConfig, summary: PitchSummary) -> Any:
    """Fig 3.5: the cost of each reward's learner over samples, one panel per learner class."""
    panels, lines = [], []
    for pol, p in summary.policies.items():
        panels.append(
            (
                f"learner a = η{'[s; 1]' if pol == 'offset' else 's'}",
                p.cost_curves,
                "samples",
                f"cost -Σ r₀ over {config.eval_horizon} steps (lower is better)",
            )
        )
        cost = -p.stats["expert_return"]
        lines.append({f"expert π^E ({cost:.0f})": cost})
    fig = band_figure(
        panels, hlines=lines, suptitle="Pitch control: REINFORCE on r₀ vs the IRL r₁(M) (Fig 3.5)"
    )
    for ax in fig.axes[: len(panels)]:
        ax.set_xscale("symlog", linthresh=max(100.0, config.sample_budget / 500))
        ax.set_xlim(left=0.0)
        ax.set_yscale("log")
    return fig


_SOLVES_HEADER = (
    "policy",
    "M",
    "run",
    "gamma_star",
    "theta0",
    "theta1",
    "F",
    "converged",
    "flagged",
    "gain_error",
)


def _key_numbers(config: PitchConfig, summary: PitchSummary) -> dict[str, Any]:
    """Per learner class and budget M: r₁ ahead at M (and beyond the CIs) and the median γ*."""
    key_numbers: dict[str, Any] = {}
    for pol, p in summary.policies.items():
        for k, m in summary.budgets.items():
            x, at = p.stats[k], fmt_samples(m)
            key_numbers[f"{pol}: r₁ better at M = {at}"] = x["r1_better_at_budget"]
            key_numbers[f"{pol}: r₁ better beyond the CIs at M = {at}"] = x[
                "r1_clearly_better_at_budget"
            ]
            key_numbers[f"{pol}: γ*(M = {at})"] = round(float(np.median(x["gamma_star"])), 3)
    key_numbers["thesis crossover"] = fmt_samples(config.thesis_crossover)
    return key_numbers


def render(config: PitchConfig, summary: PitchSummary, verdict: Verdict) -> Outcome:
    """Fig 3.5, the curve and IRL-solve tables, key numbers and the measured prose."""
    tables: dict[str, Any] = {
        f"return_curves_{pol}": curves_table(p.return_curves, label="reward")
        for pol, p in summary.policies.items()
    }
    tables["irl_solves"] = (_SOLVES_HEADER, list(summary.solver_rows))
    n_seeds = min(
        int(p.stats[k]["n_runs"]) for p in summary.policies.values() for k in summary.budgets
    )
    measured = _MEASURED.format(
        policies=" | ".join(_policy_text(config, summary, pol) for pol in summary.policies),
        ci_label=seed_ci_label(n_seeds),
        thesis=fmt_samples(config.thesis_crossover),
        gain=np.round(np.asarray(summary.expert_gain)[0], 3).tolist(),
        offset=float(summary.shifted_expert_offset[0]),
    )
    return Outcome(
        results={
            "expert_gain": list(summary.expert_gain),
            "shifted_expert_offset": list(summary.shifted_expert_offset),
            "policies": {pol: p.stats for pol, p in summary.policies.items()},
        },
        measured=measured,
        figures={"pitch_returns": _figure(config, summary)},
        tables=tables,
        key_numbers=_key_numbers(config, summary),
        reproduced=verdict.reproduced,
        notes=_NOTES,
    )


register(
    Experiment(
        name="irl-pitch",
        title="Pitch control: real reward r₀ vs biased reward r₁ under a sample budget",
        thesis_ref="Fig 3.5",
        claim="r₀ leads to higher cumulative rewards in the long run, but the biased r₁ that "
        "sample-aware IRL returns for a small budget M performs better when samples are "
        "limited (below ≈ 16 000).",
        config_cls=PitchConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={
            "sample_budget": 10_000,
            "n_eval_states": 20,
            "irl_budgets": (2_000.0, 10_000.0),
            "policies": ("linear",),
        },
        default_seeds=5,
        quick_seeds=2,
    )
)
