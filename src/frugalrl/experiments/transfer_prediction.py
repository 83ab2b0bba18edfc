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
from frugalrl.experiments.base import Experiment, Outcome, Unit, UnitContext, UnitResult, register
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


def _aggregate(config: PredictionConfig, results: Mapping[str, UnitResult]) -> Outcome:
    runs = list(results.values())
    labels: list[str] = list(runs[0]["labels"])
    pooled = {
        lab: np.concatenate([np.asarray(r["errors"])[i] for r in runs]).astype(np.float64)
        for i, lab in enumerate(labels)
    }
    medians = {lab: float(np.mean(v)) for lab, v in _seed_medians(results).items()}
    summaries = {lab: error_summary(v) for lab, v in pooled.items()}
    models = prediction_models(config)
    model_names = [m[0] for m in models]
    L = config.small_target
    persistence = medians["persistence"]
    linear_small = medians[f"linear LS ({L})"]
    t_small, t_big = model_label(L), model_label(config.large_target)
    mixed = [m[0] for m in models if m[1] > 0 and m[2] > 0]
    transfer = [m[0] for m in models if m[2] > 0]

    decision = prediction_verdict(
        PredictionStats(
            median_error=medians,
            models=tuple(model_names),
            mixed=tuple(mixed),
            transfer=tuple(transfer),
            small_target=t_small,
            large_target=t_big,
        )
    )
    claim_mixed = decision.checks["mixed_below_target_only"]
    claim_multi = decision.checks["multi_best_transfer"]
    claim_big = decision.checks["large_target_best"]
    best_transfer, best_model = decision.best_transfer, decision.best_model
    reproduced = decision.reproduced

    rows = []
    for lab in labels:
        s = summaries[lab]
        rows.append(
            (
                lab,
                medians[lab],
                s["median"],
                s["q25"],
                s["q75"],
                s["mean"],
                medians[lab] < persistence,
                medians[lab] < linear_small,
            )
        )
    not_beating = [m for m in model_names if medians[m] >= persistence]
    measured = (
        f"median test error (mean over {len(runs)} run(s)): {t_small} {medians[t_small]:.3g}, "
        f"{t_big} {medians[t_big]:.3g}, "
        + ", ".join(f"{m} {medians[m]:.3g}" for m in transfer)
        + f"; persistence {persistence:.3g}, linear LS on the {L} target triplets "
        f"{linear_small:.3g}. Mixed models below {t_small}: {claim_mixed}; best transfer model: "
        f"{best_transfer} ({'multi as claimed' if claim_multi else 'not multi'}); best model "
        f"overall: {best_model}. "
        + (
            f"Not beating persistence: {', '.join(not_beating)}."
            if not_beating
            else "Every model beats persistence."
        )
    )
    groups = {lab: pooled[lab] for lab in model_names}
    groups["persistence"] = pooled["persistence"]
    groups[f"linear LS ({L})"] = pooled[f"linear LS ({L})"]
    groups[f"linear LS ({config.large_target})"] = pooled[f"linear LS ({config.large_target})"]
    figures = {
        "prediction_error": box_figure(
            groups,
            ylabel="‖T(s,a) − s′‖² (normalized)",
            title=f"Fig 4.3: prediction error on {config.test_size} target test triplets",
            log=True,
            reference={"persistence median": persistence},
        )
    }
    suffix = alt_suffix(config)
    delta_labels = [lab for lab in labels if lab.endswith(suffix)]
    if delta_labels:
        pairs: dict[str, np.ndarray] = {}
        for m in model_names:
            pairs[m] = pooled[m]
            pairs[m + suffix] = pooled[m + suffix]
        figures["prediction_error_delta"] = box_figure(
            pairs,
            ylabel="‖T(s,a) − s′‖² (normalized)",
            title="Models predicting s′ (4.30) vs s′ − s (Δ)"
            if not config.predict_delta
            else "Models predicting s′ − s vs s′ (4.30)",
            log=True,
            reference={"persistence median": persistence},
        )
    proto, proto_rows = protocol_table([r["protocol"] for r in runs if "protocol" in r])
    verdicts = _verdicts(config, proto)
    if verdicts:
        measured += (
            " Protocol (median error, mean over runs [95% bootstrap CI]): "
            + "; ".join(f"{TEST_SET_TITLES.get(k, k)}: {v['text']}" for k, v in verdicts.items())
            + "."
        )
    key_numbers: dict[str, object] = {f"median {m}": medians[m] for m in model_names}
    for k, v in verdicts.items():
        key_numbers[f"{k}: transfer helped"] = v["helped"]
        key_numbers[f"{k}: best transfer / best target-only"] = v["ratio"]
    key_numbers["median persistence"] = persistence
    key_numbers[f"median linear LS ({L})"] = linear_small
    for m in delta_labels:
        key_numbers[f"median {m}"] = medians[m]
    notes = (
        f"Errors are ‖T(s,a) − s′‖² on per-domain normalized triplets ({config.normalization}); "
        "medians are per run, then averaged over runs; box plots pool the runs. "
        "A model is reported as beating a reference only if its median is below the "
        "reference's median."
    )
    caveat = settings_note(config)
    if caveat:
        notes = caveat + " " + notes
    per_seed = _seed_medians(results)
    return Outcome(
        results={
            "median_error": medians,
            "median_error_per_run": per_seed,
            "pooled_summary": summaries,
            "claims": {
                "mixed_below_target_only": claim_mixed,
                "multi_best_transfer": claim_multi,
                "large_target_best": claim_big,
            },
            "best_transfer_model": best_transfer,
            "best_model": best_model,
            "beats_persistence": {m: medians[m] < persistence for m in labels},
            "beats_linear_small": {m: medians[m] < linear_small for m in labels},
            "gaan_seconds": [r["gaan_seconds"] for r in runs],
            "final_discriminator_accuracy": [r["final_discriminator_accuracy"] for r in runs],
            "median_text": {m: _mean_text(per_seed[m]) for m in labels},
            "protocol": proto,
            "protocol_verdicts": verdicts,
            "validation_choices": [r.get("validation_choice") for r in runs],
        },
        measured=measured,
        figures=figures,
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
                    f"beats linear LS ({L})",
                ),
                rows,
            ),
            "protocol": (PROTOCOL_HEADER, proto_rows),
        },
        key_numbers=key_numbers,
        reproduced=reproduced,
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
        aggregate=_aggregate,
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
