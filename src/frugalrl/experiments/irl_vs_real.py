"""``irl-vs-real``: REINFORCE on the IRL reward against the real reward, in the environment of
the IRL phase and in a perturbed one (thesis §3.4.3.1, Fig 3.2; SPEC §7).

Rewards: the IRL reward ``r_θ* = φᵀθ*`` with its discount γ*, solved (3.55) at x̄ = 0 from each
unit's seeded data in the *original* scalar LQG (Fig 3.1's setting: γ* = 0 and θ* = (0, 1), i.e.
``Q_0^{π^E}``, so H = 1 suffices), and the real reward ``-s² - a²`` with γ^E = 0.9 and a longer
horizon. Environments: the original scalar LQG (A = 1) and the perturbed one (A × 0.85), whose
optimal gain at γ^E is -0.474 instead of -0.588: there the IRL reward, learned in the original
environment, is biased. Each REINFORCE run starts at η = 0 from 20 fixed initial states; the
curves are the learned gain and the discounted return under the real reward of the environment
the learner is in (10 runs, 95 % bootstrap CI).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from frugalrl.config import Count, FiniteFloat, Samples
from frugalrl.envs.lqg import LQGSystem, optimal_gain
from frugalrl.envs.scalar import PERTURBED_A_SCALE, scalar_lqg_system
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
    ScalarReinforceFields,
    StateActionReward,
    behavioural_cloning_gain,
    ci_text,
    curve_at,
    curves_table,
    find_crossover,
    fmt_samples,
    run_scalar_reinforce,
    samples_to_reach,
    scalar_irl_problem,
    select_runs,
    solve_on_grid,
)
from frugalrl.experiments.verdicts import Verdict

__all__ = [
    "IRLvsRealConfig",
    "IRLvsRealStats",
    "irl_vs_real_verdict",
]

ENVS = ("same", "perturbed")
REWARDS = ("irl", "real")


@dataclass(frozen=True)
class IRLvsRealConfig(ScalarReinforceFields):
    """Settings of Fig 3.2 (see ScalarReinforceFields for the REINFORCE and IRL fields)."""

    sample_budget: Samples = 100_000
    """Learning samples per run."""
    real_horizon: Count = 20
    """REINFORCE horizon on the real reward (not stated; 0.9²⁰ ≈ 0.12, and the finite-horizon
    optimum is within 0.6 % of the expert's gain at σ = 0.3)."""
    a_scale: FiniteFloat = PERTURBED_A_SCALE
    """Factor on A of the perturbed environment (0.85)."""
    early_samples: Samples = 1_000
    """"Limited samples": the sample count at which the two rewards' returns are compared."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.real_horizon < 1:
            raise ConfigError(f"real_horizon must be >= 1, got {self.real_horizon}")
        self.check_update_budget(self.real_horizon, "real_horizon")
        if not 0 < self.early_samples < self.sample_budget:
            raise ConfigError("early_samples must lie between 0 and sample_budget")


def _system(config: IRLvsRealConfig, env: str) -> LQGSystem:
    return scalar_lqg_system(a_scale=config.a_scale if env == "perturbed" else 1.0)


def _units(config: IRLvsRealConfig, seeds: Sequence[int]) -> list[Unit]:
    return [
        Unit(key=f"env={e}/reward={r}/seed={s}", seed=s, params={"env": e, "reward": r})
        for e in ENVS
        for r in REWARDS
        for s in seeds
    ]


def _run_unit(config: IRLvsRealConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    env, kind = str(unit.params["env"]), str(unit.params["reward"])
    system = _system(config, env)
    out: dict[str, Any] = {"env": env, "reward": kind}
    if kind == "irl":
        # Solved in the original environment whatever the learner's environment is.
        problem = scalar_irl_problem(
            ctx.rng, variant=config.irl_variant, gamma_expert=config.gamma_expert
        )
        res = solve_on_grid(problem, n_gammas=config.irl_n_gammas, n_theta0=config.irl_n_theta0)
        out["bc_eta"] = behavioural_cloning_gain(problem)
        curve = run_scalar_reinforce(
            system,
            config,
            horizon=config.irl_horizon,
            gamma=res.gamma,
            seed=ctx.seed,
            eval_seed=unit.seed,
            reward_fn=StateActionReward(res.reward_function()),
            progress=ctx.progress,
        )
        out.update(
            {
                "gamma": res.gamma,
                "theta": res.theta,
                "irl_eta": res.eta,
                "irl_flagged": res.flagged,
                "irl_validation": "" if res.validation is None else res.validation.message,
            }
        )
    else:
        curve = run_scalar_reinforce(
            system,
            config,
            horizon=config.real_horizon,
            gamma=config.gamma_expert,
            seed=ctx.seed,
            eval_seed=unit.seed,
            progress=ctx.progress,
        )
        out["gamma"] = config.gamma_expert
    return {**out, **curve}


@dataclass(frozen=True)
class IRLvsRealStats:
    """What :func:`irl_vs_real_verdict` uses, from the same env (A = 1, the IRL env) and the
    perturbed env (A scaled)."""

    same_irl_recovers: bool
    """Same env: the IRL reward's mean final η lies within the tolerance of the optimum."""
    same_real_recovers: bool
    """Same env: the real reward's mean final η lies within the tolerance of the optimum."""
    same_irl_median_samples: float
    """Same env: median samples to the optimum's tolerance, IRL reward (``inf``: never)."""
    same_real_median_samples: float
    """Same env: the same for the real reward."""
    perturbed_real_recovers: bool
    """Perturbed env: the real reward's mean final η lies within the tolerance of its optimum."""
    perturbed_irl_recovers: bool
    """Perturbed env: the IRL reward's mean final η lies within the tolerance of its optimum."""
    perturbed_irl_early_return: float
    """Perturbed env: mean return at ``early_samples``, IRL reward."""
    perturbed_real_early_return: float
    """Perturbed env: mean return at ``early_samples``, real reward."""
    perturbed_crossover_kind: str
    """Perturbed env: crossover kind of the mean real-reward return curve against the IRL one
    (``"crossover"``: the real reward overtakes for good)."""


def irl_vs_real_verdict(stats: IRLvsRealStats) -> Verdict:
    """Whether Fig 3.2's claim (thesis §3.4.3.1) holds: in the IRL env both rewards recover the
    optimum and the IRL reward needs fewer samples; in a perturbed env the real reward still
    finds its optimum, the IRL reward is better early but the real reward overtakes it.

    Rule: reproduced iff (same env) both recover and the IRL median samples to tolerance is
    strictly below the real reward's, and (perturbed env) the real reward recovers, the IRL
    reward's early return is strictly higher, and the real reward's return curve crosses over
    for good. The IRL reward's bias in the perturbed env is reported (``irl_biased``) but does
    not enter the rule. There is no "no verdict" case.
    """
    # The sub-conditions keep the types of their inputs (they are printed as they are).
    both_recover = stats.same_irl_recovers and stats.same_real_recovers
    irl_fewer = stats.same_irl_median_samples < stats.same_real_median_samples
    real_correct = stats.perturbed_real_recovers
    irl_biased = not stats.perturbed_irl_recovers
    irl_early = stats.perturbed_irl_early_return > stats.perturbed_real_early_return
    overtakes = stats.perturbed_crossover_kind == "crossover"
    reproduced = bool(both_recover and irl_fewer and real_correct and irl_early and overtakes)
    return Verdict(
        reproduced=reproduced,
        reason=(
            f"same env: both recover {both_recover}, IRL fewer samples {irl_fewer}; perturbed "
            f"env: real recovers {real_correct}, IRL better early {irl_early}, real overtakes "
            f"{overtakes}"
        ),
        checks={
            "both_recover": both_recover,
            "irl_fewer_samples": irl_fewer,
            "real_correct": real_correct,
            "irl_biased": irl_biased,
            "irl_early": irl_early,
            "real_overtakes": overtakes,
        },
    )


@dataclass(frozen=True)
class IRLvsRealSummary:
    """What :func:`summarize` computes from the unit results: the statistics the verdict and the
    rendering use."""

    expert_eta: float
    """The expert's gain η^E (the IRL env's optimum under γ^E)."""
    labels: Mapping[str, str]
    """Reward key → the curve label in the figures and tables."""
    envs: Mapping[str, dict[str, Any]]
    """Env (``"same"``, ``"perturbed"``) → its statistics, as written to ``results.json``."""
    eta_curves: Mapping[str, dict[str, CurveStats]]
    """Env → curve label → the learned gain η over samples."""
    return_curves: Mapping[str, dict[str, CurveStats]]
    """Env → curve label → the discounted return under the real reward over samples."""
    run_rows: Sequence[tuple[Any, ...]]
    """One row per (env, reward, run): γ, final η, samples to tolerance."""

    @property
    def flagged_solves(self) -> int:
        """IRL solves (both envs) that the validation flagged as far from the expert."""
        return sum(int(self.envs[env]["irl"]["flagged_solves"]) for env in ENVS)

    def verdict_stats(self) -> IRLvsRealStats:
        """The numbers :func:`irl_vs_real_verdict` decides on."""
        same, pert = self.envs["same"], self.envs["perturbed"]
        return IRLvsRealStats(
            same_irl_recovers=same["irl"]["final_within_tolerance_of_optimum"],
            same_real_recovers=same["real"]["final_within_tolerance_of_optimum"],
            same_irl_median_samples=same["irl"]["median_samples_to_tolerance"],
            same_real_median_samples=same["real"]["median_samples_to_tolerance"],
            perturbed_real_recovers=pert["real"]["final_within_tolerance_of_optimum"],
            perturbed_irl_recovers=pert["irl"]["final_within_tolerance_of_optimum"],
            perturbed_irl_early_return=pert["irl"]["return_at_early_samples"][0],
            perturbed_real_early_return=pert["real"]["return_at_early_samples"][0],
            perturbed_crossover_kind=pert["return_crossover"]["kind"],
        )


def _reward_stats(
    config: IRLvsRealConfig,
    runs: Sequence[UnitResult],
    returns: CurveStats,
    opt: float,
    end: float,
) -> dict[str, Any]:
    """One reward's statistics in one env (final η, samples to tolerance, early/final return)."""
    finals = np.array([float(np.asarray(r["eta"])[-1]) for r in runs])
    reach = [samples_to_reach(r["samples"], r["eta"], opt, config.tolerance) for r in runs]
    return {
        "final_eta": finals.tolist(),
        "final_eta_mean": float(finals.mean()),
        "final_within_tolerance_of_optimum": bool(
            abs(finals.mean() - opt) <= config.tolerance * abs(opt)
        ),
        "samples_to_tolerance_of_optimum": reach,
        "median_samples_to_tolerance": float(np.median(reach)),
        "return_at_early_samples": curve_at(returns, config.early_samples),
        "final_return": curve_at(returns, end),
    }


def summarize(config: IRLvsRealConfig, results: Mapping[str, UnitResult]) -> IRLvsRealSummary:
    """Curves over seeds per (env, reward), samples to tolerance, the BC baseline, crossovers."""
    labels = {
        "irl": f"IRL reward, oracle Q_x̄^π^E (γ*, H = {config.irl_horizon})",
        "real": f"real reward (γ^E, H = {config.real_horizon})",
    }
    env_stats: dict[str, dict[str, Any]] = {}
    eta_curves: dict[str, dict[str, CurveStats]] = {}
    return_curves: dict[str, dict[str, CurveStats]] = {}
    rows_runs: list[tuple[Any, ...]] = []
    for env in ENVS:
        opt = -float(optimal_gain(_system(config, env), config.gamma_expert)[0, 0])
        runs = {k: select_runs(results, env=env, reward=k) for k in REWARDS}
        single = min(len(v) for v in runs.values()) < 2
        end = min(float(np.asarray(r["samples"])[-1]) for v in runs.values() for r in v)
        grid = np.unique(
            np.concatenate([np.asarray(r["samples"]) for v in runs.values() for r in v])
        )
        grid = grid[grid <= end]
        eta_c, ret_c = {}, {}
        stats: dict[str, Any] = {"optimal_eta": opt}
        for k in REWARDS:
            xs = [np.asarray(r["samples"]) for r in runs[k]]
            eta_c[labels[k]] = CurveStats.from_runs(
                xs, [np.asarray(r["eta"]) for r in runs[k]], grid=grid, allow_single=single
            )
            ret_c[labels[k]] = CurveStats.from_runs(
                xs, [np.asarray(r["eval_return"]) for r in runs[k]], grid=grid, allow_single=single
            )
            stats[k] = _reward_stats(config, runs[k], ret_c[labels[k]], opt, end)
            if k == "irl":
                bc = np.array([float(r["bc_eta"]) for r in runs[k] if "bc_eta" in r])
                stats["bc"] = {
                    "eta": bc.tolist(),
                    "within_tolerance": int(
                        np.sum(np.abs(bc - opt) <= config.tolerance * abs(opt))
                    ),
                    "n_runs": int(bc.size),
                }
                stats[k]["gamma_star"] = [float(r["gamma"]) for r in runs[k]]
                stats[k]["theta_star"] = [np.asarray(r["theta"]).tolist() for r in runs[k]]
                stats[k]["flagged_solves"] = int(sum(bool(r.get("irl_flagged")) for r in runs[k]))
            reach = stats[k]["samples_to_tolerance_of_optimum"]
            for s, (r, rt) in enumerate(zip(runs[k], reach, strict=True)):
                rows_runs.append((env, k, s, float(r["gamma"]), float(r["eta"][-1]), rt))
        cross = find_crossover(
            grid, ret_c[labels["irl"]].mean, ret_c[labels["real"]].mean, atol=1e-9
        )
        stats["return_crossover"] = {
            "kind": cross.kind,
            "samples": cross.x,
            "text": cross.describe("the IRL reward", "the real reward"),
        }
        env_stats[env] = stats
        eta_curves[env], return_curves[env] = eta_c, ret_c
    return IRLvsRealSummary(
        expert_eta=-float(optimal_gain(scalar_lqg_system(), config.gamma_expert)[0, 0]),
        labels=labels,
        envs=env_stats,
        eta_curves=eta_curves,
        return_curves=return_curves,
        run_rows=rows_runs,
    )


def decide(config: IRLvsRealConfig, summary: IRLvsRealSummary) -> Verdict:
    """:func:`irl_vs_real_verdict` on the summary's numbers."""
    return irl_vs_real_verdict(summary.verdict_stats())


_MEASURED = (
    "The IRL arm here is the thesis's ORACLE formulation (its Q feature Q_x̄^{{π^E}} is "
    "computed from the true expert; irl-baselines has the demonstrations-only arm). "
    "IRL solve: γ* = {gamma_median} in all runs (range {gamma_min}–{gamma_max}); validation "
    "(Riccati policy of the learned reward vs the expert): {n_flagged} of {n_solves} solves "
    "FLAGGED as far from the expert. "
    "Same env (optimum {same_opt}): final η IRL {same_irl}, real {same_real} — both within "
    "{tol}: {both_recover}; samples to ±{tol} (median) IRL {same_irl_samples} vs real "
    "{same_real_samples}. "
    "Perturbed env (optimum {pert_opt}): final η real {pert_real} (within {tol}: "
    "{real_correct}), IRL {pert_irl} (biased: {irl_biased}); return at {early} samples IRL "
    "{pert_irl_early} vs real {pert_real_early}; {pert_crossover}. "
    "Same env: {same_crossover}. "
    "Baseline: behavioural cloning (least squares on the same demonstrations, 0 environment "
    "samples) gives η {bc_eta}, within ±{tol} of the same env's optimum in {bc_same}/{bc_runs} "
    "runs and of the perturbed env's in {bc_pert}/{bc_pert_runs}."
)
"""The measured prose; :func:`render` fills it."""

_NOTES = (
    "Curves of both rewards are interpolated on the union of their evaluation points. "
    "Samples to tolerance: the first evaluation point from which the gain stays within "
    "{tol}·|η*| of the environment's optimum η* to the end of the budget."
)


def _early_text(env: Mapping[str, Any], k: str) -> str:
    m, lo, hi = env[k]["return_at_early_samples"]
    n = len(env[k]["final_eta"])
    return f"{m:.3f}" + (f" ({seed_ci_label(n)} {lo:.3f} to {hi:.3f})" if np.isfinite(lo) else "")


def _figures_and_tables(
    config: IRLvsRealConfig, summary: IRLvsRealSummary
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Fig 3.2's two figures (learned gain, return) and the curve and run tables."""
    eta_panels, ret_panels, eta_lines = [], [], []
    tables: dict[str, Any] = {}
    for env in ENVS:
        opt = summary.envs[env]["optimal_eta"]
        eta_c, ret_c = summary.eta_curves[env], summary.return_curves[env]
        title = (
            "same env as IRL (A = 1)" if env == "same" else f"perturbed env (A × {config.a_scale})"
        )
        eta_panels.append((f"Learned parameter, {title}", eta_c, "samples", "η"))
        ret_panels.append((f"Discounted return, {title}", ret_c, "samples", "return"))
        lines = {f"optimum of this env ({opt:.3f})": opt}
        if env == "perturbed":
            lines[f"expert of the IRL env ({summary.expert_eta:.3f})"] = summary.expert_eta
        eta_lines.append(lines)
        tables[f"eta_curves_{env}"] = curves_table(eta_c, label="reward")
        tables[f"return_curves_{env}"] = curves_table(ret_c, label="reward")
    fig_eta = band_figure(eta_panels, hlines=eta_lines, suptitle="Fig 3.2 (top): learned gain")
    fig_ret = band_figure(ret_panels, suptitle="Fig 3.2 (bottom): return under the real reward")
    for fig in (fig_eta, fig_ret):
        for ax in fig.axes[:2]:
            ax.set_xscale("symlog", linthresh=max(100.0, config.sample_budget / 500))
            ax.set_xlim(left=0.0)
    tables["runs"] = (
        ("env", "reward", "run", "gamma", "final_eta", "samples_to_tolerance_of_env_optimum"),
        list(summary.run_rows),
    )
    return {"parameter": fig_eta, "return": fig_ret}, tables


def _key_numbers(summary: IRLvsRealSummary, checks: Mapping[str, bool]) -> dict[str, Any]:
    """The headline figures of the summary and the report."""
    same, pert = summary.envs["same"], summary.envs["perturbed"]
    return {
        "same env: both recover the optimum": checks["both_recover"],
        "same env: IRL needs fewer samples": checks["irl_fewer_samples"],
        "perturbed: real recovers its optimum": checks["real_correct"],
        "IRL solves flagged by validation": summary.flagged_solves,
        "same env: BC (0 samples) within tolerance": (
            f"{same['bc']['within_tolerance']}/{same['bc']['n_runs']}"
        ),
        "perturbed: BC (0 samples) within tolerance": (
            f"{pert['bc']['within_tolerance']}/{pert['bc']['n_runs']}"
        ),
        "perturbed: IRL better at early samples": checks["irl_early"],
        "perturbed: real overtakes at": fmt_samples(pert["return_crossover"]["samples"])
        if checks["real_overtakes"]
        else pert["return_crossover"]["kind"],
    }


def _measured(config: IRLvsRealConfig, summary: IRLvsRealSummary, verdict: Verdict) -> str:
    """:data:`_MEASURED` filled with the summary's numbers and the verdict's checks."""
    same, pert = summary.envs["same"], summary.envs["perturbed"]
    checks = verdict.checks
    g_stars = same["irl"]["gamma_star"] + pert["irl"]["gamma_star"]
    tol = f"{config.tolerance:.0%}"
    return _MEASURED.format(
        gamma_median=f"{np.median(g_stars):.2f}",
        gamma_min=f"{min(g_stars):.2f}",
        gamma_max=f"{max(g_stars):.2f}",
        n_flagged=summary.flagged_solves,
        n_solves=len(g_stars),
        same_opt=f"{same['optimal_eta']:.3f}",
        same_irl=ci_text(same["irl"]["final_eta"], digits=3),
        same_real=ci_text(same["real"]["final_eta"], digits=3),
        tol=tol,
        both_recover=checks["both_recover"],
        same_irl_samples=fmt_samples(same["irl"]["median_samples_to_tolerance"]),
        same_real_samples=fmt_samples(same["real"]["median_samples_to_tolerance"]),
        pert_opt=f"{pert['optimal_eta']:.3f}",
        pert_real=ci_text(pert["real"]["final_eta"], digits=3),
        real_correct=checks["real_correct"],
        pert_irl=ci_text(pert["irl"]["final_eta"], digits=3),
        irl_biased=checks["irl_biased"],
        early=fmt_samples(config.early_samples),
        pert_irl_early=_early_text(pert, "irl"),
        pert_real_early=_early_text(pert, "real"),
        pert_crossover=pert["return_crossover"]["text"],
        same_crossover=same["return_crossover"]["text"],
        bc_eta=ci_text(same["bc"]["eta"], digits=3) if same["bc"]["n_runs"] else "n/a",
        bc_same=same["bc"]["within_tolerance"],
        bc_runs=same["bc"]["n_runs"],
        bc_pert=pert["bc"]["within_tolerance"],
        bc_pert_runs=pert["bc"]["n_runs"],
    )


def render(config: IRLvsRealConfig, summary: IRLvsRealSummary, verdict: Verdict) -> Outcome:
    """Fig 3.2's two figures, the curve and run tables, key numbers and the measured prose."""
    figures, tables = _figures_and_tables(config, summary)
    return Outcome(
        results={"expert_eta": summary.expert_eta, "envs": dict(summary.envs)},
        measured=_measured(config, summary, verdict),
        figures=figures,
        tables=tables,
        key_numbers=_key_numbers(summary, verdict.checks),
        reproduced=verdict.reproduced,
        notes=_NOTES.format(tol=f"{config.tolerance:g}"),
    )


register(
    Experiment(
        name="irl-vs-real",
        title="REINFORCE on the IRL reward vs the real reward, same and perturbed env",
        thesis_ref="Fig 3.2",
        claim="In the environment of the IRL phase both rewards recover the optimal parameter but "
        "the IRL reward Q_0^{π^E} needs fewer samples; in the perturbed environment (A × 0.85) the "
        "real reward recovers the correct parameter while the biased IRL reward performs better "
        "when samples are limited, the bias showing as samples grow.",
        config_cls=IRLvsRealConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={"sample_budget": 20_000, "eval_horizon": 30, "n_eval_states": 20},
        default_seeds=10,
        quick_seeds=2,
    )
)
