"""``tl-synthetic-budget``: prediction error against the number of synthetic triplets mixed into
the target data (thesis §4.3.2.1, Fig 4.4a-b; SPEC §7).

A unit is one GAAN fit: (source, target size ``L``, seed). Inside it, ``T_L`` is trained on the
first ``L`` target triplets and used as ``T̂_T`` of Algorithm 3; the source set is mapped once,
shuffled, and transition models are trained on the ``L`` target triplets plus the first ``S``
synthetic ones for every budget ``S`` (nested subsets; ``S = 0`` is ``T_L`` itself, no transfer),
each from the same initial weights. Compute: one GAAN fit per unit (≈ 110 s with Table 4.2's
settings here since session 9) plus ``len(budgets)`` transition fits (``100 · (L + S) / 100``
Adam steps each): measured ≈ 138 s per unit with another run on the second core (18 units,
2 484 s), so the full run, 2 sources × 3 sizes × 20 seeds = 120 units, is about 4.6 CPU-hours.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from frugalrl._validation import FloatArray
from frugalrl.config import Rows, RowsOrZero
from frugalrl.envs.ids import EnvId
from frugalrl.errors import ConfigError
from frugalrl.evaluation.plotting import band_figure
from frugalrl.evaluation.stats import CurveStats
from frugalrl.experiments.base import (
    Aggregation,
    Experiment,
    Outcome,
    Unit,
    UnitContext,
    UnitResult,
    register,
)
from frugalrl.experiments.transfer_common import (
    TransferConfig,
    check_target_sizes,
    derive_seed,
    gaan_config,
    mixed_training_set,
    model_errors,
    reference_errors,
    settings_note,
    short_name,
    shuffled,
    source_data,
    target_data,
)
from frugalrl.experiments.verdicts import Verdict

__all__ = [
    "SyntheticBudgetConfig",
    "SyntheticBudgetStats",
    "SyntheticBudgetVerdict",
    "error_statistics",
    "log_axes",
    "synthetic_budget_verdict",
]

Statistic = Literal["mean", "median"]


@dataclass(frozen=True)
class SyntheticBudgetConfig(TransferConfig):
    """Settings of Fig 4.4 (defaults: the thesis's; see :class:`TransferConfig` for the rest)."""

    sources: tuple[EnvId, ...] = ("Pendulum-v1", "CartPole-v1")
    """Source domains, one panel each (Fig 4.4a: pendulum, 4.4b: cart-pole)."""
    target_sizes: tuple[Rows, ...] = (100, 200, 300)
    """Target set sizes ``L``, one curve each (§4.3.2.1: 100, 200, 300)."""
    budgets: tuple[RowsOrZero, ...] = (0, 250, 500, 1000, 1500, 2000, 3000, 4000, 5000)
    """Synthetic budgets ``S`` (§4.3.2.1: "from 0 (no transfer at all) to 5000"; the grid is
    not printed)."""
    statistic: Statistic = "mean"
    """Per-run summary of the test errors that is averaged over runs with a 95 % CI (both are
    stored)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.sources:
            raise ConfigError("sources must name at least one source env")
        check_target_sizes("target_sizes", self.target_sizes, self.target_pool_size)
        if not self.budgets or any(
            isinstance(b, bool) or not isinstance(b, int) or b < 0 or b > self.source_size
            for b in self.budgets
        ):
            raise ConfigError(
                f"budgets must be integers in 0..source_size={self.source_size}, got "
                f"{self.budgets!r}"
            )
        if list(self.budgets) != sorted(set(self.budgets)):
            raise ConfigError(f"budgets must be strictly increasing, got {self.budgets!r}")


def error_statistics(errors: np.ndarray) -> dict[str, float]:
    """Mean, median and quartiles of one model's per-sample test errors."""
    q25, q50, q75 = np.percentile(errors, [25, 50, 75])
    return {
        "mean": float(np.mean(errors)),
        "median": float(q50),
        "q25": float(q25),
        "q75": float(q75),
    }


def log_axes(fig: object) -> object:
    """Put every axis of a figure on a log y scale (errors span orders of magnitude)."""
    for ax in getattr(fig, "axes", []):
        ax.set_yscale("log")
    return fig


def _units(config: SyntheticBudgetConfig, seeds: Sequence[int]) -> list[Unit]:
    return [
        Unit(
            key=f"source={short_name(env)}/L={L}/seed={s}",
            seed=s,
            params={"source": env, "target_size": L},
        )
        for env in config.sources
        for L in config.target_sizes
        for s in seeds
    ]


def _run_unit(config: SyntheticBudgetConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    # torch and stable-baselines3 load when a unit runs, not on `frugalrl list`
    from frugalrl.models.training import fit_transition_model
    from frugalrl.transfer.train import fit_gaan

    seed, env, L = unit.seed, str(unit.params["source"]), int(unit.params["target_size"])
    tgt = target_data(config, seed)
    src = source_data(config, env, seed)
    gcfg = gaan_config(config)
    d_t = tgt.pool[:L]
    model_seed = derive_seed(seed, "model", L)
    t_l, _ = fit_transition_model(d_t, gcfg.transition, seed=model_seed)
    fit = fit_gaan(
        src,
        d_t,
        gcfg,
        seed=derive_seed(seed, "gaan", L, env),
        transition_model=t_l,
        progress=ctx.progress,
    )
    order = np.random.default_rng(derive_seed(seed, "budget-order", env, L))
    synthetic = shuffled(fit.mapping.to_target(src), order)
    stats: dict[str, list[float]] = {"mean": [], "median": [], "q25": [], "q75": []}
    for budget in config.budgets:
        if budget == 0:
            model = t_l
        else:
            train = mixed_training_set(tgt.pool, L, [synthetic], budget)
            model, _ = fit_transition_model(train, gcfg.transition, seed=model_seed)
        for k, v in error_statistics(model_errors(model, tgt.test)).items():
            stats[k].append(v)
    refs = reference_errors(d_t, tgt.test)
    out: UnitResult = {k: np.asarray(v) for k, v in stats.items()}
    for name, err in refs.items():
        for k, v in error_statistics(err).items():
            out[f"{name}_{k}"] = v
    out["gaan_seconds"] = float(sum(fit.history.seconds.values()))
    out["source"], out["target_size"] = env, L
    return out


@dataclass(frozen=True)
class SyntheticBudgetStats:
    """What :func:`synthetic_budget_verdict` uses."""

    budgets: FloatArray
    """The synthetic budgets S, increasing (the first is 0 for a baseline without transfer)."""
    mean_error: Mapping[str, FloatArray]
    """Setting name (source, L) → mean test error over runs at each budget."""


@dataclass(frozen=True)
class SyntheticBudgetVerdict(Verdict):
    """A :class:`Verdict` with the two per-setting conditions of the rule."""

    helps: Mapping[str, bool] = field(default_factory=dict)
    """Setting → every positive budget's error is below the S = 0 error."""
    early: Mapping[str, bool] = field(default_factory=dict)
    """Setting → the first positive budget brings at least half of the largest error drop."""


def synthetic_budget_verdict(stats: SyntheticBudgetStats) -> SyntheticBudgetVerdict:
    """Whether Fig 4.4's claim (thesis §4.3.2.1) holds: synthetic source triplets help at every
    budget, and most of the gain comes with the first budget.

    Rule, per setting: *helps* iff the first budget is 0, there is a later budget, and the mean
    error at every later budget is strictly below the error at S = 0; *early* iff there is a
    later budget, the error drops (S = 0 minus the minimum is positive) and the first later
    budget brings at least half of that drop. Reproduced iff there is at least one setting and
    every setting helps and is early; otherwise not reproduced.
    """
    helps: dict[str, bool] = {}
    early: dict[str, bool] = {}
    for name, curve in stats.mean_error.items():
        mean = np.asarray(curve, dtype=np.float64)
        base = float(mean[0])
        later = mean[1:]
        helps[name] = bool(stats.budgets[0] == 0 and later.size > 0 and np.all(later < base))
        drop = base - float(np.min(mean))
        early[name] = bool(later.size > 0 and drop > 0 and base - float(later[0]) >= 0.5 * drop)
    reproduced = bool(helps) and all(helps.values()) and all(early.values())
    return SyntheticBudgetVerdict(
        reproduced=reproduced,
        reason=f"transfer helps at every budget in {sum(helps.values())}/{len(helps)} settings, "
        f"gain mostly from the first budget in {sum(early.values())}/{len(early)}",
        checks={"helps_everywhere": all(helps.values()), "early_everywhere": all(early.values())},
        helps=helps,
        early=early,
    )


@dataclass(frozen=True)
class SyntheticBudgetSummary:
    """What :func:`summarize` computes from the unit results: the statistics the verdict and the
    rendering use."""

    budgets: FloatArray
    """The synthetic budgets S (the config's, as floats)."""
    curves: Mapping[tuple[str, int], CurveStats]
    """(source env, target size L) → the error statistic over the budgets, over runs."""
    n_runs: int
    """The smallest number of runs of a setting."""
    persistence: float
    """Persistence's error statistic, averaged over all runs."""
    linear: Mapping[int, float]
    """Target size L → least squares' error statistic on the same L target rows, over runs."""
    linear_all: float
    """Least squares' error statistic averaged over all runs (every L)."""
    n_best_below_linear: int
    """Settings whose best budget's error is below least squares at the same L."""
    gaan_seconds_mean: float
    """Mean seconds of a GAAN fit."""

    @property
    def mean_curves(self) -> dict[str, FloatArray]:
        """Setting name (``"pend, L=100"``) → mean error over runs at each budget."""
        return {_setting_name(env, L): c.mean for (env, L), c in self.curves.items()}

    def verdict_stats(self) -> SyntheticBudgetStats:
        """The numbers :func:`synthetic_budget_verdict` decides on."""
        return SyntheticBudgetStats(budgets=self.budgets, mean_error=self.mean_curves)


def _setting_name(env: str, L: int) -> str:
    """A setting's name in the verdict, key numbers and prose."""
    return f"{short_name(env)}, L={L}"


def summarize(
    config: SyntheticBudgetConfig, results: Mapping[str, UnitResult]
) -> SyntheticBudgetSummary:
    """Curves over budgets per (source, L), and the persistence and least-squares references."""
    stat = config.statistic
    budgets = np.asarray(config.budgets, dtype=np.float64)
    by_setting: dict[tuple[str, int], list[UnitResult]] = {}
    for r in results.values():
        by_setting.setdefault((str(r["source"]), int(r["target_size"])), []).append(r)
    curves: dict[tuple[str, int], CurveStats] = {}
    for key, runs in by_setting.items():
        curves[key] = CurveStats.from_runs(
            [budgets] * len(runs), [np.asarray(r[stat]) for r in runs], allow_single=True
        )
    all_runs = list(results.values())
    # least squares on the same L target rows: the baseline a user tries first (per L)
    linear = {
        L: float(np.mean([r[f"linear_{stat}"] for r in all_runs if int(r["target_size"]) == L]))
        for L in config.target_sizes
        if any(int(r["target_size"]) == L for r in all_runs)
    }
    return SyntheticBudgetSummary(
        budgets=budgets,
        curves=curves,
        n_runs=min(len(r) for r in by_setting.values()),
        persistence=float(np.mean([r[f"persistence_{stat}"] for r in all_runs])),
        linear=linear,
        linear_all=float(np.mean([r[f"linear_{stat}"] for r in all_runs])),
        n_best_below_linear=sum(float(np.min(c.mean)) < linear[L] for (_, L), c in curves.items()),
        gaan_seconds_mean=float(np.mean([r["gaan_seconds"] for r in all_runs])),
    )


def decide(
    config: SyntheticBudgetConfig, summary: SyntheticBudgetSummary
) -> SyntheticBudgetVerdict:
    """:func:`synthetic_budget_verdict` on the summary's numbers."""
    return synthetic_budget_verdict(summary.verdict_stats())


_MEASURED = (
    "{stat} test error over {n_runs} run(s) per setting: {settings} (persistence "
    "{persistence}; linear least squares on the same L target triplets: {linear}; best model of "
    "any budget below linear least squares in {n_below}/{n_settings} settings). Synthetic data "
    "lower the error at every budget in {n_helps}/{n_verdicts} settings; most of the gain comes "
    "with the first budget in {n_early}/{n_verdicts}."
)
"""The measured prose; :func:`render` fills it."""

_MEASURED_SETTING = "{name}: {first} at S=0 → {last} at S={budget}"
"""One setting's errors at the smallest and largest budget in the measured prose."""

_NOTES = (
    "Per run, the {stat} of ‖T(s,a) − s′‖² over the test set; curves are means over runs "
    "with 95 % percentile-bootstrap CIs over seeds. Reproduced means: in every (source, L) "
    "the error at every "
    "positive budget is below the S = 0 error, and the first budget already gives at least "
    "half of the largest reduction."
)


def _figure(config: SyntheticBudgetConfig, summary: SyntheticBudgetSummary) -> object:
    """Fig 4.4: one panel per source, one curve per L, with the reference lines."""
    stat = config.statistic
    linear = summary.linear
    lo, hi = min(linear.values()), max(linear.values())
    span = f"{lo:.2g}" if f"{lo:.2g}" == f"{hi:.2g}" else f"{lo:.2g}-{hi:.2g} over L"
    reference_lines = {
        f"persistence ({summary.persistence:.3g})": summary.persistence,
        f"linear LS on the L target rows ({span})": float(np.mean(list(linear.values()))),
    }
    panels = []
    hlines = []
    for env in config.sources:
        name = short_name(env)
        panel = {
            f"L = {L}": summary.curves[(env, L)]
            for L in config.target_sizes
            if (env, L) in summary.curves
        }
        panels.append(
            (f"synthetic triplets from {name}", panel, "synthetic triplets S", f"{stat} error")
        )
        hlines.append(reference_lines)
    return log_axes(
        band_figure(panels, hlines=hlines, suptitle="Fig 4.4: error vs synthetic budget")
    )


def _curve_rows(summary: SyntheticBudgetSummary) -> list[tuple[object, ...]]:
    """One row per (source, L, budget) of the curves table."""
    return [
        (short_name(env), L, int(x), float(m), float(lo), float(hi))
        for (env, L), c in summary.curves.items()
        for x, m, lo, hi in zip(c.x, c.mean, c.lo, c.hi, strict=True)
    ]


def _key_numbers(summary: SyntheticBudgetSummary) -> dict[str, object]:
    """Per setting: the error at S = 0, at the largest budget, and least squares'."""
    last = int(summary.budgets[-1])
    key_numbers: dict[str, object] = {}
    for (env, L), c in summary.curves.items():
        name = _setting_name(env, L)
        key_numbers[f"{name}: S=0"] = float(c.mean[0])
        key_numbers[f"{name}: S={last}"] = float(c.mean[-1])
        key_numbers[f"{name}: linear LS"] = summary.linear[L]
    return key_numbers


def _measured(
    config: SyntheticBudgetConfig, summary: SyntheticBudgetSummary, verdict: SyntheticBudgetVerdict
) -> str:
    """The measured prose: each setting's errors, the references and the verdict's counts."""
    last = int(summary.budgets[-1])
    mean_curves = summary.mean_curves
    return _MEASURED.format(
        stat=config.statistic,
        n_runs=summary.n_runs,
        settings="; ".join(
            _MEASURED_SETTING.format(
                name=k,
                first=f"{float(mean_curves[k][0]):.3g}",
                last=f"{float(mean_curves[k][-1]):.3g}",
                budget=last,
            )
            for k in verdict.helps
        ),
        persistence=f"{summary.persistence:.3g}",
        linear=", ".join(f"L={L} {v:.3g}" for L, v in summary.linear.items()),
        n_below=summary.n_best_below_linear,
        n_settings=len(summary.curves),
        n_helps=sum(verdict.helps.values()),
        n_verdicts=len(verdict.helps),
        n_early=sum(verdict.early.values()),
    )


def render(
    config: SyntheticBudgetConfig, summary: SyntheticBudgetSummary, verdict: SyntheticBudgetVerdict
) -> Outcome:
    """Fig 4.4, the curves table, key numbers and the measured prose."""
    stat = config.statistic
    notes = _NOTES.format(stat=stat)
    caveat = settings_note(config)
    if caveat:
        notes = caveat + " " + notes
    return Outcome(
        results={
            "statistic": stat,
            "budgets": config.budgets,
            "curves": {
                f"{short_name(e)}/L={L}": c.to_dict() for (e, L), c in summary.curves.items()
            },
            "persistence": summary.persistence,
            "linear": summary.linear_all,
            "linear_by_target_size": {str(L): v for L, v in summary.linear.items()},
            "transfer_helps_at_every_budget": dict(verdict.helps),
            "gain_mostly_from_first_budget": dict(verdict.early),
            "gaan_seconds_mean": summary.gaan_seconds_mean,
        },
        measured=_measured(config, summary, verdict),
        figures={"synthetic_budget": _figure(config, summary)},
        tables={
            "curves": (("source", "target_size", "budget", stat, "lo", "hi"), _curve_rows(summary))
        },
        key_numbers=_key_numbers(summary),
        reproduced=verdict.reproduced,
        notes=notes,
    )


register(
    Experiment(
        name="tl-synthetic-budget",
        title="Transfer: prediction error vs synthetic budget",
        thesis_ref="Fig 4.4",
        claim="Adding synthetic triplets lowers the target model's prediction error for 100, 200 "
        "and 300 target triplets and both sources; the advantage comes mostly with the first "
        "synthetic samples and stays roughly constant for larger budgets.",
        config_cls=SyntheticBudgetConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={
            "target_sizes": (100, 300),
            "budgets": (0, 1000, 5000),
            "test_size": 5000,
            "transition_epochs": 3,
            "disc_pretrain_epochs": 2,
            "disc_adversarial_epochs": 1,
            "autoencoder_epochs": 1,
            "adversarial_iterations": 2,
        },
        default_seeds=20,
        quick_seeds=2,
    )
)
