"""``irl-landscape``: the potential ``F(θ, γ)`` of sample-aware IRL over (γ, θ₀) for shifted goals
(thesis §3.4.3.1, Fig 3.1; SPEC §7).

Setting (thesis defaults, config fields): scalar LQG ``A = B = Q = R = 1``, expert optimal at
``γ^E = 0.9`` (``π^E(s) ≈ -0.588 s``, 3.58), ``φ = [-s² - a², Q_x̄^{π^E}]`` with
``θ = (θ₀, 1 - θ₀)`` (θ₀ the weight of ``-s² - a²``), ``D_LSTD`` 40 initial states ``U[-1, 1]`` ×
``H = 5`` expert steps with action noise ``N(0, 0.05)``, ``D_IRL`` 200 states ``U[-1, 1]``,
``N = 200``, ``c = 0.01``, ``M = ∞``; ``F`` on 100 γ ∈ [0, 0.99] × 101 θ₀ ∈ [0, 1] for each goal
x̄ ∈ {0, 0.1, 0.2, 0.3, 0.4}.

Units are *data seed × interpretation variant* (:data:`~frugalrl.experiments.irl_common.
LANDSCAPE_VARIANTS`; ``docs/irl.md`` explains and measures each): every goal of a unit uses the
same data, drawn with ``numpy.random.default_rng(seed)`` (the goal only changes the feature
``Q_x̄^{π^E}``), so variants are compared on identical data and data seed ``s`` is the seed of
the tables in ``docs/irl.md``. The thesis claims: at x̄ = 0 the argmin is ``γ* = 0`` with
``r_θ* = Q^{π^E}`` (θ₀* = 0); as x̄ grows the argmin moves towards the expert's
``(γ^E, r^E)`` (θ₀* = 1), which it selects at x̄ = 0.4.

Beside the landscape, every unit reports the baseline a user tries first, behavioural cloning
(:func:`~frugalrl.experiments.irl_common.behavioural_cloning_gain`: least squares of a linear
policy on the same D_LSTD demonstrations, 0 environment samples), and, per goal, the closed-form
validation of the grid argmin (:meth:`~frugalrl.irl.IRLProblem.validate`: the Riccati-optimal
gain of the learned ``(θ*, γ*)``). Both gains are compared with the expert's (-0.588 at γ^E = 0.9)
as a relative error, with the fraction of seeds within ``±tolerance``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from frugalrl.config import (
    Count,
    Discount,
    FiniteFloat,
    GridSize,
    NonNegativeFloat,
    PositiveFloat,
    PositiveOrInf,
    Rows,
    UnitFraction,
    UnitInterval,
    check_memory,
)
from frugalrl.envs.lqg import optimal_gain
from frugalrl.envs.scalar import scalar_lqg_system
from frugalrl.errors import ConfigError
from frugalrl.evaluation.plotting import heatmap_figure, new_figure
from frugalrl.evaluation.stats import seed_ci_label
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
    LANDSCAPE_VARIANTS,
    VARIANT_LABELS,
    behavioural_cloning_gain,
    check_variants,
    interval,
)
from frugalrl.experiments.verdicts import Verdict
from frugalrl.irl import potential_grid, scalar_lqg_irl_problem

__all__ = [
    "LandscapeConfig",
    "LandscapeStats",
    "claim_hits",
    "landscape_verdict",
]


@dataclass(frozen=True)
class LandscapeConfig:
    """Settings of Fig 3.1 (defaults: the thesis's)."""

    goals: tuple[FiniteFloat, ...] = (0.0, 0.1, 0.2, 0.3, 0.4)
    """Shifted goals x̄ of the feature ``Q_x̄^{π^E}``, one heat map each."""
    variants: tuple[str, ...] = ("literal", "exact_repr", "exact_repr_mean")
    """Interpretations of the setting (keys of ``LANDSCAPE_VARIANTS``): ``literal`` = the text as
    printed; ``exact_repr`` = ψ with linear and constant terms and a learner with an offset (ψ
    represents ``Q_x̄^{π^E}`` exactly), W₂²; ``exact_repr_mean`` = the same with a mean over
    D_IRL (the per-state slack). Others: mean, per_state, w2_squared, noise_variance, psi_affine,
    q_feature_expert."""
    n_gammas: GridSize = 100
    """Grid discounts, evenly spaced in ``[0, gamma_max]``."""
    gamma_max: Discount = 0.99
    """Largest grid discount (γ ∈ [0, 1) in the thesis)."""
    n_theta0: GridSize = 101
    """Grid values of θ₀, evenly spaced in [0, 1]."""
    N: Rows = 200
    """IRL sample count in ε₂(N, γ) ("200 states ... making N = 200")."""
    M: PositiveOrInf = math.inf
    """Forward-learning budget in ε₁(M, γ); ``inf`` makes ε₁ = 0 (the thesis's M = ∞)."""
    c: PositiveFloat = 0.01
    """Constant of ε (3.52), used for c₁ and c₂ (only c₁ = 0.01 is given)."""
    n_lstd_starts: Count = 40
    """Initial states of D_LSTD, uniform on [-1, 1]."""
    lstd_horizon: Count = 5
    """Expert steps per D_LSTD initial state (H = 5)."""
    expert_noise: NonNegativeFloat = 0.05
    """The 0.05 of the expert's action noise N(0, 0.05) (a std unless the variant says not)."""
    n_irl: Rows = 200
    """States of D_IRL, uniform on [-1, 1]."""
    gamma_expert: Discount = 0.9
    """Discount γ^E the expert is optimal for (3.58)."""
    claim_goal: FiniteFloat = 0.4
    """Goal at which the thesis claims the argmin is ``(γ^E, r^E)``."""
    claim_gamma_tol: UnitFraction = 0.05
    """A hit at x̄ = 0 needs γ* ≤ this; at ``claim_goal`` ``|γ* - γ^E|`` ≤ this."""
    claim_theta_tol: UnitFraction = 0.05
    """A hit at x̄ = 0 needs θ₀* ≤ this (r = Q^{π^E}); at ``claim_goal`` θ₀* ≥ 1 - this."""
    verdict_variant: str = "literal"
    """Variant whose hit rates decide ``reproduced`` (the others are reported beside it)."""
    verdict_share: UnitInterval = 0.5
    """``reproduced`` needs both claims in at least this share of the data seeds."""
    tolerance: UnitFraction = 0.05
    """Relative band of the gain comparison: behavioural cloning's gain and the optimal gain of
    the IRL argmin count as recovering the expert within ``±tolerance`` of its gain."""

    def __post_init__(self) -> None:
        check_variants(self.variants)
        if self.verdict_variant not in self.variants:
            raise ConfigError(
                f"verdict_variant {self.verdict_variant!r} must be one of variants "
                f"{list(self.variants)}"
            )
        if not self.goals or 0.0 not in self.goals:
            raise ConfigError("goals must include 0.0 (the expert's own goal, the first claim)")
        if self.claim_goal not in self.goals:
            raise ConfigError(f"claim_goal {self.claim_goal} must be one of goals {self.goals}")
        if self.n_gammas < 2 or self.n_theta0 < 2:
            raise ConfigError("n_gammas and n_theta0 must be >= 2")
        if not 0.0 < self.verdict_share <= 1.0:
            raise ConfigError(f"verdict_share must lie in (0, 1], got {self.verdict_share}")
        # D_LSTD with its features and LSTDQ, the grid of F, D_IRL (a hard bound on memory)
        check_memory(
            {
                "n_lstd_starts × lstd_horizon": 512.0 * self.n_lstd_starts * self.lstd_horizon,
                "n_gammas × n_theta0": 64.0 * self.n_gammas * self.n_theta0,
                "n_irl": 256.0 * self.n_irl,
            }
        )


def _grid_axes(config: LandscapeConfig) -> tuple[np.ndarray[Any, Any], np.ndarray[Any, Any]]:
    return (
        np.linspace(0.0, config.gamma_max, config.n_gammas),
        np.linspace(0.0, 1.0, config.n_theta0),
    )


def _units(config: LandscapeConfig, seeds: Sequence[int]) -> list[Unit]:
    first = min(seeds)
    return [
        Unit(
            key=f"variant={v}/seed={s}",
            seed=s,
            params={"variant": v, "store_grid": s == first},
        )
        for v in config.variants
        for s in seeds
    ]


def _run_unit(config: LandscapeConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    del ctx  # the data seed is the run seed itself (see the module docstring)
    variant = str(unit.params["variant"])
    gammas, theta0 = _grid_axes(config)
    argmin = np.zeros((len(config.goals), 4))  # γ*, θ₀*, F*, η*₀
    ref = np.zeros((len(config.goals), 2))  # F(γ^E, θ₀ = 1), F(0, θ₀ = 0)
    grids = []
    irl_gain = np.full(len(config.goals), np.nan)  # Riccati gain of the argmin's (θ*, γ*)
    bc_gain = math.nan
    i_e = int(np.argmin(np.abs(gammas - config.gamma_expert)))
    for k, goal in enumerate(config.goals):
        problem = scalar_lqg_irl_problem(
            goal,
            rng=np.random.default_rng(unit.seed),
            n_lstd_starts=config.n_lstd_starts,
            horizon=config.lstd_horizon,
            expert_noise=config.expert_noise,
            n_irl=config.n_irl,
            N=config.N,
            M=config.M,
            c1=config.c,
            c2=config.c,
            gamma_expert=config.gamma_expert,
            gamma_max=config.gamma_max,
            **LANDSCAPE_VARIANTS[variant],
        )
        if k == 0:  # the demonstrations do not depend on the goal
            bc_gain = behavioural_cloning_gain(problem)
        grid = potential_grid(problem, gammas, theta0)
        i, j = grid.argmin()
        argmin[k] = gammas[i], theta0[j], grid.values[i, j], grid.etas[i, j, 0]
        val = problem.validate(grid.thetas[j], float(gammas[i]), float(grid.values[i, j]))
        if val.policy_gain is not None:
            irl_gain[k] = val.policy_gain[0][0]
        ref[k] = grid.values[i_e, -1], grid.values[0, 0]
        grids.append(grid.values.astype(np.float32))
    out: UnitResult = {
        "variant": variant,
        "argmin": argmin,
        "reference_values": ref,
        "bc_gain": bc_gain,
        "irl_gain": irl_gain,
    }
    if unit.params.get("store_grid"):
        out["grids"] = np.stack(grids)
    return out


def claim_hits(config: LandscapeConfig, argmin: np.ndarray[Any, Any]) -> tuple[Any, Any]:
    """Per data seed, whether the x̄ = 0 claim (γ* ≈ 0, θ₀* ≈ 0) and the ``claim_goal`` claim
    (γ* ≈ γ^E, θ₀* ≈ 1) hold, from ``argmin`` (seeds, goals, ≥ 2) of ``(γ*, θ₀*)``."""
    k0 = config.goals.index(0.0)
    kc = config.goals.index(config.claim_goal)
    eps = 1e-9
    zero = (argmin[:, k0, 0] <= config.claim_gamma_tol + eps) & (
        argmin[:, k0, 1] <= config.claim_theta_tol + eps
    )
    real = (np.abs(argmin[:, kc, 0] - config.gamma_expert) <= config.claim_gamma_tol + eps) & (
        argmin[:, kc, 1] >= 1.0 - config.claim_theta_tol - eps
    )
    return zero, real


def _drift_figure(config: LandscapeConfig, per_variant: Mapping[str, np.ndarray[Any, Any]]) -> Any:
    fig, axes = new_figure(2, width=5.0, height=3.6)
    goals = np.asarray(config.goals)
    for v, arr in per_variant.items():
        for p, (ax, what) in enumerate(zip(axes, ("γ*", "θ₀*"), strict=True)):
            med = np.median(arr[:, :, p], axis=0)
            lo, hi = np.percentile(arr[:, :, p], [25, 75], axis=0)
            (line,) = ax.plot(goals, med, marker="o", label=f"{VARIANT_LABELS[v]} (n={len(arr)})")
            if len(arr) > 1:
                ax.fill_between(goals, lo, hi, color=line.get_color(), alpha=0.15, lw=0)
            ax.set_xlabel("goal x̄")
            ax.set_ylabel(f"argmin {what} (median, IQR)")
    axes[0].axhline(config.gamma_expert, color="k", ls="--", lw=1, label="γ^E")
    axes[1].axhline(1.0, color="k", ls=":", lw=1, label="θ₀ = 1: r^E")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    axes[0].set_title("Fig 3.1 argmin: discount", fontsize=10)
    axes[1].set_title("Fig 3.1 argmin: weight of -s² - a²", fontsize=10)
    fig.tight_layout()
    return fig


def _heatmaps(
    config: LandscapeConfig, variant: str, grids: np.ndarray[Any, Any], argmins: Any, seed0: int
) -> Any:
    gammas, theta0 = _grid_axes(config)
    panels = []
    for k, goal in enumerate(config.goals):
        z = np.asarray(grids[k], dtype=np.float64)
        with np.errstate(divide="ignore", invalid="ignore"):
            logz = np.where(np.isfinite(z) & (z > 0), np.log10(np.maximum(z, 1e-300)), np.nan)
        panels.append((f"x̄ = {goal:g}", logz))
    marks = [(float(argmins[0][k, 1]), float(argmins[0][k, 0])) for k in range(len(config.goals))]
    fig = heatmap_figure(
        panels,
        x=theta0,
        y=gammas,
        xlabel="θ₀ (weight of -s² - a²)",
        ylabel="γ",
        marks=marks,
        colorbar_label="log₁₀ F",
    )
    # Every seed's argmin as a dot: how stable the landscape's minimum is across data draws.
    all_pts = np.stack(argmins)  # (seeds, goals, 4)
    for k in range(len(config.goals)):
        ax = fig.axes[k]
        ax.scatter(
            all_pts[:, k, 1], all_pts[:, k, 0], s=9, c="white", edgecolors="k", lw=0.4, zorder=3
        )
    fig.suptitle(
        f"F(θ, γ), {VARIANT_LABELS[variant]}; data seed {seed0} (★ its argmin, dots: argmins "
        f"of all {len(argmins)} seeds; grey: F = +∞)",
        fontsize=9,
    )
    fig.tight_layout()
    return fig


def _gain_stats(errors: np.ndarray[Any, Any], tol: float) -> dict[str, Any]:
    """Mean relative gain error over seeds, its CI (:func:`interval`) and the share of seeds
    within ``tol`` (a missing gain, NaN, counts as not within)."""
    m, lo, hi = interval(errors)
    within = int(np.sum(np.isfinite(errors) & (errors <= tol)))
    return {
        "mean": m,
        "ci": [lo, hi],
        "within": within,
        "n": int(errors.size),
        "share_within": within / max(int(errors.size), 1),
    }


def _gain_text(s: dict[str, Any], tol: float) -> str:
    m, (lo, hi) = s["mean"], s["ci"]
    ci = f" ({seed_ci_label(s['n'])} {lo:.1%} to {hi:.1%})" if math.isfinite(lo) else ""
    return f"{m:.1%}{ci}, within ±{tol:.0%} in {s['within']}/{s['n']}"


@dataclass(frozen=True)
class LandscapeStats:
    """What :func:`landscape_verdict` uses: hit rates of the ``verdict_variant`` over the data
    seeds (a hit per seed is :func:`claim_hits`)."""

    share_goal0: float
    """Share of seeds whose argmin at x̄ = 0 is (γ* ≈ 0, θ₀* ≈ 0), i.e. ``r = Q^{π^E}``."""
    share_claim_goal: float
    """Share of seeds whose argmin at ``claim_goal`` is (γ* ≈ γ^E, θ₀* ≈ 1), i.e. the expert's
    ``(γ^E, r^E)``."""


def landscape_verdict(stats: LandscapeStats, config: LandscapeConfig) -> Verdict:
    """Whether Fig 3.1's claim (thesis §3.4.3.1) holds: the min-max (3.55) picks γ* = 0 and
    ``r = Q^{π^E}`` at x̄ = 0 and the expert's ``(γ^E, r^E)`` at x̄ = ``claim_goal``.

    Rule: reproduced iff both claims hold in at least ``verdict_share`` of the data seeds
    (``share_goal0 >= verdict_share`` and ``share_claim_goal >= verdict_share``); otherwise not
    reproduced (there is no "no verdict" case).
    """
    zero_ok = stats.share_goal0 >= config.verdict_share
    goal_ok = stats.share_claim_goal >= config.verdict_share
    return Verdict(
        reproduced=zero_ok and goal_ok,
        reason=f"x̄ = 0 claim in {stats.share_goal0:.0%} of the seeds, x̄ = "
        f"{config.claim_goal:g} claim in {stats.share_claim_goal:.0%} (need "
        f"{config.verdict_share:.0%})",
        checks={"goal0_claim": zero_ok, "claim_goal_claim": goal_ok},
    )


@dataclass(frozen=True)
class LandscapeSummary:
    """What :func:`summarize` computes from the unit results: the statistics the verdict and the
    rendering use."""

    expert_gain: float
    """The expert's gain η^E (the optimal gain at γ^E)."""
    variants: Mapping[str, dict[str, Any]]
    """Variant → its statistics (argmins, hit counts and shares, gain errors), as written to
    ``results.json``."""
    argmins: Mapping[str, np.ndarray[Any, Any]]
    """Variant → the argmins ``(γ*, θ₀*, F*, η*₀)`` of its seeds, shape (seeds, goals, 4), the
    seeds in increasing order."""
    grids: Mapping[str, np.ndarray[Any, Any]]
    """Variant → the landscapes F of its first seed, one per goal (variants whose first seed
    stored them)."""
    argmin_rows: Sequence[tuple[Any, ...]]
    """One row per (variant, seed, goal): the argmin and F at the two reference points."""
    summary_rows: Sequence[tuple[Any, ...]]
    """One row per (variant, goal): median and mean argmin over the seeds."""
    gain_rows: Sequence[tuple[Any, ...]]
    """One row per (variant, method, goal): mean gain and relative gain error vs the expert."""

    def verdict_stats(self, config: LandscapeConfig) -> LandscapeStats:
        """The hit rates of ``config.verdict_variant`` that :func:`landscape_verdict` decides on."""
        main = self.variants[config.verdict_variant]
        return LandscapeStats(
            share_goal0=main["share_goal0"], share_claim_goal=main["share_claim_goal"]
        )


def _argmin_rows(
    config: LandscapeConfig, v: str, items: Sequence[tuple[int, UnitResult]]
) -> list[tuple[Any, ...]]:
    """One row per (seed, goal) of variant ``v``: the argmin and the two reference values."""
    rows = []
    for s, r in items:
        a = np.asarray(r["argmin"])
        ref = np.asarray(r["reference_values"])
        for k, goal in enumerate(config.goals):
            rows.append((v, s, goal, a[k, 0], a[k, 1], a[k, 2], a[k, 3], ref[k, 0], ref[k, 1]))
    return rows


def _gain_part(
    config: LandscapeConfig, v: str, items: Sequence[tuple[int, UnitResult]], eta_e: float
) -> tuple[dict[str, Any], dict[str, Any], list[tuple[Any, ...]]]:
    """Variant ``v``'s gains: BC's and the IRL argmins' (statistics for ``results.json``), and
    the rows of the ``gain_errors`` table."""
    bc = np.array([float(r.get("bc_gain", math.nan)) for _, r in items])
    irl = np.stack(
        [np.asarray(r.get("irl_gain", np.full(len(config.goals), np.nan))) for _, r in items]
    )
    bc_err = np.abs(bc - eta_e) / abs(eta_e)
    irl_err = np.abs(irl - eta_e) / abs(eta_e)  # (S, goals); NaN: no optimal policy
    bc_stats = _gain_stats(bc_err, config.tolerance)
    irl_stats = {
        f"{g:g}": _gain_stats(irl_err[:, k], config.tolerance) for k, g in enumerate(config.goals)
    }
    lo_b, hi_b = bc_stats["ci"]
    rows: list[tuple[Any, ...]] = [
        (
            v,
            "behavioural cloning (0 samples)",
            "any",
            float(np.nanmean(bc)),
            bc_stats["mean"],
            lo_b,
            hi_b,
            bc_stats["within"],
            bc_stats["n"],
        )
    ]
    for k, g in enumerate(config.goals):
        gs = irl_stats[f"{g:g}"]
        finite = irl[:, k][np.isfinite(irl[:, k])]
        rows.append(
            (
                v,
                "sample-aware IRL argmin (Riccati gain of θ*, γ*)",
                g,
                float(np.mean(finite)) if finite.size else math.nan,
                gs["mean"],
                gs["ci"][0],
                gs["ci"][1],
                gs["within"],
                gs["n"],
            )
        )
    bc_part = {"gain": bc.tolist(), "gain_error": bc_stats}
    irl_part = {"gain": irl.tolist(), "gain_error": irl_stats}
    return bc_part, irl_part, rows


def _variant_stats(
    config: LandscapeConfig,
    v: str,
    seeds: Sequence[int],
    arr: np.ndarray[Any, Any],
    gains: tuple[dict[str, Any], dict[str, Any]],
) -> dict[str, Any]:
    """Variant ``v``'s statistics as written to ``results.json``, from its argmins ``arr``."""
    zero, real = claim_hits(config, arr)
    medians = np.median(arr[:, :, :2], axis=0)
    k0 = config.goals.index(0.0)
    return {
        "label": VARIANT_LABELS[v],
        "bc": gains[0],
        "irl_argmin_gain": gains[1],
        "seeds": list(seeds),
        "argmin_per_goal_first_seed": {
            f"{g:g}": {"gamma": float(arr[0, k, 0]), "theta0": float(arr[0, k, 1])}
            for k, g in enumerate(config.goals)
        },
        "median_argmin_per_goal": {
            f"{g:g}": {"gamma": float(medians[k, 0]), "theta0": float(medians[k, 1])}
            for k, g in enumerate(config.goals)
        },
        "argmin_per_seed": {
            str(s): {
                f"{g:g}": [float(arr[i, k, 0]), float(arr[i, k, 1])]
                for k, g in enumerate(config.goals)
            }
            for i, s in enumerate(seeds)
        },
        "hits_goal0": int(zero.sum()),
        "hits_claim_goal": int(real.sum()),
        "share_goal0": float(zero.mean()),
        "share_claim_goal": float(real.mean()),
        "eta_at_goal0_argmin": float(np.median(arr[:, k0, 3])),
    }


def _summary_rows(
    config: LandscapeConfig, v: str, arr: np.ndarray[Any, Any]
) -> list[tuple[Any, ...]]:
    """One row per goal of variant ``v``: median and mean argmin over the seeds."""
    medians = np.median(arr[:, :, :2], axis=0)
    return [
        (
            v,
            goal,
            float(medians[k, 0]),
            float(medians[k, 1]),
            float(np.mean(arr[:, k, 0])),
            float(np.mean(arr[:, k, 1])),
            len(arr),
        )
        for k, goal in enumerate(config.goals)
    ]


def summarize(config: LandscapeConfig, results: Mapping[str, UnitResult]) -> LandscapeSummary:
    """Per variant: the argmins over the data seeds, the claims' hits, the gains' errors."""
    eta_e = -float(optimal_gain(scalar_lqg_system(), config.gamma_expert)[0, 0])
    per_variant: dict[str, list[tuple[int, UnitResult]]] = {v: [] for v in config.variants}
    for key, r in results.items():
        seed = int(key.rsplit("seed=", 1)[1])
        per_variant[str(r["variant"])].append((seed, r))
    stats: dict[str, Any] = {}
    arrays: dict[str, np.ndarray[Any, Any]] = {}
    grids: dict[str, np.ndarray[Any, Any]] = {}
    rows_argmin: list[tuple[Any, ...]] = []
    rows_summary: list[tuple[Any, ...]] = []
    rows_gain: list[tuple[Any, ...]] = []
    for v, items in per_variant.items():
        items.sort(key=lambda t: t[0])
        seeds = [s for s, _ in items]
        arr = np.stack([np.asarray(r["argmin"]) for _, r in items])  # (S, goals, 4)
        arrays[v] = arr
        if "grids" in items[0][1]:
            grids[v] = np.asarray(items[0][1]["grids"])
        rows_argmin += _argmin_rows(config, v, items)
        rows_summary += _summary_rows(config, v, arr)
        bc_part, irl_part, gain_rows = _gain_part(config, v, items, eta_e)
        rows_gain += gain_rows
        stats[v] = _variant_stats(config, v, seeds, arr, (bc_part, irl_part))
    return LandscapeSummary(
        expert_gain=eta_e,
        variants=stats,
        argmins=arrays,
        grids=grids,
        argmin_rows=rows_argmin,
        summary_rows=rows_summary,
        gain_rows=rows_gain,
    )


def decide(config: LandscapeConfig, summary: LandscapeSummary) -> Verdict:
    """:func:`landscape_verdict` on the hit rates of the summary's ``verdict_variant``."""
    return landscape_verdict(summary.verdict_stats(config), config)


_MEASURED = (
    "x̄ = 0 → argmin γ* ≤ {gamma_tol}, θ₀* ≤ {theta_tol} (r = Q^π^E, η* = {eta_goal0}) in "
    "{zero_part} data seeds. x̄ = {claim_goal} → (γ^E ± {gamma_tol}, θ₀* ≥ {theta_min}) in "
    "{real_part}. Median argmin (γ*, θ₀*) per goal, {variant}: {drift}. "
    "Gain error vs the expert's {eta_e} ({variant}): behavioural cloning on the same "
    "demonstrations (0 environment samples) {bc_gain}; the optimal gain of the IRL argmin at "
    "x̄ = 0 {irl_gain0}, at x̄ = {claim_goal} {irl_gain_claim}."
)
"""The measured prose; :func:`render` fills it."""

_ZERO_PART = "{variant} {hits}/{n}"
"""One variant's x̄ = 0 hits in the measured prose."""

_REAL_PART = "{variant} {hits}/{n} ({share})"
"""One variant's ``claim_goal`` hits in the measured prose."""

_DRIFT = "{goal}: ({gamma}, {theta0})"
"""One goal's median argmin in the measured prose."""

_OTHERS = " Other variants at x̄ = {claim_goal}: {others}."
"""The sentence on the variants other than ``verdict_variant`` (only when there are some)."""

_OTHER = "{variant} IRL {irl_gain}, BC {bc_gain}"
"""One other variant's gain errors in :data:`_OTHERS`."""

_NOTES = (
    "Each unit is one data seed × one interpretation; D_LSTD and D_IRL are drawn with "
    "`numpy.random.default_rng(seed)` and shared by every goal and variant of that seed. "
    "Under the literal setting a goal shift reaches the landscape only through the "
    "least-squares projection of Q_x̄'s linear and constant terms onto ψ = [s², a², sa], so "
    "the x̄ = 0.4 claim depends on the data draw; with ψ able to represent Q_x̄ and a learner "
    "with an offset (exact_repr) it holds for every seed. See docs/irl.md. Gain errors "
    "(table gain_errors): |gain - expert gain| / |expert gain| per seed, for behavioural "
    "cloning (least squares on D_LSTD, 0 environment samples; the same for every goal) and "
    "for the Riccati-optimal gain of the grid argmin (θ*, γ*) of each goal (the IRL "
    "result's validation); mean and 95 % percentile-bootstrap CI over seeds, and the "
    "number of seeds within ±{tol}."
)
"""The notes; :func:`render` fills them."""

_ARGMIN_HEADER = (
    "variant",
    "seed",
    "goal",
    "gamma_star",
    "theta0_star",
    "F_star",
    "eta_star0",
    "F_at_gammaE_theta0_1",
    "F_at_gamma0_theta0_0",
)
_SUMMARY_HEADER = (
    "variant",
    "goal",
    "median_gamma_star",
    "median_theta0_star",
    "mean_gamma_star",
    "mean_theta0_star",
    "n_seeds",
)
_GAIN_HEADER = (
    "variant",
    "method",
    "goal",
    "mean_gain",
    "mean_rel_gain_error",
    "ci_lo",
    "ci_hi",
    "within_tolerance",
    "n_seeds",
)


def _figures(config: LandscapeConfig, summary: LandscapeSummary) -> dict[str, Any]:
    """A heat map of F per variant whose first seed stored its grids, and the argmin drift."""
    figures: dict[str, Any] = {}
    for v, grids in summary.grids.items():
        seed0 = summary.variants[v]["seeds"][0]
        figures[f"landscape_{v}"] = _heatmaps(config, v, grids, summary.argmins[v], seed0)
    figures["argmin_drift"] = _drift_figure(config, summary.argmins)
    return figures


def _measured(config: LandscapeConfig, summary: LandscapeSummary) -> str:
    """The measured prose, from :data:`_MEASURED` (and :data:`_OTHERS` for other variants)."""
    stats, tol = summary.variants, config.tolerance
    main = stats[config.verdict_variant]
    cg = f"{config.claim_goal:g}"
    lit = main["median_argmin_per_goal"]
    measured = _MEASURED.format(
        gamma_tol=f"{config.claim_gamma_tol:g}",
        theta_tol=f"{config.claim_theta_tol:g}",
        eta_goal0=f"{main['eta_at_goal0_argmin']:.4f}",
        zero_part="; ".join(
            _ZERO_PART.format(variant=v, hits=s["hits_goal0"], n=len(s["seeds"]))
            for v, s in stats.items()
        ),
        claim_goal=cg,
        theta_min=f"{1 - config.claim_theta_tol:g}",
        real_part="; ".join(
            _REAL_PART.format(
                variant=v,
                hits=s["hits_claim_goal"],
                n=len(s["seeds"]),
                share=f"{s['share_claim_goal']:.0%}",
            )
            for v, s in stats.items()
        ),
        variant=config.verdict_variant,
        drift=", ".join(
            _DRIFT.format(goal=g, gamma=f"{lit[g]['gamma']:.2f}", theta0=f"{lit[g]['theta0']:.2f}")
            for g in lit
        ),
        eta_e=f"{summary.expert_gain:.3f}",
        bc_gain=_gain_text(main["bc"]["gain_error"], tol),
        irl_gain0=_gain_text(main["irl_argmin_gain"]["gain_error"]["0"], tol),
        irl_gain_claim=_gain_text(main["irl_argmin_gain"]["gain_error"][cg], tol),
    )
    others = [
        _OTHER.format(
            variant=v,
            irl_gain=_gain_text(st["irl_argmin_gain"]["gain_error"][cg], tol),
            bc_gain=_gain_text(st["bc"]["gain_error"], tol),
        )
        for v, st in stats.items()
        if v != config.verdict_variant
    ]
    if others:
        measured += _OTHERS.format(claim_goal=cg, others="; ".join(others))
    return measured


def _key_numbers(config: LandscapeConfig, summary: LandscapeSummary) -> dict[str, Any]:
    """Hits of each variant, BC's and the IRL argmin's gain errors, the first seed's argmins."""
    vv, cg, tol_txt = config.verdict_variant, f"{config.claim_goal:g}", f"±{config.tolerance:.0%}"
    main = summary.variants[vv]
    n = len(main["seeds"])
    key_numbers: dict[str, Any] = {
        f"x̄=0 hits ({vv})": f"{main['hits_goal0']}/{n}",
        f"x̄={cg} hits ({vv})": f"{main['hits_claim_goal']}/{n}",
    }
    for v, s in summary.variants.items():
        if v != vv:
            key_numbers[f"x̄={cg} hits ({v})"] = f"{s['hits_claim_goal']}/{len(s['seeds'])}"
    bc_v = main["bc"]["gain_error"]
    irl_c = main["irl_argmin_gain"]["gain_error"][cg]
    key_numbers[f"BC gain error, mean ({vv})"] = round(bc_v["mean"], 4)
    key_numbers[f"BC within {tol_txt} ({vv})"] = f"{bc_v['within']}/{bc_v['n']}"
    key_numbers[f"IRL argmin gain within {tol_txt} at x̄={cg} ({vv})"] = (
        f"{irl_c['within']}/{irl_c['n']}"
    )
    first_seed = main["argmin_per_goal_first_seed"]
    key_numbers[f"argmins seed {main['seeds'][0]} ({vv})"] = " ".join(
        f"({first_seed[g]['gamma']:.2f}, {first_seed[g]['theta0']:.2f})" for g in first_seed
    )
    return key_numbers


def render(config: LandscapeConfig, summary: LandscapeSummary, verdict: Verdict) -> Outcome:
    """Fig 3.1's heat maps and argmin drift, the argmin and gain tables, key numbers, prose."""
    return Outcome(
        results={
            "goals": list(config.goals),
            "gammas": [0.0, config.gamma_max, config.n_gammas],
            "variants": dict(summary.variants),
            "claim_goal": config.claim_goal,
            "goal0_index": config.goals.index(0.0),
            "claim_goal_index": config.goals.index(config.claim_goal),
            "expert_gain": summary.expert_gain,
        },
        measured=_measured(config, summary),
        figures=_figures(config, summary),
        tables={
            "argmins": (_ARGMIN_HEADER, list(summary.argmin_rows)),
            "argmin_summary": (_SUMMARY_HEADER, list(summary.summary_rows)),
            "gain_errors": (_GAIN_HEADER, list(summary.gain_rows)),
        },
        key_numbers=_key_numbers(config, summary),
        reproduced=bool(verdict.reproduced),
        notes=_NOTES.format(tol=f"{config.tolerance:.0%}"),
    )


register(
    Experiment(
        name="irl-landscape",
        title="Sample-aware IRL landscape F(θ, γ) on the scalar LQG",
        thesis_ref="Fig 3.1",
        claim="With N = 200, c = 0.01 and M = ∞, the min-max (3.55) picks γ* = 0 and "
        "r_θ* = Q^{π^E} when the Q feature's goal is the expert's (x̄ = 0), and moves towards the "
        "expert's (γ^E, r^E), selecting it at x̄ = 0.4, as the goal x̄ of the Q feature moves away.",
        config_cls=LandscapeConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={},
        default_seeds=50,
        quick_seeds=3,
    )
)
