"""``tl-prediction``: prediction-error distributions of target transition models with and
without GAAN instance transfer (thesis §4.3.2.1, Fig 4.3; SPEC §7-§8).

Per run (one unit per seed): random-exploration datasets of continuous Mountain Car (target pool
of 5 000, test set of 50 000) and of Pendulum and CartPole (5 000 each), normalized per domain;
``T_200`` trained on the first 200 target triplets by (4.30) and used as ``T̂_T`` in Algorithm 3;
one GAAN mapping per source (:func:`frugalrl.transfer.fit_multi_source`); then the models of
Fig 4.3 — ``T_200``, ``T_5000``, ``T_pend^5000``, ``T_cp^5000``, ``T_pend_200^5000``,
``T_cp_200^5000``, ``T_multi_200^10000`` — each evaluated by ``‖T(s, a) − s'‖²`` on the normalized
test set, beside persistence and least-squares references. With ``compare_delta`` every model is
also trained predicting ``s' − s`` (SPEC §6), reported separately.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from frugalrl.config import Rows
from frugalrl.envs.ids import EnvId
from frugalrl.evaluation.plotting import box_figure
from frugalrl.evaluation.stats import seed_ci, seed_ci_label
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
    PROTOCOL_HEADER,
    TEST_SET_TITLES,
    TargetData,
    TransferConfig,
    check_target_sizes,
    class_specs,
    derive_seed,
    error_summary,
    gaan_config,
    mixed_training_set,
    model_errors,
    model_label,
    protocol_table,
    protocol_test_sets,
    reference_errors,
    set_summaries,
    settings_note,
    short_name,
    source_data,
    target_data,
    validation_choice,
)
from frugalrl.experiments.verdicts import Verdict

if TYPE_CHECKING:
    from frugalrl.models.predictors import Predictor

__all__ = [
    "PredictionConfig",
    "PredictionStats",
    "PredictionVerdict",
    "alt_suffix",
    "prediction_models",
    "prediction_verdict",
    "protocol_groups",
]


@dataclass(frozen=True)
class PredictionConfig(TransferConfig):
    """Settings of Fig 4.3 (defaults: the thesis's; see :class:`TransferConfig` for the rest)."""

    sources: tuple[EnvId, ...] = ("Pendulum-v1", "CartPole-v1")
    """Source domains (the thesis's inverted pendulum and cart-pole)."""
    small_target: Rows = 200
    """Target triplets of the low-data models and of the GAAN fit (``T_200``)."""
    large_target: Rows = 5000
    """Target triplets of the benchmark model ``T_5000``."""
    compare_delta: bool = True
    """Also train every model predicting ``s' − s`` and report it beside the ``s'`` models."""

    def __post_init__(self) -> None:
        super().__post_init__()
        check_target_sizes("small_target", [self.small_target], self.target_pool_size)
        check_target_sizes("large_target", [self.large_target], self.target_pool_size)
        if not self.sources:
            from frugalrl.errors import ConfigError

            raise ConfigError("sources must name at least one source env")


def prediction_models(config: PredictionConfig) -> list[tuple[str, int, int, tuple[int, ...]]]:
    """The models of Fig 4.3 as ``(label, n_target, n_synthetic_per_source, source indices)``."""
    L, big, S = config.small_target, config.large_target, config.source_size
    names = [short_name(e) for e in config.sources]
    out: list[tuple[str, int, int, tuple[int, ...]]] = [
        (model_label(L), L, 0, ()),
        (model_label(big), big, 0, ()),
    ]
    out += [(model_label(0, S, n), 0, S, (i,)) for i, n in enumerate(names)]
    out += [(model_label(L, S, n), L, S, (i,)) for i, n in enumerate(names)]
    if len(names) > 1:
        out.append((model_label(L, S * len(names), "multi"), L, S, tuple(range(len(names)))))
    return out


def alt_suffix(config: PredictionConfig) -> str:
    """Label suffix of the models of the other parametrization (``compare_delta``)."""
    return " (s′)" if config.predict_delta else " (Δ)"


def _units(config: PredictionConfig, seeds: Sequence[int]) -> list[Unit]:
    return [Unit(key=f"seed={s}", seed=s) for s in seeds]


def _run_unit(config: PredictionConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    # torch and stable-baselines3 load when a unit runs, not on `frugalrl list`
    from frugalrl.models.training import fit_transition_model
    from frugalrl.transfer.train import fit_multi_source

    seed = unit.seed
    tgt = target_data(config, seed)
    sources = [source_data(config, env, seed) for env in config.sources]
    gcfg = gaan_config(config)
    L = config.small_target
    d_t = tgt.pool[:L]
    t_small, _ = fit_transition_model(d_t, gcfg.transition, seed=derive_seed(seed, "model", L))
    fits = fit_multi_source(
        sources,
        d_t,
        gcfg,
        seed=derive_seed(seed, "gaan", L),
        transition_model=t_small,
        progress=ctx.progress,
    )
    synthetic = [f.mapping.to_target(src) for f, src in zip(fits, sources, strict=True)]

    labels: list[str] = []
    errors: list[np.ndarray] = []
    fitted: dict[str, Predictor] = {}
    variants = [(config.predict_delta, "")]
    if config.compare_delta:
        variants.append((not config.predict_delta, alt_suffix(config)))
    for delta, suffix in variants:
        t_cfg = replace(gcfg.transition, predict_delta=delta)
        for label, n_t, n_s, idx in prediction_models(config):
            if label == model_label(L) and not suffix:
                model = t_small  # T_200 is T̂_T of Algorithm 3
            else:
                train = mixed_training_set(tgt.pool, n_t, [synthetic[i] for i in idx], n_s)
                model, _ = fit_transition_model(
                    train, t_cfg, seed=derive_seed(seed, "model", n_t if not idx else label)
                )
            labels.append(label + suffix)
            errors.append(model_errors(model, tgt.test))
            fitted[label + suffix] = model
    refs_small = reference_errors(d_t, tgt.test)
    refs_big = reference_errors(tgt.pool[: config.large_target], tgt.test)
    labels += ["persistence", f"linear LS ({L})", f"linear LS ({config.large_target})"]
    errors += [refs_small["persistence"], refs_small["linear"], refs_big["linear"]]
    protocol, choice, val_table = _protocol(config, seed, tgt, fitted)
    return {
        "labels": labels,
        "errors": np.vstack(errors).astype(np.float32),
        "protocol": protocol,
        "validation_choice": choice,
        "validation_table": val_table,
        "gaan_seconds": [float(sum(f.history.seconds.values())) for f in fits],
        "final_discriminator_accuracy": [
            float(f.history.discriminator_accuracy[-1])
            if len(f.history.discriminator_accuracy)
            else None
            for f in fits
        ],
    }


def _protocol(
    config: PredictionConfig, seed: int, tgt: TargetData, fitted: Mapping[str, Predictor]
) -> tuple[dict[str, dict[str, dict[str, float]]], str, dict[str, dict[str, float]]]:
    """Every model of Fig 4.3 plus the other target-only classes, the validation-chosen
    target-only model and the references, on the three test sets."""
    from frugalrl.models.predictors import PersistencePredictor, fit_linear_model
    from frugalrl.models.target_models import fit_predictor

    L, big = config.small_target, config.large_target
    d_t = tgt.pool[:L]
    models: dict[str, Predictor] = {
        "persistence": PersistencePredictor(),
        "linear LS": fit_linear_model(d_t),
        f"linear LS ({big})": fit_linear_model(tgt.pool[:big]),
    }
    specs = class_specs(config)
    for cls in ("linear_residual", "ensemble"):
        models[f"T_{L} [{cls}]"] = fit_predictor(
            specs[cls],
            d_t,
            seed=derive_seed(seed, "class", cls, L),
            normalizer=tgt.normalizer,
            train_is_normalized=True,
        ).normalized()
    choice, chosen, val_table = validation_choice(
        config, d_t, tgt.normalizer, derive_seed(seed, "validation", L)
    )
    models[f"T_{L} [chosen on validation]"] = chosen
    models.update(fitted)
    return set_summaries(models, protocol_test_sets(config, seed, tgt)), choice, val_table


def protocol_groups(config: PredictionConfig) -> tuple[list[str], list[str]]:
    """(target-only labels at ``small_target``, transfer labels) of the protocol tables."""
    L = config.small_target
    suffixes = [""] + ([alt_suffix(config)] if config.compare_delta else [])
    models = prediction_models(config)
    only = [model_label(L) + sfx for sfx in suffixes]
    only += ["linear LS", f"T_{L} [linear_residual]", f"T_{L} [ensemble]"]
    only.append(f"T_{L} [chosen on validation]")
    trans = [m[0] + sfx for m in models if m[1] > 0 and m[2] > 0 for sfx in suffixes]
    return only, trans


def _verdicts(
    config: PredictionConfig, proto: Mapping[str, Mapping[str, Mapping[str, object]]]
) -> dict[str, dict[str, object]]:
    from frugalrl.experiments.transfer_common import transfer_verdict

    only, trans = protocol_groups(config)
    out: dict[str, dict[str, object]] = {}
    for name, table in proto.items():
        if any(m in table for m in trans):
            out[name] = transfer_verdict(table, only, trans)
    return out


def _seed_medians(results: Mapping[str, UnitResult]) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {}
    for r in results.values():
        for label, err in zip(r["labels"], np.asarray(r["errors"]), strict=True):
            out.setdefault(label, []).append(float(np.median(err)))
    return out


def _mean_text(values: Sequence[float]) -> str:
    if len(values) < 2:
        return f"{values[0]:.3g}"
    m, lo, hi = seed_ci(values)
    return f"{m:.3g} ({seed_ci_label(len(values))} {lo:.3g}-{hi:.3g})"


@dataclass(frozen=True)
class PredictionStats:
    """What :func:`prediction_verdict` uses."""

    median_error: Mapping[str, float]
    """Model label → its median test error, averaged over the seeds."""
    models: tuple[str, ...]
    """The generative models compared (target-only and transfer)."""
    mixed: tuple[str, ...]
    """The transfer models trained on source and target data (``T_pend``, ``T_cp``,
    ``T_multi``), in order; the first one starting with ``T_multi`` is the multi-source one."""
    transfer: tuple[str, ...]
    """The models that use source data."""
    small_target: str
    """The small target-only model (``T_300``)."""
    large_target: str
    """The large target-only model (``T_5000``)."""


@dataclass(frozen=True)
class PredictionVerdict(Verdict):
    """A :class:`Verdict` with the two winners the rule names."""

    best_transfer: str = ""
    """The transfer model with the lowest median error."""
    best_model: str = ""
    """The model with the lowest median error."""


def prediction_verdict(stats: PredictionStats) -> PredictionVerdict:
    """Whether Fig 4.3's claim (thesis §4.3.2.1) holds: every mixed model predicts better than the
    small target-only model, the multi-source model is the best transfer model, and the large
    target-only model is the best overall.

    Rule: reproduced iff every mixed model's median error is strictly below ``T_300``'s, a
    ``T_multi`` model exists and is the transfer model of lowest median error (ties: the first
    in order), and the model of lowest median error is ``T_5000``; otherwise not reproduced.
    """
    med = stats.median_error
    multi = [m for m in stats.mixed if m.startswith("T_multi")]
    claim_mixed = all(med[m] < med[stats.small_target] for m in stats.mixed)
    best_transfer = min(stats.transfer, key=lambda m: med[m])
    claim_multi = bool(multi) and best_transfer == multi[0]
    best_model = min(stats.models, key=lambda m: med[m])
    claim_big = best_model == stats.large_target
    return PredictionVerdict(
        reproduced=claim_mixed and claim_multi and claim_big,
        reason=f"mixed below {stats.small_target}: {claim_mixed}; best transfer model "
        f"{best_transfer}; best model {best_model}",
        checks={
            "mixed_below_target_only": claim_mixed,
            "multi_best_transfer": claim_multi,
            "large_target_best": claim_big,
        },
        best_transfer=best_transfer,
        best_model=best_model,
    )


@dataclass(frozen=True)
class PredictionSummary:
    """What :func:`summarize` computes from the unit results: the statistics the verdict and the
    rendering use."""

    n_runs: int
    """Number of runs (units)."""
    labels: tuple[str, ...]
    """Every model and reference label, in the units' order."""
    pooled: Mapping[str, np.ndarray]
    """Label → the per-sample test errors of all runs, concatenated."""
    median_error: Mapping[str, float]
    """Label → its per-run median test error, averaged over runs."""
    median_error_per_run: Mapping[str, list[float]]
    """Label → its median test error in each run."""
    pooled_summary: Mapping[str, dict[str, float]]
    """Label → summary statistics of its pooled errors."""
    models: tuple[str, ...]
    """The generative models of Fig 4.3 (target-only and transfer), in order."""
    mixed: tuple[str, ...]
    """The transfer models trained on source and target data, in order."""
    transfer: tuple[str, ...]
    """The models that use source data, in order."""
    small_target: str
    """Label of the small target-only model (``T_200``)."""
    large_target: str
    """Label of the large target-only model (``T_5000``)."""
    linear_small: str
    """Label of least squares on the ``small_target`` triplets."""
    linear_large: str
    """Label of least squares on the ``large_target`` triplets."""
    delta_labels: tuple[str, ...]
    """Labels of the models of the other parametrization (``compare_delta``; may be empty)."""
    protocol: Mapping[str, dict[str, dict[str, float]]]
    """Test set → model → the protocol statistics over runs."""
    protocol_rows: Sequence[tuple[object, ...]]
    """The rows of the protocol table."""
    protocol_verdicts: Mapping[str, dict[str, object]]
    """Test set → :func:`transfer_verdict` of the target-only against the transfer models."""
    gaan_seconds: Sequence[object]
    """Per run: GAAN fit seconds per source."""
    final_discriminator_accuracy: Sequence[object]
    """Per run: final discriminator accuracy per source."""
    validation_choices: Sequence[object]
    """Per run: the target-only class chosen on validation."""

    def verdict_stats(self) -> PredictionStats:
        """The numbers :func:`prediction_verdict` decides on."""
        return PredictionStats(
            median_error=self.median_error,
            models=self.models,
            mixed=self.mixed,
            transfer=self.transfer,
            small_target=self.small_target,
            large_target=self.large_target,
        )


def summarize(config: PredictionConfig, results: Mapping[str, UnitResult]) -> PredictionSummary:
    """Pooled errors and per-run medians per model, the protocol tables and their verdicts."""
    runs = list(results.values())
    labels: list[str] = list(runs[0]["labels"])
    pooled = {
        lab: np.concatenate([np.asarray(r["errors"])[i] for r in runs]).astype(np.float64)
        for i, lab in enumerate(labels)
    }
    per_seed = _seed_medians(results)
    models = prediction_models(config)
    L = config.small_target
    suffix = alt_suffix(config)
    proto, proto_rows = protocol_table([r["protocol"] for r in runs if "protocol" in r])
    return PredictionSummary(
        n_runs=len(runs),
        labels=tuple(labels),
        pooled=pooled,
        median_error={lab: float(np.mean(v)) for lab, v in per_seed.items()},
        median_error_per_run=per_seed,
        pooled_summary={lab: error_summary(v) for lab, v in pooled.items()},
        models=tuple(m[0] for m in models),
        mixed=tuple(m[0] for m in models if m[1] > 0 and m[2] > 0),
        transfer=tuple(m[0] for m in models if m[2] > 0),
        small_target=model_label(L),
        large_target=model_label(config.large_target),
        linear_small=f"linear LS ({L})",
        linear_large=f"linear LS ({config.large_target})",
        delta_labels=tuple(lab for lab in labels if lab.endswith(suffix)),
        protocol=proto,
        protocol_rows=proto_rows,
        protocol_verdicts=_verdicts(config, proto),
        gaan_seconds=[r["gaan_seconds"] for r in runs],
        final_discriminator_accuracy=[r["final_discriminator_accuracy"] for r in runs],
        validation_choices=[r.get("validation_choice") for r in runs],
    )


def decide(config: PredictionConfig, summary: PredictionSummary) -> PredictionVerdict:
    """:func:`prediction_verdict` on the summary's numbers."""
    return prediction_verdict(summary.verdict_stats())


_MEASURED = (
    "median test error (mean over {n_runs} run(s)): {t_small} {med_small}, {t_big} {med_big}, "
    "{transfer_errors}; persistence {persistence}, linear LS on the {L} target triplets "
    "{linear_small}. Mixed models below {t_small}: {claim_mixed}; best transfer model: "
    "{best_transfer} ({multi}); best model overall: {best_model}. {persistence_sentence}"
)
"""The measured prose; :func:`render` fills it."""

_MEASURED_PROTOCOL = " Protocol (median error, mean over runs [95% bootstrap CI]): {cells}."
"""Appended to the measured prose when the protocol has verdicts."""

_PROTOCOL_CELL = "{title}: {text}"
"""One test set's protocol verdict in the measured prose."""

_NOTES = (
    "Errors are ‖T(s,a) − s′‖² on per-domain normalized triplets ({normalization}); "
    "medians are per run, then averaged over runs; box plots pool the runs. "
    "A model is reported as beating a reference only if its median is below the "
    "reference's median."
)

_ERROR_LABEL = "‖T(s,a) − s′‖² (normalized)"


def _figures(config: PredictionConfig, summary: PredictionSummary) -> dict[str, object]:
    """Fig 4.3's box plot, and the s′ vs Δ box plot when both parametrizations were trained."""
    pooled = summary.pooled
    persistence = summary.median_error["persistence"]
    groups = {lab: pooled[lab] for lab in summary.models}
    for ref in ("persistence", summary.linear_small, summary.linear_large):
        groups[ref] = pooled[ref]
    figures: dict[str, object] = {
        "prediction_error": box_figure(
            groups,
            ylabel=_ERROR_LABEL,
            title=f"Fig 4.3: prediction error on {config.test_size} target test triplets",
            log=True,
            reference={"persistence median": persistence},
        )
    }
    if summary.delta_labels:
        suffix = alt_suffix(config)
        pairs: dict[str, np.ndarray] = {}
        for m in summary.models:
            pairs[m] = pooled[m]
            pairs[m + suffix] = pooled[m + suffix]
        figures["prediction_error_delta"] = box_figure(
            pairs,
            ylabel=_ERROR_LABEL,
            title="Models predicting s′ (4.30) vs s′ − s (Δ)"
            if not config.predict_delta
            else "Models predicting s′ − s vs s′ (4.30)",
            log=True,
            reference={"persistence median": persistence},
        )
    return figures


def _error_rows(summary: PredictionSummary) -> list[tuple[object, ...]]:
    """One row per label of the errors table."""
    med = summary.median_error
    persistence, linear_small = med["persistence"], med[summary.linear_small]
    rows: list[tuple[object, ...]] = []
    for lab in summary.labels:
        s = summary.pooled_summary[lab]
        rows.append(
            (
                lab,
                med[lab],
                s["median"],
                s["q25"],
                s["q75"],
                s["mean"],
                med[lab] < persistence,
                med[lab] < linear_small,
            )
        )
    return rows


def _persistence_sentence(summary: PredictionSummary) -> str:
    """Which generative models do not beat persistence, or that every one does."""
    med = summary.median_error
    not_beating = [m for m in summary.models if med[m] >= med["persistence"]]
    if not_beating:
        return f"Not beating persistence: {', '.join(not_beating)}."
    return "Every model beats persistence."


def _measured(
    config: PredictionConfig, summary: PredictionSummary, verdict: PredictionVerdict
) -> str:
    """The measured prose: the medians, the three claims and the protocol verdicts."""
    med = summary.median_error
    measured = _MEASURED.format(
        n_runs=summary.n_runs,
        t_small=summary.small_target,
        med_small=f"{med[summary.small_target]:.3g}",
        t_big=summary.large_target,
        med_big=f"{med[summary.large_target]:.3g}",
        transfer_errors=", ".join(f"{m} {med[m]:.3g}" for m in summary.transfer),
        persistence=f"{med['persistence']:.3g}",
        L=config.small_target,
        linear_small=f"{med[summary.linear_small]:.3g}",
        claim_mixed=verdict.checks["mixed_below_target_only"],
        best_transfer=verdict.best_transfer,
        multi="multi as claimed" if verdict.checks["multi_best_transfer"] else "not multi",
        best_model=verdict.best_model,
        persistence_sentence=_persistence_sentence(summary),
    )
    if summary.protocol_verdicts:
        measured += _MEASURED_PROTOCOL.format(
            cells="; ".join(
                _PROTOCOL_CELL.format(title=TEST_SET_TITLES.get(k, k), text=v["text"])
                for k, v in summary.protocol_verdicts.items()
            )
        )
    return measured


def _key_numbers(summary: PredictionSummary) -> dict[str, object]:
    """Medians of the models, protocol verdicts, references and the other parametrization."""
    med = summary.median_error
    key_numbers: dict[str, object] = {f"median {m}": med[m] for m in summary.models}
    for k, v in summary.protocol_verdicts.items():
        key_numbers[f"{k}: transfer helped"] = v["helped"]
        key_numbers[f"{k}: best transfer / best target-only"] = v["ratio"]
    key_numbers["median persistence"] = med["persistence"]
    key_numbers[f"median {summary.linear_small}"] = med[summary.linear_small]
    for m in summary.delta_labels:
        key_numbers[f"median {m}"] = med[m]
    return key_numbers


def render(
    config: PredictionConfig, summary: PredictionSummary, verdict: PredictionVerdict
) -> Outcome:
    """Fig 4.3's box plots, the error and protocol tables, key numbers and the measured prose."""
    med = summary.median_error
    persistence, linear_small = med["persistence"], med[summary.linear_small]
    notes = _NOTES.format(normalization=config.normalization)
    caveat = settings_note(config)
    if caveat:
        notes = caveat + " " + notes
    return Outcome(
        results={
            "median_error": dict(med),
            "median_error_per_run": dict(summary.median_error_per_run),
            "pooled_summary": dict(summary.pooled_summary),
            "claims": {
                "mixed_below_target_only": verdict.checks["mixed_below_target_only"],
                "multi_best_transfer": verdict.checks["multi_best_transfer"],
                "large_target_best": verdict.checks["large_target_best"],
            },
            "best_transfer_model": verdict.best_transfer,
            "best_model": verdict.best_model,
            "beats_persistence": {m: med[m] < persistence for m in summary.labels},
            "beats_linear_small": {m: med[m] < linear_small for m in summary.labels},
            "gaan_seconds": list(summary.gaan_seconds),
            "final_discriminator_accuracy": list(summary.final_discriminator_accuracy),
            "median_text": {m: _mean_text(summary.median_error_per_run[m]) for m in summary.labels},
            "protocol": dict(summary.protocol),
            "protocol_verdicts": dict(summary.protocol_verdicts),
            "validation_choices": list(summary.validation_choices),
        },
        measured=_measured(config, summary, verdict),
        figures=_figures(config, summary),
        tables={
            "errors": (
                (
                    "model",
                    "median (mean over runs)",
                    "pooled median",
                    "pooled q25",
                    "pooled q75",
                    "pooled mean",
                    "beats persistence",
                    f"beats {summary.linear_small}",
                ),
                _error_rows(summary),
            ),
            "protocol": (PROTOCOL_HEADER, list(summary.protocol_rows)),
        },
        key_numbers=_key_numbers(summary),
        reproduced=verdict.reproduced,
        notes=notes,
    )


register(
    Experiment(
        name="tl-prediction",
        title="Transfer: prediction error of target transition models",
        thesis_ref="Fig 4.3",
        claim="Models trained on target and synthetic (GAAN-mapped) triplets have a lower "
        "median prediction error than T_200 trained on the 200 target triplets alone; "
        "T_multi_200^10000 (both sources) is the best transfer model; T_5000 is best overall.",
        config_cls=PredictionConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={
            "test_size": 5000,
            "transition_epochs": 5,
            "disc_pretrain_epochs": 2,
            "disc_adversarial_epochs": 2,
            "autoencoder_epochs": 2,
            "adversarial_iterations": 2,
        },
        default_seeds=5,
        quick_seeds=1,
    )
)
