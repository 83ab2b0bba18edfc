"""``tl-target-budget``: prediction error against the number of real target triplets at a fixed
synthetic budget (thesis §4.3.2.1, Fig 4.5; SPEC §7).

A unit is (target size ``L``, seed): ``T_L`` on the first ``L`` target triplets (also ``T̂_T`` of
Algorithm 3), one GAAN mapping per source against it (:func:`frugalrl.transfer.
fit_multi_source`), then ``T_src_L^S`` per source and ``T_multi_L^{S·k}`` (all sources) with the
fixed budget ``S`` per source, beside persistence and least squares on the same ``L`` triplets.
Compute: two GAAN fits per unit (≈ 2 × 110 s with Table 4.2's settings here since session 9);
the default run, 7 sizes × 5 seeds = 35 units, measured 10 190 s of unit compute (≈ 2.8
CPU-hours, two runs sharing the 2 cores).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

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
    CLASS_LABELS,
    PROTOCOL_HEADER,
    TargetData,
    TransferConfig,
    check_target_sizes,
    class_specs,
    derive_seed,
    gaan_config,
    mixed_training_set,
    model_errors,
    protocol_table,
    protocol_test_sets,
    reference_errors,
    set_summaries,
    settings_note,
    short_name,
    shuffled,
    source_data,
    target_data,
    validation_choice,
)
from frugalrl.experiments.transfer_synthetic_budget import Statistic, error_statistics, log_axes
from frugalrl.experiments.verdicts import Verdict

if TYPE_CHECKING:
    from frugalrl.models.predictors import Predictor

__all__ = [
    "TargetBudgetConfig",
    "TargetBudgetStats",
    "TargetBudgetVerdict",
    "mix_class",
    "protocol_groups",
    "target_budget_labels",
    "target_budget_verdict",
]

TARGET_ONLY = "target only (T_L)"


@dataclass(frozen=True)
class TargetBudgetConfig(TransferConfig):
    """Settings of Fig 4.5 (the thesis prints neither the sizes nor the budget; see
    :class:`TransferConfig` for the rest)."""

    sources: tuple[EnvId, ...] = ("Pendulum-v1", "CartPole-v1")
    """Source domains; one curve each, plus all of them pooled (``multi``) if more than one."""
    target_sizes: tuple[Rows, ...] = (20, 50, 100, 200, 300, 1000, 5000)
    """Target set sizes ``L`` (x axis); the protocol's small budgets 20-300, and 1000 and
    5000 (``T_5000``) for the curve's tail."""
    synthetic_budget: RowsOrZero = 5000
    """Synthetic triplets per source mixed into every model (fixed)."""
    statistic: Statistic = "mean"
    """Per-run summary of the test errors ("the average prediction error", §4.3.2.1); both
    mean and median are stored."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.sources:
            raise ConfigError("sources must name at least one source env")
        check_target_sizes("target_sizes", self.target_sizes, self.target_pool_size)
        if list(self.target_sizes) != sorted(set(self.target_sizes)):
            raise ConfigError(f"target_sizes must be strictly increasing: {self.target_sizes!r}")
        b = self.synthetic_budget
        if isinstance(b, bool) or not isinstance(b, int) or not 1 <= b <= self.source_size:
            raise ConfigError(f"synthetic_budget must be in 1..source_size, got {b!r}")


def target_budget_labels(config: TargetBudgetConfig) -> list[str]:
    """Curve names: target only, one per source, and ``multi`` for several sources."""
    names = [f"+ {config.synthetic_budget} from {short_name(e)}" for e in config.sources]
    if len(config.sources) > 1:
        names.append(f"+ {config.synthetic_budget} from each (multi)")
    return [TARGET_ONLY, *names]


def _units(config: TargetBudgetConfig, seeds: Sequence[int]) -> list[Unit]:
    return [
        Unit(key=f"L={L}/seed={s}", seed=s, params={"target_size": L})
        for L in config.target_sizes
        for s in seeds
    ]


def _run_unit(config: TargetBudgetConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    # torch and stable-baselines3 load when a unit runs, not on `frugalrl list`
    from frugalrl.models.training import fit_transition_model
    from frugalrl.transfer.train import fit_multi_source

    seed, L = unit.seed, int(unit.params["target_size"])
    tgt = target_data(config, seed)
    sources = [source_data(config, env, seed) for env in config.sources]
    gcfg = gaan_config(config)
    d_t = tgt.pool[:L]
    model_seed = derive_seed(seed, "model", L)
    t_l, _ = fit_transition_model(d_t, gcfg.transition, seed=model_seed)
    fits = fit_multi_source(
        sources,
        d_t,
        gcfg,
        seed=derive_seed(seed, "gaan", L),
        transition_model=t_l,
        progress=ctx.progress,
    )
    order = np.random.default_rng(derive_seed(seed, "budget-order", L))
    synthetic = [
        shuffled(f.mapping.to_target(s), order) for f, s in zip(fits, sources, strict=True)
    ]
    groups: list[list[int]] = [[i] for i in range(len(sources))]
    if len(sources) > 1:
        groups.append(list(range(len(sources))))
    stats = [error_statistics(model_errors(t_l, tgt.test))]
    labels = target_budget_labels(config)
    mixes: dict[str, Predictor] = {}
    for lab, idx in zip(labels[1:], groups, strict=True):
        train = mixed_training_set(
            tgt.pool, L, [synthetic[i] for i in idx], config.synthetic_budget
        )
        model, _ = fit_transition_model(train, gcfg.transition, seed=model_seed)
        stats.append(error_statistics(model_errors(model, tgt.test)))
        mixes[lab] = model
    out: UnitResult = {
        k: np.asarray([s[k] for s in stats]) for k in ("mean", "median", "q25", "q75")
    }
    for name, err in reference_errors(d_t, tgt.test).items():
        for k, v in error_statistics(err).items():
            out[f"{name}_{k}"] = v
    out["target_size"] = L
    out["protocol"], out["validation_choice"] = _protocol(config, seed, L, tgt, t_l, mixes)
    out["gaan_seconds"] = [float(sum(f.history.seconds.values())) for f in fits]
    return out


def mix_class(config: TargetBudgetConfig) -> str:
    """The class of ``T_L`` and of the mixes (the experiment's ``predict_delta``)."""
    return "mlp_delta" if config.predict_delta else "mlp"


def protocol_groups(config: TargetBudgetConfig) -> tuple[list[str], list[str]]:
    """(target-only labels, transfer labels) of the protocol table at one ``L``."""
    only = ["linear LS", *(f"T_L [{c}]" for c in CLASS_LABELS), "T_L [chosen on validation]"]
    return only, target_budget_labels(config)[1:]


def _protocol(
    config: TargetBudgetConfig,
    seed: int,
    L: int,
    tgt: TargetData,
    t_l: Predictor,
    mixes: Mapping[str, Predictor],
) -> tuple[dict[str, dict[str, dict[str, float]]], str]:
    from frugalrl.models.predictors import PersistencePredictor, fit_linear_model
    from frugalrl.models.target_models import fit_predictor

    d_t = tgt.pool[:L]
    models: dict[str, Predictor] = {
        "persistence": PersistencePredictor(),
        "linear LS": fit_linear_model(d_t),
    }
    own = mix_class(config)
    for cls, spec in class_specs(config).items():
        if cls == own:
            models[f"T_L [{cls}]"] = t_l  # the T_L of Fig 4.5, also T̂_T of Algorithm 3
            continue
        models[f"T_L [{cls}]"] = fit_predictor(
            spec,
            d_t,
            seed=derive_seed(seed, "class", cls, L),
            normalizer=tgt.normalizer,
            train_is_normalized=True,
        ).normalized()
    choice = "n/a (L < 4)"
    if L >= 4:
        choice, chosen, _ = validation_choice(
            config, d_t, tgt.normalizer, derive_seed(seed, "validation", L)
        )
        models["T_L [chosen on validation]"] = chosen
    big = config.target_pool_size
    if big == L:
        models[f"T_{big}"] = t_l
    else:  # the oracle of every table: the same class on the whole target pool
        models[f"T_{big}"] = fit_predictor(
            class_specs(config)[own],
            tgt.pool,
            seed=derive_seed(seed, "model", big),
            normalizer=tgt.normalizer,
            train_is_normalized=True,
        ).normalized()
    models.update(mixes)
    return set_summaries(models, protocol_test_sets(config, seed, tgt)), choice


@dataclass(frozen=True)
class BenchmarkCell:
    """Issue 8's benchmark at one L on the uniform box: the best mix against target-only."""

    target_size: int
    """The target size L."""
    best_mix: str
    """The transfer model of lowest error."""
    mix_error: float
    """Its error (median per run, mean over runs)."""
    own_error: float
    """The error of the target-only model of the mixes' class (``T_L``)."""
    ratio: float | None
    """``mix_error / own_error`` (None when ``own_error`` is 0)."""
    meets_aim: bool
    """Whether the ratio is at most 0.5 (the aim of issue 8)."""
    linear_error: float
    """Least squares' error on the same L triplets."""
    persistence_error: float
    """Persistence's error."""
    text: str
    """The sentence of :func:`transfer_verdict`."""


@dataclass(frozen=True)
class ProtocolSummary:
    """The protocol tables over L and their transfer verdicts."""

    tables: Mapping[str, Any]
    """L (as a string) → test set → model → statistics over runs."""
    rows: Sequence[tuple[Any, ...]]
    """Rows of the protocol table, each starting with L."""
    verdicts: Mapping[str, Any]
    """``"L=…/test set"`` → :func:`transfer_verdict`, plus ``ratio_same_class``."""
    benchmark: Sequence[BenchmarkCell]
    """The uniform-box cells at L = 100 and 200."""


def _summarize_protocol(
    config: TargetBudgetConfig, by_size: Mapping[int, Sequence[UnitResult]]
) -> ProtocolSummary:
    """Per-L protocol tables, verdicts and the benchmark cells of issue 8."""
    from frugalrl.experiments.transfer_common import transfer_verdict

    only, trans = protocol_groups(config)
    own = f"T_L [{mix_class(config)}]"
    tables: dict[str, Any] = {}
    rows: list[tuple[Any, ...]] = []
    verdicts: dict[str, Any] = {}
    cells: list[BenchmarkCell] = []
    for L in sorted(by_size):
        runs = [r["protocol"] for r in by_size[L] if "protocol" in r]
        if not runs:
            continue
        table, trows = protocol_table(runs)
        tables[str(L)] = table
        rows += [(L, *r) for r in trows]
        for name, t in table.items():
            v = transfer_verdict(t, only, trans)
            best_mix = v["best_transfer"]
            v["ratio_same_class"] = (
                float(t[best_mix]["mean"] / t[own]["mean"]) if t[own]["mean"] > 0 else None
            )
            verdicts[f"L={L}/{name}"] = v
            if name == "uniform_box" and L in (100, 200):
                r = v["ratio_same_class"]
                cells.append(
                    BenchmarkCell(
                        target_size=L,
                        best_mix=best_mix,
                        mix_error=t[best_mix]["mean"],
                        own_error=t[own]["mean"],
                        ratio=r,
                        meets_aim=r is not None and r <= 0.5,
                        linear_error=t["linear LS"]["mean"],
                        persistence_error=t["persistence"]["mean"],
                        text=v["text"],
                    )
                )
    return ProtocolSummary(tables=tables, rows=rows, verdicts=verdicts, benchmark=cells)


@dataclass(frozen=True)
class TargetBudgetStats:
    """What :func:`target_budget_verdict` uses."""

    target_sizes: FloatArray
    """The target budgets L, increasing."""
    mean_error: Mapping[str, FloatArray]
    """Transfer curve label → mean test error over runs at each L."""


@dataclass(frozen=True)
class TargetBudgetVerdict(Verdict):
    """A :class:`Verdict` with the per-curve condition of the rule."""

    decreasing: Mapping[str, bool] = field(default_factory=dict)
    """Transfer curve → its error decreases with L."""


def target_budget_verdict(stats: TargetBudgetStats) -> TargetBudgetVerdict:
    """Whether Fig 4.5's claim (thesis §4.3.2.1) holds: the transfer models' error decreases as
    the number L of target triplets grows.

    Rule, per transfer curve: *decreasing* iff the error at the largest L is strictly below the
    error at the smallest L and Spearman's ρ between L and the error is at most -0.8 (with two
    or fewer sizes ρ counts as -1, so only the first condition decides). Reproduced iff there
    is at least one transfer curve and every one is decreasing; otherwise not reproduced.
    """
    import scipy.stats

    xs = np.asarray(stats.target_sizes, dtype=np.float64)
    decreasing: dict[str, bool] = {}
    for lab, curve in stats.mean_error.items():
        m = np.asarray(curve, dtype=np.float64)
        rho = float(scipy.stats.spearmanr(xs, m).statistic) if len(xs) > 2 else -1.0
        decreasing[lab] = bool(m[-1] < m[0] and rho <= -0.8)
    reproduced = bool(decreasing) and all(decreasing.values())
    return TargetBudgetVerdict(
        reproduced=reproduced,
        reason=f"error decreases with L for {sum(decreasing.values())}/{len(decreasing)} "
        "transfer curves",
        checks={"all_decreasing": all(decreasing.values())},
        decreasing=decreasing,
    )


@dataclass(frozen=True)
class TargetBudgetSummary:
    """What :func:`summarize` computes from the unit results: the statistics the verdict and the
    rendering use."""

    labels: tuple[str, ...]
    """Curve labels: target only, then the transfer curves."""
    sizes: tuple[int, ...]
    """The target sizes L with results, increasing."""
    n_runs: int
    """The smallest number of runs of a size (the runs of each curve)."""
    curves: Mapping[str, CurveStats]
    """Curve label → the error statistic over L, over runs."""
    references: Mapping[str, CurveStats]
    """``"persistence"`` / ``"linear"`` → the reference's error statistic over L."""
    persistence: float
    """Persistence's error statistic, averaged over L."""
    below_target_only: Mapping[str, list[bool]]
    """Transfer curve → per L, whether its mean error is below the target-only curve's."""
    protocol: ProtocolSummary
    """The protocol tables over L and their transfer verdicts."""
    validation_choices: Mapping[str, list[object]]
    """L (as a string) → per run, the target-only class chosen on validation."""

    def verdict_stats(self) -> TargetBudgetStats:
        """The numbers :func:`target_budget_verdict` decides on."""
        return TargetBudgetStats(
            target_sizes=np.asarray(self.sizes, dtype=np.float64),
            mean_error={lab: self.curves[lab].mean for lab in self.labels[1:]},
        )


def summarize(config: TargetBudgetConfig, results: Mapping[str, UnitResult]) -> TargetBudgetSummary:
    """Curves over L per model (run j of every size is one run), references and the protocol."""
    stat = config.statistic
    labels = target_budget_labels(config)
    by_size: dict[int, list[UnitResult]] = {}
    for r in results.values():
        by_size.setdefault(int(r["target_size"]), []).append(r)
    sizes = sorted(by_size)
    n_runs = min(len(v) for v in by_size.values())
    # Curves over L: run j of every size (runs are seeds, the same at every size).
    xs = np.asarray(sizes, dtype=np.float64)
    curves: dict[str, CurveStats] = {}
    for i, lab in enumerate(labels):
        ys = [
            np.asarray([np.asarray(by_size[L][j][stat])[i] for L in sizes]) for j in range(n_runs)
        ]
        curves[lab] = CurveStats.from_runs([xs] * n_runs, ys, allow_single=True)
    refs = {
        name: CurveStats.from_runs(
            [xs] * n_runs,
            [np.asarray([by_size[L][j][f"{name}_{stat}"] for L in sizes]) for j in range(n_runs)],
            allow_single=True,
        )
        for name in ("persistence", "linear")
    }
    return TargetBudgetSummary(
        labels=tuple(labels),
        sizes=tuple(sizes),
        n_runs=n_runs,
        curves=curves,
        references=refs,
        persistence=float(np.mean(refs["persistence"].mean)),
        below_target_only={
            lab: [bool(v) for v in curves[lab].mean < curves[TARGET_ONLY].mean]
            for lab in labels[1:]
        },
        protocol=_summarize_protocol(config, by_size),
        validation_choices={
            str(L): [r.get("validation_choice") for r in by_size[L]] for L in sizes
        },
    )


def decide(config: TargetBudgetConfig, summary: TargetBudgetSummary) -> TargetBudgetVerdict:
    """:func:`target_budget_verdict` on the summary's numbers."""
    return target_budget_verdict(summary.verdict_stats())


_MEASURED = (
    "{stat} test error over {n_runs} run(s): {curves} (persistence {persistence}). The error "
    "falls with L (Spearman ρ ≤ −0.8 and last < first) for {n_decreasing}/{n_transfer} transfer "
    "curves; transfer curves below target-only at {below}."
)
"""The measured prose; :func:`render` fills it and appends the protocol's sentences."""

_MEASURED_CURVE = "{label}: {first} at L={first_size} → {last} at L={last_size}"
"""One curve's errors at the smallest and largest L in the measured prose."""

_MEASURED_BENCHMARK = " Protocol (median errors, mean over runs): {cells}."
"""Appended to the measured prose when there are benchmark cells."""

_BENCHMARK_CELL = (
    "uniform box, L={L}: best mix {best_mix} {mix_error:.3g} vs target-only {own} "
    "{own_error:.3g} (ratio {ratio:.3g}; {aim} the aim <= 0.5), vs linear LS "
    "{linear_error:.3g} and persistence {persistence_error:.3g}; {text}"
)
"""One benchmark cell of issue 8 in the measured prose."""

_MEASURED_HELPED = (
    " Transfer beat the best target-only model in {n_helped}/{n_cells} (L, test set) cells{which}"
)
"""Appended to the measured prose when the protocol has verdicts."""

_NOTES = (
    "Per run, the {stat} of ‖T(s,a) − s′‖² over the test set; curves are means over runs "
    "with 95 % percentile-bootstrap CIs over seeds; the synthetic budget is per source. "
    "The protocol table "
    "(protocol.csv) gives per-run medians on three test sets (random exploration, uniform "
    "state box, goal-reaching trajectories), averaged over runs with 95 % percentile-"
    "bootstrap CIs; `T_L [chosen on validation]` is the target-only class chosen on the "
    "trailing 25 % of the L target triplets, refitted on all L."
)


def _figure(config: TargetBudgetConfig, summary: TargetBudgetSummary) -> object:
    """Fig 4.5: every curve and least squares over L (log-log), persistence as a line."""
    stat = config.statistic
    panel = {**summary.curves, "linear LS on the L target triplets": summary.references["linear"]}
    persistence = summary.persistence
    fig = log_axes(
        band_figure(
            [("Fig 4.5: error vs target triplets", panel, "target triplets L", f"{stat} error")],
            hlines=[{f"persistence ({persistence:.3g})": persistence}],
        )
    )
    for ax in getattr(fig, "axes", []):
        ax.set_xscale("log")
    return fig


def _curve_rows(summary: TargetBudgetSummary) -> list[tuple[object, ...]]:
    """One row per (curve or reference, L) of the curves table."""
    return [
        (lab, int(x), float(mu), float(lo), float(hi))
        for lab, c in {**summary.curves, **summary.references}.items()
        for x, mu, lo, hi in zip(c.x, c.mean, c.lo, c.hi, strict=True)
    ]


def _key_numbers(summary: TargetBudgetSummary) -> dict[str, object]:
    """Every curve's error at the smallest and the largest L."""
    first, last = summary.sizes[0], summary.sizes[-1]
    key_numbers: dict[str, object] = {}
    for lab, c in summary.curves.items():
        key_numbers[f"{lab}: L={first}"] = float(c.mean[0])
        key_numbers[f"{lab}: L={last}"] = float(c.mean[-1])
    return key_numbers


def _protocol_measured(config: TargetBudgetConfig, protocol: ProtocolSummary) -> str:
    """The protocol's part of the measured prose: the benchmark cells and where transfer
    helped ('' without a protocol)."""
    own = f"T_L [{mix_class(config)}]"
    text = ""
    if protocol.benchmark:
        text += _MEASURED_BENCHMARK.format(
            cells="; ".join(
                _BENCHMARK_CELL.format(
                    L=c.target_size,
                    best_mix=c.best_mix,
                    mix_error=c.mix_error,
                    own=own,
                    own_error=c.own_error,
                    ratio=c.ratio,
                    aim="meets" if c.meets_aim else "misses",
                    linear_error=c.linear_error,
                    persistence_error=c.persistence_error,
                    text=c.text,
                )
                for c in protocol.benchmark
            )
        )
    helped = [k for k, v in protocol.verdicts.items() if v["helped"]]
    if protocol.verdicts:
        text += _MEASURED_HELPED.format(
            n_helped=len(helped),
            n_cells=len(protocol.verdicts),
            which=f": {', '.join(helped)}." if helped else ".",
        )
    return text


def _measured(
    config: TargetBudgetConfig, summary: TargetBudgetSummary, verdict: TargetBudgetVerdict
) -> str:
    """The measured prose: each curve's errors, the verdict's count and the protocol."""
    first, last = summary.sizes[0], summary.sizes[-1]
    measured = _MEASURED.format(
        stat=config.statistic,
        n_runs=summary.n_runs,
        curves="; ".join(
            _MEASURED_CURVE.format(
                label=lab,
                first=f"{float(c.mean[0]):.3g}",
                first_size=first,
                last=f"{float(c.mean[-1]):.3g}",
                last_size=last,
            )
            for lab, c in summary.curves.items()
        ),
        persistence=f"{summary.persistence:.3g}",
        n_decreasing=sum(verdict.decreasing.values()),
        n_transfer=len(verdict.decreasing),
        below=", ".join(
            f"{lab}: {sum(v)}/{len(v)} sizes" for lab, v in summary.below_target_only.items()
        ),
    )
    return measured + _protocol_measured(config, summary.protocol)


def render(
    config: TargetBudgetConfig, summary: TargetBudgetSummary, verdict: TargetBudgetVerdict
) -> Outcome:
    """Fig 4.5, the curve and protocol tables, key numbers and the measured prose."""
    stat = config.statistic
    notes = _NOTES.format(stat=stat)
    caveat = settings_note(config)
    if caveat:
        notes = caveat + " " + notes
    return Outcome(
        results={
            "statistic": stat,
            "target_sizes": list(summary.sizes),
            "curves": {lab: c.to_dict() for lab, c in summary.curves.items()},
            "references": {k: c.to_dict() for k, c in summary.references.items()},
            "error_decreases_with_target_size": dict(verdict.decreasing),
            "transfer_below_target_only": dict(summary.below_target_only),
            "protocol": dict(summary.protocol.tables),
            "protocol_verdicts": dict(summary.protocol.verdicts),
            "validation_choices": dict(summary.validation_choices),
        },
        measured=_measured(config, summary, verdict),
        figures={"target_budget": _figure(config, summary)},
        tables={
            "curves": (("model", "target_size", stat, "lo", "hi"), _curve_rows(summary)),
            "protocol": (("target_size", *PROTOCOL_HEADER), list(summary.protocol.rows)),
        },
        key_numbers=_key_numbers(summary),
        reproduced=verdict.reproduced,
        notes=notes,
    )


register(
    Experiment(
        name="tl-target-budget",
        title="Transfer: prediction error vs target budget",
        thesis_ref="Fig 4.5",
        claim="With the amount of synthetic triplets fixed, the average prediction error of the "
        "mixed models decreases as the number of real target triplets increases.",
        config_cls=TargetBudgetConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={
            "target_sizes": (20, 100, 300),
            "synthetic_budget": 2000,
            "test_size": 5000,
            "transition_epochs": 3,
            "disc_pretrain_epochs": 2,
            "disc_adversarial_epochs": 1,
            "autoencoder_epochs": 1,
            "adversarial_iterations": 2,
        },
        default_seeds=5,
        quick_seeds=2,
    )
)
