"""``tl-mappings``: do dynamics-consistent inter-task mappings make transfer pay off? (issue 8;
thesis §4.3.2.1 protocol; SPEC §6-§8).

Per run seed, target budget ``L`` and source domain, each mapping of :data:`DEFAULT_MAPPINGS` is
fitted from the source's 5 000 normalized random-exploration triplets to the first ``L`` target
triplets (continuous Mountain Car), with ``T_L`` (the target-only model) as ``T̂_T``
(:func:`frugalrl.transfer.structured.fit_mapping`); the target model ``T_src_L^5000`` is trained on
the pool of the ``L`` target and the mapped triplets. Beside it, on the same two test sets — the
thesis's random exploration and states uniform over Mountain Car's box
(:func:`frugalrl.models.testsets.uniform_box_triplets`) — stand ``T_L``, ``T_5000``, linear
least squares on the ``L`` target triplets and persistence. All models are of one class (the
branched MLP of Fig 4.2, predicting ``s' − s`` by default). Coverage of each pool is measured as
the share of uniform-box test states with a training state within the target data's own typical
neighbour distance.

A mapping spec is ``kind`` or ``kind+support`` / ``kind+dynamics`` / ``kind+support+dynamics``:
``support`` weights the model-consistency term by the target data's support, ``dynamics`` gives the
discriminator ``(a, s' − s)`` instead of the triplet (see :mod:`frugalrl.transfer.structured`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from frugalrl.config import Epochs, Iterations, Rows
from frugalrl.envs.ids import EnvId
from frugalrl.errors import ConfigError
from frugalrl.evaluation.stats import seed_ci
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
    source_data,
    target_data,
)
from frugalrl.experiments.verdicts import Verdict

__all__ = [
    "AIM_RATIO",
    "DEFAULT_MAPPINGS",
    "MappingsConfig",
    "MappingsStats",
    "MappingsVerdict",
    "mappings_verdict",
    "parse_mapping_spec",
]

DEFAULT_MAPPINGS: tuple[str, ...] = (
    "thesis",
    "gw",
    "affine-diag",
    "affine",
    "mlp",
    "affine+support",
    "affine+dynamics",
    "affine+support+dynamics",
    "mlp+support+dynamics",
)
"""Every kind of :func:`~frugalrl.transfer.structured.fit_mapping`, and the coverage variants."""

_KINDS = ("thesis", "affine-diag", "affine", "mlp", "gw")


def parse_mapping_spec(spec: str) -> tuple[str, bool, bool]:
    """``"affine+support+dynamics"`` → ``("affine", True, True)``: kind, support-weighted λ_T,
    discriminator on dynamics."""
    parts = spec.split("+")
    kind, flags = parts[0], set(parts[1:])
    if kind not in _KINDS or not flags <= {"support", "dynamics"} or len(flags) != len(parts) - 1:
        raise ConfigError(
            f"mapping spec {spec!r}: expected one of {list(_KINDS)} optionally followed by "
            "'+support' and/or '+dynamics'"
        )
    if flags and kind in ("thesis", "gw"):
        raise ConfigError(f"mapping spec {spec!r}: +support/+dynamics apply to structured maps")
    return kind, "support" in flags, "dynamics" in flags


@dataclass(frozen=True)
class MappingsConfig(TransferConfig):
    """Settings of ``tl-mappings`` (see :class:`TransferConfig` for the shared ones)."""

    sources: tuple[EnvId, ...] = ("Pendulum-v1", "CartPole-v1")
    """Source domains."""
    target_sizes: tuple[Rows, ...] = (100, 200)
    """Target budgets ``L`` (the issue's aim is judged at 100 and 200)."""
    large_target: Rows = 5000
    """Target triplets of the oracle ``T_5000``."""
    mappings: tuple[str, ...] = DEFAULT_MAPPINGS
    """Mapping specs (:func:`parse_mapping_spec`)."""
    predict_delta: bool = True
    """Every model predicts ``s' − s`` (the issue's measurements; (4.30) predicts ``s'``)."""
    box_test_size: Rows = 50_000
    """Triplets of the uniform-box test set."""
    mapping_epochs: Epochs = 10
    """Epochs of structured-map training per adversarial iteration."""
    mapping_iterations: Iterations = 8
    """Adversarial iterations of the structured maps."""
    mapping_disc_epochs: Epochs = 18
    """Discriminator epochs per iteration for the structured maps (Table 4.2: 18)."""
    gw_points: Rows = 400
    """Source (and at most target) rows in the GW coupling."""

    def __post_init__(self) -> None:
        super().__post_init__()
        check_target_sizes("target_sizes", list(self.target_sizes), self.target_pool_size)
        check_target_sizes("large_target", [self.large_target], self.target_pool_size)
        if not self.sources:
            raise ConfigError("sources must name at least one source env")
        if not self.mappings:
            raise ConfigError("mappings must list at least one mapping spec")
        for spec in self.mappings:
            parse_mapping_spec(spec)
        for name in ("box_test_size", "gw_points"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 2:
                raise ConfigError(f"{name} must be an integer >= 2, got {v!r}")
        for name in ("mapping_epochs", "mapping_iterations", "mapping_disc_epochs"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise ConfigError(f"{name} must be an integer >= 0, got {v!r}")


def _safe(spec: str) -> str:
    return spec.replace("+", "_")


def _units(config: MappingsConfig, seeds: Sequence[int]) -> list[Unit]:
    out: list[Unit] = []
    for s in seeds:
        out.append(Unit(key=f"seed={s}/baselines", seed=s, params={"what": "baselines"}))
        for L in config.target_sizes:
            for env in config.sources:
                for spec in config.mappings:
                    out.append(
                        Unit(
                            key=f"seed={s}/L={L}/src={short_name(env)}/map={_safe(spec)}",
                            seed=s,
                            params={"what": "mapping", "L": L, "source": env, "spec": spec},
                        )
                    )
    return out


def _box_test(config: MappingsConfig, seed: int, normalizer: Any) -> Any:
    from frugalrl.models.testsets import uniform_box_triplets

    rng = np.random.default_rng(derive_seed(seed, "box-test", config.target_env))
    raw = uniform_box_triplets(config.box_test_size, rng=rng, env_id=config.target_env)
    return normalizer.transform(raw)


def _coverage(train_obs: np.ndarray, test_obs: np.ndarray, radius: float) -> float:
    """Share of test states with a training state within ``radius`` (KD-tree)."""
    from scipy.spatial import cKDTree

    d, _ = cKDTree(train_obs).query(test_obs, k=1)
    return float(np.mean(d <= radius))


def _radius(obs: np.ndarray) -> float:
    """Median nearest-neighbour distance among the target states (their own density)."""
    from scipy.spatial import cKDTree

    d, _ = cKDTree(obs).query(obs, k=2)
    return float(np.median(d[:, 1]))


def _structured_config(config: MappingsConfig, support: bool, dynamics: bool) -> Any:
    from frugalrl.models.config import TrainSettings
    from frugalrl.transfer.gw import GWConfig
    from frugalrl.transfer.structured import StructuredMappingConfig

    base = StructuredMappingConfig()
    return replace(
        base,
        mapping=TrainSettings(
            lr=base.mapping.lr, batch_size=base.mapping.batch_size, epochs=config.mapping_epochs
        ),
        adversarial_iterations=config.mapping_iterations,
        discriminator_pretrain=replace(
            base.discriminator_pretrain, epochs=config.disc_pretrain_epochs
        ),
        discriminator_adversarial=replace(
            base.discriminator_adversarial, epochs=config.mapping_disc_epochs
        ),
        gw=GWConfig(max_source_points=config.gw_points, max_target_points=config.gw_points),
        support_weighting="knn" if support else "none",
        discriminator_input="dynamics" if dynamics else "triplet",
        loss_reduction=config.loss_reduction,
    )


def _run_unit(config: MappingsConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    from frugalrl.models.training import fit_transition_model
    from frugalrl.transfer.structured import MappingConfig, fit_mapping

    seed = unit.seed
    tgt = target_data(config, seed)
    box = _box_test(config, seed, tgt.normalizer)
    gcfg = gaan_config(config)
    tests = {"random": tgt.test, "box": box}

    def medians(model: Any) -> dict[str, float]:
        return {k: float(np.median(model_errors(model, t))) for k, t in tests.items()}

    def t_only(n: int) -> Any:
        model, _ = fit_transition_model(
            tgt.pool[:n], gcfg.transition, seed=derive_seed(seed, "model", n)
        )
        return model

    if unit.params["what"] == "baselines":
        out: dict[str, Any] = {"models": {}, "coverage": {}}
        radius = _radius(tgt.pool[: max(config.target_sizes)].obs)
        for n in (*config.target_sizes, config.large_target):
            out["models"][f"T_{n}"] = medians(t_only(n))
        for n in config.target_sizes:
            refs = {k: reference_errors(tgt.pool[:n], t) for k, t in tests.items()}
            out["models"][f"linear LS ({n})"] = {
                k: float(np.median(r["linear"])) for k, r in refs.items()
            }
            out["models"]["persistence"] = {
                k: float(np.median(r["persistence"])) for k, r in refs.items()
            }
            out["coverage"][f"D_T ({n})"] = _coverage(tgt.pool[:n].obs, box.obs, radius)
        out["radius"] = radius
        return out

    L, env, spec = int(unit.params["L"]), str(unit.params["source"]), str(unit.params["spec"])
    kind, support, dynamics = parse_mapping_spec(spec)
    src = source_data(config, env, seed)
    d_t = tgt.pool[:L]
    t_small = t_only(L)
    mcfg = MappingConfig(gaan=gcfg, structured=_structured_config(config, support, dynamics))
    rng = np.random.default_rng(derive_seed(seed, "mapping", L, env, spec))
    fit = fit_mapping(kind, src, d_t, mcfg, rng, transition_model=t_small)  # type: ignore[arg-type]
    synthetic = fit.to_target(src)
    train = mixed_training_set(tgt.pool, L, [synthetic], config.source_size)
    model, _ = fit_transition_model(
        train, gcfg.transition, seed=derive_seed(seed, "model", L, env, spec)
    )
    radius = _radius(tgt.pool[: max(config.target_sizes)].obs)
    h = fit.history
    return {
        "errors": medians(model),
        "coverage": _coverage(train.obs, box.obs, radius),
        "mapped_obs_low": synthetic.obs.min(axis=0).tolist(),
        "mapped_obs_high": synthetic.obs.max(axis=0).tolist(),
        "target_obs_low": d_t.obs.min(axis=0).tolist(),
        "target_obs_high": d_t.obs.max(axis=0).tolist(),
        "discriminator_accuracy_before": np.nan_to_num(
            np.asarray(h.discriminator_accuracy_before), nan=-1.0
        ).tolist(),
        "discriminator_accuracy": np.nan_to_num(
            np.asarray(h.discriminator_accuracy), nan=-1.0
        ).tolist(),
        "seconds": fit.seconds,
    }


def _stat(values: Sequence[float]) -> tuple[float, float, float]:
    v = np.asarray(values, dtype=np.float64)
    m, lo, hi = seed_ci(v)
    if lo is None or hi is None:
        return m, float("nan"), float("nan")
    return m, lo, hi


def _fmt(stat: tuple[float, float, float]) -> str:
    m, lo, hi = stat
    return f"{m:.3g}" if np.isnan(lo) else f"{m:.3g} [{lo:.3g}, {hi:.3g}]"


AIM_RATIO = 0.5
"""The aim of issue 8: the chosen mapping's uniform-box error at most this times ``T_L``'s."""


@dataclass(frozen=True)
class MappingsStats:
    """What :func:`mappings_verdict` uses: median errors (mean over seeds of per-seed medians)
    per target size L."""

    target_only_box: Mapping[int, float]
    """L → the target-only ``T_L``'s uniform-box median error."""
    pool_random: Mapping[int, Mapping[str, float]]
    """L → pooled model (source × mapping) → its random-exploration median error, in order."""
    pool_box: Mapping[int, Mapping[str, float]]
    """L → pooled model → its uniform-box median error (same models and order)."""


@dataclass(frozen=True)
class MappingsVerdict(Verdict):
    """A :class:`Verdict` with the per-L choices and aims."""

    chosen: Mapping[int, str] = field(default_factory=dict)
    """L → the mapping of record: lowest random-exploration median (first on ties)."""
    oracle: Mapping[int, str] = field(default_factory=dict)
    """L → the uniform box's own argmin (an optimistic oracle choice)."""
    aim_met_per_size: Mapping[int, bool] = field(default_factory=dict)
    """L → the chosen mapping's box median is at most :data:`AIM_RATIO` × ``T_L``'s."""
    oracle_aim_met_per_size: Mapping[int, bool] = field(default_factory=dict)
    """L → the same for the oracle choice."""


def mappings_verdict(stats: MappingsStats) -> MappingsVerdict:
    """Issue 8's aim on the thesis §4.3.2.1 protocol (Fig 4.3): a dynamics-consistent mapping
    makes the pooled model at most 0.5× the error of the target-only ``T_L`` on the uniform box.

    Rule: per L, the mapping of record is chosen on the random-exploration set (never on the
    box, which only scores it); the aim is met at L iff its box median ≤ ``AIM_RATIO`` ×
    ``T_L``'s. ``aim_met`` iff the aim is met at every L; ``checks["beats_target_only"]``
    iff the chosen mapping is strictly below ``T_L`` at some L. ``reproduced`` is None: the
    thesis does not make this claim.
    """
    chosen: dict[int, str] = {}
    oracle: dict[int, str] = {}
    aim_met: dict[int, bool] = {}
    oracle_aim_met: dict[int, bool] = {}
    beats = False
    for L, t_l in stats.target_only_box.items():
        rnd, box = stats.pool_random[L], stats.pool_box[L]
        chosen[L] = min(rnd, key=lambda k: rnd[k])
        oracle[L] = min(box, key=lambda k: box[k])
        aim_met[L] = bool(box[chosen[L]] <= AIM_RATIO * t_l)
        oracle_aim_met[L] = bool(box[oracle[L]] <= AIM_RATIO * t_l)
        beats = beats or box[chosen[L]] < t_l
    return MappingsVerdict(
        reproduced=None,
        aim_met=all(aim_met.values()),
        reason=f"aim ≤ {AIM_RATIO:g}× T_L met at {sum(aim_met.values())}/{len(aim_met)} sizes",
        checks={"beats_target_only": bool(beats)},
        chosen=chosen,
        oracle=oracle,
        aim_met_per_size=aim_met,
        oracle_aim_met_per_size=oracle_aim_met,
    )


Stat = tuple[float, float, float]
"""(mean over seeds of per-seed medians, 95 % bootstrap CI low, high); NaN bounds with one
seed."""


@dataclass(frozen=True)
class MappingsSummary:
    """What :func:`summarize` computes from the unit results: the statistics the verdict and the
    rendering use."""

    seeds: list[int]
    """The run seeds, increasing."""
    target_sizes: tuple[int, ...]
    """The target budgets L (the config's)."""
    reference_models: tuple[str, ...]
    """The models of the baselines units (``T_L``, ``T_5000``, linear LS, persistence), in
    their order."""
    pools_by_size: Mapping[int, Sequence[str]]
    """L → the pooled models' labels (source × mapping), in table order."""
    medians: Mapping[str, Mapping[str, Stat]]
    """Model label → test set (``"random"``, ``"box"``) → its median error over seeds; the
    reference models first, then the pools."""
    box_ratio: Mapping[str, float]
    """Pooled model → its uniform-box median over ``T_L``'s (same L)."""
    coverage: Mapping[str, float]
    """Pooled model → the share of uniform-box states its training pool covers (mean over
    seeds)."""
    target_coverage: Mapping[str, float]
    """``"D_T (L)"`` → the same for the ``L`` target rows alone."""
    fit_seconds: Mapping[str, float]
    """Unit key without the seed → the mapping fit's mean run time in seconds."""
    discriminator_accuracy: Mapping[str, list[Any]]
    """Mapping unit key → [discriminator accuracies before, during the adversarial training]."""
    mapped_obs_range: Mapping[str, list[Any]]
    """Mapping unit key → [lowest, highest] mapped observation per dimension."""

    def verdict_stats(self) -> MappingsStats:
        """The numbers :func:`mappings_verdict` decides on."""
        m = self.medians
        return MappingsStats(
            target_only_box={L: m[f"T_{L}"]["box"][0] for L in self.target_sizes},
            pool_random={
                L: {k: m[k]["random"][0] for k in self.pools_by_size[L]} for L in self.target_sizes
            },
            pool_box={
                L: {k: m[k]["box"][0] for k in self.pools_by_size[L]} for L in self.target_sizes
            },
        )


def _pool_label(config: MappingsConfig, L: int, env: str, spec: str) -> str:
    return f"T_{short_name(env)}_{L}^{config.source_size} [{spec}]"


def _unit_diagnostics(results: Mapping[str, UnitResult]) -> dict[str, dict[str, Any]]:
    """Per mapping unit: fit time (mean over seeds), discriminator accuracies, mapped range."""
    return {
        "fit_seconds": {
            k: float(np.mean([r["seconds"] for kk, r in results.items() if kk.endswith(k)]))
            for k in {"/".join(kk.split("/")[1:]) for kk in results if "map=" in kk}
        },
        "discriminator_accuracy": {
            kk: [r["discriminator_accuracy_before"], r["discriminator_accuracy"]]
            for kk, r in results.items()
            if "map=" in kk
        },
        "mapped_obs_range": {
            kk: [r["mapped_obs_low"], r["mapped_obs_high"]]
            for kk, r in results.items()
            if "map=" in kk
        },
    }


def summarize(config: MappingsConfig, results: Mapping[str, UnitResult]) -> MappingsSummary:
    """Median errors over seeds of every reference and pooled model, ratios to ``T_L`` and
    coverage."""
    seeds = sorted({int(k.split("/")[0].split("=")[1]) for k in results})
    base = {s: results[f"seed={s}/baselines"] for s in seeds}
    ref_names = list(base[seeds[0]]["models"])
    medians: dict[str, dict[str, Stat]] = {}
    for name in ref_names:
        medians[name] = {
            t: _stat([base[s]["models"][name][t] for s in seeds]) for t in ("random", "box")
        }
    ratios: dict[str, float] = {}
    coverage: dict[str, float] = {}
    pools_by_size: dict[int, list[str]] = {}
    for L in config.target_sizes:
        t_l = medians[f"T_{L}"]["box"][0]
        pools: list[str] = pools_by_size.setdefault(L, [])
        for env in config.sources:
            for spec in config.mappings:
                key = f"L={L}/src={short_name(env)}/map={_safe(spec)}"
                unit_res = [results[f"seed={s}/{key}"] for s in seeds]
                label = _pool_label(config, L, env, spec)
                st = {t: _stat([r["errors"][t] for r in unit_res]) for t in ("random", "box")}
                medians[label] = st
                pools.append(label)
                ratios[label] = st["box"][0] / t_l
                coverage[label] = float(np.mean([r["coverage"] for r in unit_res]))
    diag = _unit_diagnostics(results)
    return MappingsSummary(
        seeds=seeds,
        target_sizes=tuple(config.target_sizes),
        reference_models=tuple(ref_names),
        pools_by_size=pools_by_size,
        medians=medians,
        box_ratio=ratios,
        coverage=coverage,
        target_coverage={
            f"D_T ({L})": float(np.mean([base[s]["coverage"][f"D_T ({L})"] for s in seeds]))
            for L in config.target_sizes
        },
        fit_seconds=diag["fit_seconds"],
        discriminator_accuracy=diag["discriminator_accuracy"],
        mapped_obs_range=diag["mapped_obs_range"],
    )


def decide(config: MappingsConfig, summary: MappingsSummary) -> MappingsVerdict:
    """:func:`mappings_verdict` on the summary's numbers."""
    return mappings_verdict(summary.verdict_stats())


# The mapping of record is chosen on the random-exploration test set (drawn like the target
# training rows, so it plays the part of a validation set) and scored on the uniform box, which
# never chooses anything. The box argmin is also reported, labelled as the optimistic oracle
# choice it is.
_SIZE_SENTENCE = (
    "L = {L}: the mapping chosen on the random-exploration set, {chosen}, has "
    "uniform-box median {chosen_box:.3g} = {chosen_ratio:.3g}× T_{L} ({t_l:.3g}); aim ≤ 0.5×: "
    "{aim} (the box's own argmin over the "
    "{n_pools} pools, an optimistic oracle choice: "
    "{oracle} {oracle_ratio:.3g}×); "
    "linear LS ({L}) {linear:.3g}, persistence {persistence:.3g}, "
    "T_{large} {t_large:.3g}."
)
"""The measured sentence of one target size L; :func:`render` fills one per L."""

_BEATS = " The chosen mapping beats the target-only T_L on the uniform box at some L."
_NOT_BEATS = " The chosen mapping does not beat the target-only T_L on the uniform box at any L."

_NOTES = (
    "Median ‖T(s,a) − s′‖² on normalized triplets ({normalization}); mean over "
    "{n_seeds} seed(s) of the per-seed medians, 95% bootstrap CI over seeds in brackets "
    "when there "
    "are ≥ 2 seeds. 'ratio' is the uniform-box median over T_L's (same model class, same "
    "L). 'coverage' is the share of uniform-box states with a training state within the "
    "median nearest-neighbour distance of the target states; the target data alone cover "
    "{target_coverage}"
    ". The mapping of record per L is the one with the lowest random-exploration median "
    "(that set is drawn like the target training rows); the uniform box only scores it. "
    "The box argmin is reported beside it as an oracle choice, optimistic by construction."
)
"""The notes; :func:`render` fills them and puts :func:`settings_note`'s caveat first."""


def _measured(config: MappingsConfig, summary: MappingsSummary, v: MappingsVerdict) -> str:
    """One sentence per L on the chosen and the oracle mapping, then whether it beats ``T_L``."""
    m = summary.medians
    sentences = [
        _SIZE_SENTENCE.format(
            L=L,
            chosen=v.chosen[L],
            chosen_box=m[v.chosen[L]]["box"][0],
            chosen_ratio=summary.box_ratio[v.chosen[L]],
            t_l=m[f"T_{L}"]["box"][0],
            aim="met" if v.aim_met_per_size[L] else "NOT met",
            n_pools=len(config.sources) * len(config.mappings),
            oracle=v.oracle[L],
            oracle_ratio=summary.box_ratio[v.oracle[L]],
            linear=m[f"linear LS ({L})"]["box"][0],
            persistence=m["persistence"]["box"][0],
            large=config.large_target,
            t_large=m[f"T_{config.large_target}"]["box"][0],
        )
        for L in summary.target_sizes
    ]
    return " ".join(sentences) + (_BEATS if v.checks["beats_target_only"] else _NOT_BEATS)


def _error_rows(summary: MappingsSummary) -> list[tuple[str, str, str, str, str]]:
    """Rows of the ``errors`` table: the reference models, then the pools per L."""
    m = summary.medians
    rows = [
        (name, "-", "-", _fmt(m[name]["random"]), _fmt(m[name]["box"]))
        for name in summary.reference_models
    ]
    for L in summary.target_sizes:
        for label in summary.pools_by_size[L]:
            rows.append(
                (
                    label,
                    f"{summary.box_ratio[label]:.3g}",
                    f"{summary.coverage[label]:.3f}",
                    _fmt(m[label]["random"]),
                    _fmt(m[label]["box"]),
                )
            )
    return rows


def _results(summary: MappingsSummary, v: MappingsVerdict) -> dict[str, Any]:
    """The machine-readable results (``results.json``)."""
    sizes = summary.target_sizes
    m = summary.medians
    return {
        "median_error": {k: {t: by[t][0] for t in by} for k, by in m.items()},
        "median_error_ci": {k: {t: list(by[t][1:]) for t in by} for k, by in m.items()},
        "box_ratio_to_T_L": dict(summary.box_ratio),
        "coverage": {**summary.coverage, **summary.target_coverage},
        "chosen_mapping_per_L": {str(L): v.chosen[L] for L in sizes},
        "oracle_mapping_per_L": {str(L): v.oracle[L] for L in sizes},
        "oracle_aim_met": {str(L): v.oracle_aim_met_per_size[L] for L in sizes},
        "aim_met": {str(L): v.aim_met_per_size[L] for L in sizes},
        "seeds": summary.seeds,
        "fit_seconds": dict(summary.fit_seconds),
        "discriminator_accuracy": dict(summary.discriminator_accuracy),
        "mapped_obs_range": dict(summary.mapped_obs_range),
    }


def render(config: MappingsConfig, summary: MappingsSummary, verdict: MappingsVerdict) -> Outcome:
    """The errors table, key numbers, the measured prose and the notes."""
    sizes = summary.target_sizes
    notes = _NOTES.format(
        normalization=config.normalization,
        n_seeds=len(summary.seeds),
        target_coverage=", ".join(f"{k}: {c:.3f}" for k, c in summary.target_coverage.items()),
    )
    caveat = settings_note(config)
    if caveat:
        notes = caveat + " " + notes
    return Outcome(
        results=_results(summary, verdict),
        measured=_measured(config, summary, verdict),
        tables={
            "errors": (
                ("model", "box ratio to T_L", "box coverage", "random-exploration", "uniform box"),
                _error_rows(summary),
            )
        },
        key_numbers={
            **{f"chosen mapping L={L}": verdict.chosen[L] for L in sizes},
            **{f"chosen box ratio L={L}": summary.box_ratio[verdict.chosen[L]] for L in sizes},
            **{f"oracle box ratio L={L}": summary.box_ratio[verdict.oracle[L]] for L in sizes},
        },
        reproduced=verdict.reproduced,
        notes=notes,
    )


register(
    Experiment(
        name="tl-mappings",
        title="Transfer: dynamics-consistent inter-task mappings vs target-only models",
        thesis_ref="§4.3.2.1 (Fig 4.3 protocol), issue 8",
        claim="A mapping that keeps the dynamics structure (one state map for s and s', an "
        "action map) makes the pooled target model at most 0.5× the error of the best "
        "target-only model of the same class at L = 100 and 200 on the uniform-box test set.",
        config_cls=MappingsConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={
            "sources": ("Pendulum-v1",),
            "mappings": ("thesis", "gw", "affine-diag", "affine", "mlp", "mlp+support+dynamics"),
            "source_size": 600,
            "test_size": 2000,
            "box_test_size": 2000,
            "transition_epochs": 5,
            "disc_pretrain_epochs": 2,
            "disc_adversarial_epochs": 1,
            "autoencoder_epochs": 1,
            "adversarial_iterations": 1,
            "mapping_epochs": 2,
            "mapping_iterations": 1,
            "mapping_disc_epochs": 1,
            "gw_points": 150,
        },
        default_seeds=5,
        quick_seeds=1,
    )
)
