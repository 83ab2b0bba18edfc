"""``irl-pitch``: REINFORCE on the real reward r₀ against the biased reward r₁ on aircraft pitch
control (thesis §3.4.3.2, eqs. 3.59-3.64, Fig 3.5; SPEC §7).

System: the 3-D pitch-control LQG sampled at 1 s (3.61), ``Q = diag(0, 0, 500)``, ``R = 1``
(:func:`frugalrl.envs.pitch_control_system`). Rewards:

- r₀ (3.62) ``= -sᵀQs - aᵀRa``, the real reward, learned with γ^E = 0.9 and horizon 10;
- r₁ (3.63) ``= Q_s̄^{π^E}(s, a)``, the exact Q-function of the expert of the *shifted* problem at
  γ^E, learned with γ = 0 and horizon 1 (a Q-function as reward: its greedy policy is that
  expert, so one step suffices — the same (γ* = 0, H = 1) pairing as Figs 3.2-3.3). The printed
  goal ``s̄ = [0.7854, 0, 0.5236]`` is not an equilibrium (``docs/foundation.md``); the shifted
  problem uses the cost-equivalent equilibrium ``[0, 0, 0.5236]`` (same state cost for every
  state, since Q weighs only the pitch angle), whose expert is ``u = -K s + 0.267`` with the
  same gain K as the original expert.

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

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from frugalrl.config import Count, Discount, NonNegativeFloat, PositiveFloat, Samples, UnitInterval
from frugalrl.envs.lqg import BatchedLQG, affine_policy_q, optimal_policy
from frugalrl.envs.pitch import PITCH_SHIFTED_GOAL, pitch_control_system
from frugalrl.errors import ConfigError
from frugalrl.evaluation.plotting import band_figure
from frugalrl.evaluation.stats import CurveStats
from frugalrl.experiments.base import Experiment, Outcome, Unit, UnitContext, UnitResult, register
from frugalrl.experiments.irl_common import (
    curve_at,
    curves_table,
    find_crossover,
    fmt_samples,
    select_runs,
)
from frugalrl.features.base import LinearFeatures
from frugalrl.rl.policies import LinearGaussianPolicy
from frugalrl.rl.reinforce import ReinforceConfig, reinforce

__all__ = ["PitchConfig", "shifted_expert_q"]

POLICIES = ("linear", "offset")
REWARDS = ("r0", "r1")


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
    r1_gamma: Discount = 0.0
    """Training discount on r₁ (a Q-function as reward: γ = 0)."""
    r1_horizon: Count = 1
    """REINFORCE horizon on r₁ (γ = 0: one step)."""
    sample_budget: Samples = 100_000
    """Learning samples per run."""
    n_init_states: Count = 20
    """Fixed initial states U[-1, 1]³, drawn once per run (one trajectory each per update)."""
    policy_std: PositiveFloat = 0.2
    """Std of the Gaussian policy (elevator angle, rad)."""
    optimizer: Literal["sgd", "adam"] = "adam"
    """Update rule (Adam: r₀ and r₁ have gradients of very different scales, Q = 500)."""
    learning_rate: PositiveFloat = 0.05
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
        if not 0 < self.early_samples < self.sample_budget:
            raise ConfigError("early_samples must lie between 0 and sample_budget")


def shifted_expert_q(gamma_expert: float) -> tuple[Any, Any]:
    """``(Q_s̄^{π^E}, expert offset)``: the exact Q-function (3.63) of the expert of the shifted
    pitch problem (cost-equivalent goal of :data:`PITCH_SHIFTED_GOAL`) and that expert's offset
    ``k`` in ``u = -K s + k``."""
    shifted = pitch_control_system(goal=PITCH_SHIFTED_GOAL, equivalent_goal=True)
    Ks, ks = optimal_policy(shifted, gamma_expert)
    return affine_policy_q(shifted, Ks, gamma_expert, ks), ks


@dataclass(frozen=True, eq=False)
class _QReward:
    q: Any

    def __call__(self, obs: Any, act: Any, next_obs: Any) -> Any:
        return self.q(obs, act)


def _units(config: PitchConfig, seeds: Sequence[int]) -> list[Unit]:
    return [
        Unit(key=f"policy={p}/reward={r}/seed={s}", seed=s, params={"policy": p, "reward": r})
        for p in config.policies
        for r in REWARDS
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
    if kind == "r1":
        q, _ = shifted_expert_q(config.gamma_expert)
        reward_fn: Any = _QReward(q)
        gamma, horizon = config.r1_gamma, config.r1_horizon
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
        "expert_return": expert_return,
        "samples": res.curve.samples.astype(np.float64),
        "eval_return": np.asarray(res.curve.eval_return, dtype=np.float64),
        "final_params": np.asarray(res.curve.params[-1], dtype=np.float64),
    }


def _aggregate(config: PitchConfig, results: Mapping[str, UnitResult]) -> Outcome:
    K, _ = optimal_policy(pitch_control_system(), config.gamma_expert)
    _, k_shift = shifted_expert_q(config.gamma_expert)
    labels = {
        "r0": f"r₀ real reward (γ = {config.r0_gamma:g}, H = {config.r0_horizon})",
        "r1": f"r₁ = Q_s̄^π^E (γ = {config.r1_gamma:g}, H = {config.r1_horizon})",
    }
    panels = []
    lines: list[dict[str, float]] = []
    stats: dict[str, Any] = {}
    tables: dict[str, Any] = {}
    for pol in config.policies:
        runs = {k: select_runs(results, policy=pol, reward=k) for k in REWARDS}
        single = min(len(v) for v in runs.values()) < 2
        end = min(float(np.asarray(r["samples"])[-1]) for v in runs.values() for r in v)
        grid = np.unique(
            np.concatenate([np.asarray(r["samples"]) for v in runs.values() for r in v])
        )
        grid = grid[grid <= end]
        curves = {
            labels[k]: CurveStats.from_runs(
                [np.asarray(r["samples"]) for r in runs[k]],
                [np.asarray(r["eval_return"]) for r in runs[k]],
                grid=grid,
                allow_single=single,
            )
            for k in REWARDS
        }
        costs = {
            labels[k]: CurveStats.from_runs(
                [np.asarray(r["samples"]) for r in runs[k]],
                [-np.asarray(r["eval_return"]) for r in runs[k]],
                grid=grid,
                allow_single=single,
            )
            for k in REWARDS
        }
        cross = find_crossover(
            grid, curves[labels["r1"]].mean, curves[labels["r0"]].mean, atol=1e-9
        )
        s: dict[str, Any] = {
            "crossover": {
                "kind": cross.kind,
                "samples": cross.x,
                "text": cross.describe("r₁", "r₀"),
            }
        }
        for k in REWARDS:
            params = np.stack([np.asarray(r["final_params"]) for r in runs[k]])
            s[k] = {
                "return_at_early_samples": curve_at(curves[labels[k]], config.early_samples),
                "return_at_thesis_crossover": curve_at(
                    curves[labels[k]], min(config.thesis_crossover, end)
                ),
                "final_return": curve_at(curves[labels[k]], end),
                "final_params_mean": params.mean(axis=0).tolist(),
            }
        stats[pol] = s
        panels.append(
            (
                f"learner a = η{'[s; 1]' if pol == 'offset' else 's'}",
                costs,
                "samples",
                f"cost -Σ r₀ over {config.eval_horizon} steps (lower is better)",
            )
        )
        s["expert_return"] = float(
            np.mean([float(r["expert_return"]) for v in runs.values() for r in v])
        )
        lines.append({f"expert π^E ({-s['expert_return']:.0f})": -s["expert_return"]})
        tables[f"return_curves_{pol}"] = curves_table(curves, label="reward")
    fig = band_figure(
        panels, hlines=lines, suptitle="Pitch control: REINFORCE on r₀ vs r₁ (Fig 3.5)"
    )
    for ax in fig.axes[: len(panels)]:
        ax.set_xscale("symlog", linthresh=max(100.0, config.sample_budget / 500))
        ax.set_xlim(left=0.0)
        ax.set_yscale("log")

    main = stats[config.policies[0]]
    early_better = (
        main["r1"]["return_at_early_samples"][0] > main["r0"]["return_at_early_samples"][0]
    )
    reproduced = bool(early_better and main["crossover"]["kind"] == "crossover")

    def ret(s: dict[str, Any], k: str, what: str) -> str:
        m, lo, hi = s[k][what]
        return f"{m:.0f}" + (f" ({lo:.0f} to {hi:.0f})" if np.isfinite(lo) else "")

    parts = []
    for pol, s in stats.items():
        parts.append(
            f"{pol} learner: cumulative r₀ at {fmt_samples(config.early_samples)} samples r₁ "
            f"{ret(s, 'r1', 'return_at_early_samples')} vs r₀ "
            f"{ret(s, 'r0', 'return_at_early_samples')}, at the end r₁ "
            f"{ret(s, 'r1', 'final_return')} vs r₀ {ret(s, 'r0', 'final_return')} (expert "
            f"{s['expert_return']:.0f}); "
            f"{s['crossover']['text']}"
        )
    measured = (
        "; ".join(parts)
        + f" (thesis: r₁ better below ≈ {fmt_samples(config.thesis_crossover)} samples). "
        f"Expert gain -K = {np.round(-K[0], 3).tolist()}, shifted expert offset "
        f"{float(k_shift[0]):.3f}."
    )
    key_numbers: dict[str, Any] = {}
    for pol, s in stats.items():
        key_numbers[f"{pol}: crossover (samples)"] = (
            fmt_samples(s["crossover"]["samples"])
            if s["crossover"]["kind"] == "crossover"
            else s["crossover"]["kind"]
        )
    key_numbers["thesis crossover"] = fmt_samples(config.thesis_crossover)
    return Outcome(
        results={
            "expert_gain": (-K).tolist(),
            "shifted_expert_offset": k_shift.tolist(),
            "policies": stats,
        },
        measured=measured,
        figures={"pitch_returns": fig},
        tables=tables,
        key_numbers=key_numbers,
        reproduced=reproduced,
        notes=(
            "The verdict uses the first learner class of `policies`. The shifted goal is the "
            "cost-equivalent equilibrium [0, 0, 0.5236] of the printed [0.7854, 0, 0.5236]. "
            "The crossover is where the mean r₀-trained curve overtakes the r₁-trained one for "
            "good (linear interpolation between evaluation points)."
        ),
    )


register(
    Experiment(
        name="irl-pitch",
        title="Pitch control: real reward r₀ vs biased reward r₁ under a sample budget",
        thesis_ref="Fig 3.5",
        claim="r₀ leads to higher cumulative rewards in the long run, but the biased r₁, the "
        "expert's Q-function of a shifted pitch problem, performs better when samples are "
        "limited (below ≈ 16 000).",
        config_cls=PitchConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=_aggregate,
        quick={"sample_budget": 10_000, "n_eval_states": 20},
        default_seeds=5,
        quick_seeds=2,
    )
)
