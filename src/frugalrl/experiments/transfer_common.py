"""Shared pieces of the GAAN instance-transfer experiments (thesis §4.3.2, Figs 4.3-4.7;
SPEC §6-§8).

- **Datasets by random exploration**, generated once and cached
  (:func:`frugalrl.data.cache.exploration_triplets`, re-exported here).
- **Per-domain normalization** (:func:`fit_normalizer`): z-score by default, fitted on the domain's
  training pool (5 000 triplets), the reading of §4.3.2 that matches SPEC §8's persistence figure
  (``docs/transfer.md`` gives the measurements behind the choice).
- **The data of one run** (:func:`target_data`, :func:`source_data`): the target pool whose first
  ``L`` rows are the target set ``D_T`` of size ``L`` (exactly what an ``L``-step random-exploration
  run with the same seed collects), the held-out test set, and normalized source sets.
- **The thesis's model names** ``T_L^S`` (:func:`model_label`) and the training pools behind them
  (:func:`mixed_training_set`).
- **Error summaries** with the persistence and linear least-squares references beside every model
  (:func:`reference_errors`; :func:`frugalrl.evaluation.protocol.error_summary`, re-exported).
- **The evaluation protocol** (issue 8 part 3): three test sets (:func:`protocol_test_sets`:
  random exploration, uniform state box, goal-reaching trajectories), the target-model classes
  (:func:`class_specs`), the target-only model chosen on a validation split of the target data
  (:func:`validation_choice`), and per-run summaries aggregated over runs with bootstrap CIs
  (:func:`set_summaries`; :func:`frugalrl.evaluation.protocol.protocol_table` and
  :func:`~frugalrl.evaluation.protocol.transfer_verdict`, re-exported).
- **Time to goal** of control policies in the real env (:mod:`frugalrl.evaluation.goal`,
  re-exported here): failures are kept, as the step limit and a ``reached = False`` flag.

Seeds: every dataset and model seed is derived from the *run* seed (``unit.seed``) and a role
name (:func:`derive_seed`), so units of the same run share identical data and target-only models.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray
from frugalrl.config import Count, Epochs, Iterations, Rows
from frugalrl.data.cache import (
    CACHE_ENV_VAR,
    DATASET_CACHE_VERSION,
    CacheWarning,
    cache_dir,
    cache_path,
    exploration_triplets,
)
from frugalrl.data.normalize import TripletNormalizer
from frugalrl.data.types import Triplets
from frugalrl.envs.ids import EnvId
from frugalrl.errors import ConfigError, ParameterError
from frugalrl.evaluation.goal import (
    TimeToGoal,
    evaluate_time_to_goal,
    time_to_goal,
)
from frugalrl.evaluation.protocol import (
    PROTOCOL_HEADER,
    error_summary,
    protocol_table,
    transfer_verdict,
)
from frugalrl.evaluation.stats import seed_ci, seed_ci_label

if TYPE_CHECKING:  # frugalrl.transfer imports torch and stable-baselines3: load it lazily
    from frugalrl.models.predictors import Predictor
    from frugalrl.transfer.config import GAANConfig

__all__ = [
    "CACHE_ENV_VAR",
    "CLASS_LABELS",
    "DATASET_CACHE_VERSION",
    "PROTOCOL_HEADER",
    "PROTOCOL_TARGET_SIZES",
    "TEST_SETS",
    "TEST_SET_TITLES",
    "CacheWarning",
    "TargetData",
    "TimeToGoal",
    "TransferConfig",
    "beats",
    "cache_dir",
    "cache_path",
    "check_target_sizes",
    "ci_text",
    "class_specs",
    "derive_seed",
    "error_summary",
    "evaluate_time_to_goal",
    "exploration_triplets",
    "fit_normalizer",
    "gaan_config",
    "gaan_with_epochs",
    "mixed_training_set",
    "model_errors",
    "model_label",
    "pooled",
    "protocol_table",
    "protocol_test_sets",
    "reduced_settings",
    "reference_errors",
    "seed_ci",
    "set_summaries",
    "settings_note",
    "short_name",
    "shuffled",
    "source_data",
    "target_data",
    "time_to_goal",
    "transfer_verdict",
    "validation_choice",
]

Normalization = Literal["zscore", "minmax"]
NegativeScheme = Literal["box_and_shuffled", "box", "shuffled", "encoder"]
"""The choices of :attr:`frugalrl.transfer.GAANConfig.pretrain_negatives` (validated there)."""
Reduction = Literal["sum", "mean"]
"""The choices of :attr:`frugalrl.transfer.GAANConfig.loss_reduction`."""

_SHORT_NAMES = {"Pendulum-v1": "pend", "CartPole-v1": "cp", "MountainCarContinuous-v0": "mc"}


# --------------------------------------------------------------------------------------------
# configuration shared by the transfer experiments


@dataclass(frozen=True)
class TransferConfig:
    """Settings shared by the transfer experiments. Defaults are the thesis's (§4.3.2,
    Table 4.2); the ``--quick`` presets shrink epochs, iterations and the test set, so quick
    numbers are smoke-run numbers, not the thesis's."""

    target_env: EnvId = "MountainCarContinuous-v0"
    """Gymnasium id of the target task (the thesis's continuous Mountain Car)."""
    source_size: Rows = 5000
    """Random-exploration triplets per source domain (§4.3.2.1: 5 000)."""
    target_pool_size: Rows = 5000
    """Size of the largest target set; a target set of ``L`` triplets is its first ``L`` rows,
    i.e. what an ``L``-step random-exploration run with the same seed collects. The target
    normalizer is fitted on this pool (see ``docs/transfer.md``)."""
    test_size: Rows = 50_000
    """Target test triplets, never used in training (§4.3.2.1: 50 000), from their own seed."""
    episode_length: Count | None = None
    """Cut random-exploration episodes after this many steps; None keeps each env's own time
    limit (999 for Mountain Car, 200 for Pendulum, 500 for CartPole). The thesis is silent."""
    normalization: Normalization = "zscore"
    """Per-domain normalization of the triplets (§4.3.2 says only "normalized"): ``"zscore"``
    (matches SPEC §8's persistence figure best) or ``"minmax"`` (to [-1, 1] from the pool)."""
    predict_delta: bool = False
    """Transition models predict ``s' − s`` instead of ``s'`` (4.30 predicts ``s'``)."""
    transition_epochs: Epochs = 100
    """Epochs of every transition model (Table 4.2: 100; lr 0.001, batch 100)."""
    disc_pretrain_epochs: Epochs = 23
    """Epochs of discriminator pre-training (Table 4.2: 23; lr 0.00256, batch 237)."""
    disc_adversarial_epochs: Epochs = 18
    """Epochs of adversarial discriminator training per iteration (Table 4.2: 18; batch 176)."""
    autoencoder_epochs: Epochs = 68
    """Autoencoder epochs per adversarial iteration (Table 4.2: 68; lr 0.00256, batch 237)."""
    adversarial_iterations: Iterations = 20
    """Iterations of Algorithm 3's loop (Table 4.2: 20)."""
    pretrain_negatives: NegativeScheme = "box_and_shuffled"
    """Fakes of discriminator pre-training (the thesis is silent; see GAANConfig)."""
    loss_reduction: Reduction = "sum"
    """Per-triplet combination of columns in (4.29) and (4.31) (see GAANConfig)."""
    use_cache: bool = True
    """Read and write generated datasets in the cache folder (``$FRUGALRL_CACHE``)."""

    def __post_init__(self) -> None:
        for name in ("source_size", "target_pool_size", "test_size"):
            _check_count(name, getattr(self, name))
        if self.episode_length is not None:
            _check_count("episode_length", self.episode_length)
        for name in (
            "transition_epochs",
            "disc_pretrain_epochs",
            "disc_adversarial_epochs",
            "autoencoder_epochs",
            "adversarial_iterations",
        ):
            _check_count(name, getattr(self, name), minimum=0)


def _check_count(name: str, value: object, *, minimum: int = 1) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")


def check_target_sizes(name: str, sizes: Sequence[int], pool: int) -> None:
    """Every size in ``sizes`` must be a positive integer no larger than ``pool``."""
    if not sizes:
        raise ConfigError(f"{name} must list at least one target size")
    for s in sizes:
        _check_count(f"{name} entry", s)
        if s > pool:
            raise ConfigError(
                f"{name} holds {s} but target_pool_size is {pool}; raise target_pool_size"
            )


class GAANEpochs(Protocol):
    """The five GAAN training lengths an experiment config sets (Table 4.2's defaults)."""

    @property
    def transition_epochs(self) -> int: ...
    @property
    def disc_pretrain_epochs(self) -> int: ...
    @property
    def disc_adversarial_epochs(self) -> int: ...
    @property
    def autoencoder_epochs(self) -> int: ...
    @property
    def adversarial_iterations(self) -> int: ...


def gaan_with_epochs(config: GAANEpochs) -> GAANConfig:
    """The :class:`GAANConfig` of Table 4.2 with ``config``'s epochs and iterations."""
    from frugalrl.transfer.config import GAANConfig

    base = GAANConfig()
    return replace(
        base,
        transition=replace(
            base.transition, train=replace(base.transition.train, epochs=config.transition_epochs)
        ),
        discriminator_pretrain=replace(
            base.discriminator_pretrain, epochs=config.disc_pretrain_epochs
        ),
        discriminator_adversarial=replace(
            base.discriminator_adversarial, epochs=config.disc_adversarial_epochs
        ),
        autoencoder=replace(base.autoencoder, epochs=config.autoencoder_epochs),
        adversarial_iterations=config.adversarial_iterations,
    )


def gaan_config(config: TransferConfig) -> GAANConfig:
    """The :class:`GAANConfig` of Table 4.2 with the experiment's epochs and choices."""
    base = gaan_with_epochs(config)
    return replace(
        base,
        transition=replace(base.transition, predict_delta=config.predict_delta),
        pretrain_negatives=config.pretrain_negatives,
        loss_reduction=config.loss_reduction,
    )


# --------------------------------------------------------------------------------------------
# seeds and names


def derive_seed(run_seed: int, *parts: str | int) -> int:
    """A 31-bit seed from the run seed and role names (the same inputs, the same seed)."""
    words = [int(run_seed)] + [
        zlib.crc32(p.encode()) if isinstance(p, str) else int(p) for p in parts
    ]
    return int(np.random.SeedSequence(words).generate_state(1)[0] >> 1)


def short_name(env_id: str) -> str:
    """The thesis's short domain name: ``pend``, ``cp``, ``mc``; else the lower-cased id stem."""
    if env_id in _SHORT_NAMES:
        return _SHORT_NAMES[env_id]
    stem = env_id.split("/")[-1].split("-v")[0]
    return "".join(c for c in stem.lower() if c.isalnum()) or "src"


def model_label(target: int, synthetic: int = 0, source: str | None = None) -> str:
    """The thesis's name ``T_L^S`` of a model trained on ``L`` target and ``S`` synthetic
    triplets from ``source`` (§4.3.2: an index is omitted when it is 0).

    ``model_label(200) == "T_200"``, ``model_label(0, 5000, "pend") == "T_pend^5000"``,
    ``model_label(200, 10000, "multi") == "T_multi_200^10000"``.
    """
    for name, v in (("target", target), ("synthetic", synthetic)):
        if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 0:
            raise ParameterError(f"{name} must be a count >= 0, got {v!r}")
    if target == 0 and synthetic == 0:
        raise ParameterError("a model needs target or synthetic triplets (both counts are 0)")
    if synthetic == 0:
        return f"T_{target}"
    if not source:
        raise ParameterError("a model with synthetic triplets needs the source's name")
    return f"T_{source}^{synthetic}" if target == 0 else f"T_{source}_{target}^{synthetic}"


def mixed_training_set(
    target: Triplets, n_target: int, synthetic: Sequence[Triplets], n_synthetic: int
) -> Triplets:
    """The pool of ``T_L^S``: the first ``n_target`` target rows followed by the first
    ``n_synthetic`` rows of each synthetic set (for several sources, ``S`` per source, so
    ``T_multi_200^10000`` takes 5 000 from each of two sources)."""
    if n_target > len(target):
        raise ParameterError(f"asked for {n_target} target rows, only {len(target)} exist")
    parts: list[Triplets] = [target[:n_target]] if n_target > 0 else []
    for i, syn in enumerate(synthetic):
        if n_synthetic > len(syn):
            raise ParameterError(
                f"asked for {n_synthetic} synthetic rows of set {i}, only {len(syn)} exist"
            )
        if n_synthetic > 0:
            parts.append(syn[:n_synthetic])
    if not parts:
        raise ParameterError("the training set would be empty (no target or synthetic rows)")
    return Triplets.concatenate(parts)


# --------------------------------------------------------------------------------------------
# the data of one run


def fit_normalizer(train: Triplets, kind: Normalization = "zscore") -> TripletNormalizer:
    """Per-domain normalizer fitted on the domain's training triplets (states from ``s`` and
    ``s'`` together, actions separately)."""
    if kind not in ("zscore", "minmax"):
        raise ConfigError(f"normalization must be 'zscore' or 'minmax', got {kind!r}")
    return TripletNormalizer.from_data(train, kind=kind)


@dataclass(frozen=True, eq=False)
class TargetData:
    """The normalized target data of one run."""

    pool: Triplets
    """(target_pool_size,) normalized target triplets; ``D_T`` of size ``L`` is ``pool[:L]``."""
    test: Triplets
    """(test_size,) normalized held-out test triplets ``D_T^test``."""
    normalizer: TripletNormalizer
    """The target normalizer (fitted on the raw pool)."""


def target_data(config: TransferConfig, run_seed: int, *, include_test: bool = True) -> TargetData:
    """Target pool and test set of run ``run_seed``, normalized with the pool's normalizer
    (``include_test=False``: an empty test set, for experiments that do not need one)."""
    env = config.target_env
    pool = exploration_triplets(
        env,
        config.target_pool_size,
        derive_seed(run_seed, "target-train", env),
        episode_length=config.episode_length,
        use_cache=config.use_cache,
    )
    if include_test:
        test = exploration_triplets(
            env,
            config.test_size,
            derive_seed(run_seed, "target-test", env),
            episode_length=config.episode_length,
            use_cache=config.use_cache,
        )
    else:
        test = pool[:0]
    norm = fit_normalizer(pool, config.normalization)
    return TargetData(norm.transform(pool), norm.transform(test), norm)


def source_data(config: TransferConfig, env_id: str, run_seed: int) -> Triplets:
    """The normalized source set ``D_S`` of ``env_id`` for run ``run_seed`` (own normalizer)."""
    raw = exploration_triplets(
        env_id,
        config.source_size,
        derive_seed(run_seed, "source", env_id),
        episode_length=config.episode_length,
        use_cache=config.use_cache,
    )
    return fit_normalizer(raw, config.normalization).transform(raw)


def shuffled(triplets: Triplets, rng: np.random.Generator) -> Triplets:
    """The rows in a random order (synthetic budgets take nested prefixes of it)."""
    return triplets[rng.permutation(len(triplets))]


# --------------------------------------------------------------------------------------------
# errors and references


def reference_errors(train: Triplets, test: Triplets) -> dict[str, FloatArray]:
    """Per-sample test errors of persistence (``ŝ' = s``) and of the least-squares affine
    model fitted on ``train`` (SPEC §8)."""
    from frugalrl.models.predictors import fit_linear_model, prediction_errors

    persistence: FloatArray = np.sum((test.next_obs - test.obs) ** 2, axis=1)
    return {
        "persistence": persistence,
        "linear": prediction_errors(fit_linear_model(train), test),
    }


def model_errors(predictor: Predictor, test: Triplets) -> FloatArray:
    """Per-sample test errors of one model (:func:`frugalrl.models.prediction_errors`)."""
    from frugalrl.models.predictors import prediction_errors

    return prediction_errors(predictor, test)


def beats(median: float, reference_median: float) -> bool:
    """Whether a model's median error is strictly below a reference's."""
    return bool(median < reference_median)


def pooled(arrays: Sequence[ArrayLike]) -> FloatArray:
    """Concatenate per-run arrays (e.g. error samples of one model over seeds)."""
    return np.concatenate([np.asarray(a, dtype=np.float64).reshape(-1) for a in arrays])


def reduced_settings(config: Any) -> list[str]:
    """The fields of ``config`` that differ from its class defaults (the thesis's settings),
    as ``"name=value (thesis: default)"`` strings, for the quick-preset caveat in summaries."""
    import dataclasses

    out = []
    for f in dataclasses.fields(config):
        if f.default is dataclasses.MISSING or f.name == "use_cache":
            continue
        value = getattr(config, f.name)
        if value != f.default:
            out.append(f"{f.name}={value!r} (thesis: {f.default!r})")
    return out


def settings_note(config: Any) -> str:
    """Markdown caveat naming the settings that differ from the thesis's, or ''."""
    changed = reduced_settings(config)
    if not changed:
        return ""
    return (
        "Run with settings other than the thesis's (e.g. the --quick preset), so these numbers "
        "are not the thesis's: " + "; ".join(changed) + "."
    )


# --------------------------------------------------------------------------------------------
# the evaluation protocol of issue 8 part 3: three test sets, model classes, CIs over seeds

PROTOCOL_TARGET_SIZES = (20, 50, 100, 200, 300)
"""The small target budgets ``L`` of the protocol."""
TEST_SETS = ("random_exploration", "uniform_box", "goal_trajectories")
"""The three test sets (:mod:`frugalrl.models.testsets`), in table order."""
TEST_SET_TITLES = {
    "random_exploration": "random exploration (thesis)",
    "uniform_box": "uniform state box",
    "goal_trajectories": "goal-reaching trajectories",
}
CLASS_LABELS = ("linear_residual", "mlp", "mlp_delta", "ensemble")
"""The learned target-only model classes of the protocol tables (persistence and linear LS are
the references listed beside them)."""


def protocol_test_sets(
    config: TransferConfig, run_seed: int, tgt: TargetData
) -> dict[str, Triplets]:
    """The three normalized test sets of run ``run_seed``: the thesis's random-exploration set
    (``tgt.test``), the uniform state box and goal-reaching trajectories (energy pumping), each
    of ``config.test_size`` triplets from its own seed, normalized with the target normalizer.
    Never used for training or model choice."""
    from frugalrl.models.testsets import goal_trajectory_triplets, uniform_box_triplets

    env = config.target_env
    n = config.test_size
    box = uniform_box_triplets(
        n, rng=np.random.default_rng(derive_seed(run_seed, "test-box", env)), env_id=env
    )
    goal = goal_trajectory_triplets(
        n, rng=np.random.default_rng(derive_seed(run_seed, "test-goal", env)), env_id=env
    )
    norm = tgt.normalizer
    return {
        "random_exploration": tgt.test,
        "uniform_box": norm.transform(box),
        "goal_trajectories": norm.transform(goal),
    }


def class_specs(config: TransferConfig, *, ensemble_size: int = 5) -> dict[str, Any]:
    """``{label: PredictorSpec}`` of :data:`CLASS_LABELS` with the experiment's transition
    training (Table 4.2 by default); ``"ensemble"`` is a bootstrap ensemble of Δs MLPs."""
    from frugalrl.models.target_models import PredictorSpec

    t_cfg = gaan_config(config).transition
    return {
        "linear_residual": PredictorSpec("linear_residual", transition=t_cfg),
        "mlp": PredictorSpec("mlp", transition=t_cfg),
        "mlp_delta": PredictorSpec("mlp_delta", transition=t_cfg),
        "ensemble": PredictorSpec("mlp_delta", transition=t_cfg, ensemble_size=ensemble_size),
    }


def validation_choice(
    config: TransferConfig, d_t: Triplets, norm: TripletNormalizer, seed: int
) -> tuple[str, Any, dict[str, dict[str, float]]]:
    """The target-only model chosen on a validation split of ``d_t`` only (its trailing 25 %:
    the ``L`` triplets are one random-exploration trajectory, so the block at its end is held
    out, never random rows), refitted on all of ``d_t``. Returns ``(class label, model on
    normalized rows, validation table)``. Candidates: linear LS and every class of
    :func:`class_specs` (persistence is a reference, not a candidate)."""
    from frugalrl.models.target_models import (
        PredictorSpec,
        episode_split,
        fit_predictor,
        select_predictor,
    )

    specs = {"linear": PredictorSpec("linear"), **class_specs(config)}
    if len(d_t) < 4:
        raise ParameterError(f"a validation split needs at least 4 target triplets, got {len(d_t)}")
    tr, va = episode_split([len(d_t)], 0.25, rng=np.random.default_rng(seed))
    sel = select_predictor(specs, d_t[tr], d_t[va], seed=seed, normalizer=norm)
    model = fit_predictor(
        specs[sel.choice], d_t, seed=seed, normalizer=norm, train_is_normalized=True
    )
    return sel.choice, model.normalized(), sel.table


def set_summaries(
    models: Mapping[str, Predictor], test_sets: Mapping[str, Triplets]
) -> dict[str, dict[str, dict[str, float]]]:
    """``{test set: {model: error_summary}}`` of every model on every test set."""
    out: dict[str, dict[str, dict[str, float]]] = {}
    for name, test in test_sets.items():
        out[name] = {}
        for label, model in models.items():
            if label == "persistence":
                err: FloatArray = np.sum((test.next_obs - test.obs) ** 2, axis=1)
            else:
                err = model_errors(model, test)
            out[name][label] = error_summary(err)
    return out


def ci_text(values: ArrayLike) -> str:
    """``"m (95 % bootstrap CI over k seeds: lo-hi)"`` from per-run values (:func:`seed_ci`)."""
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    m, lo, hi = seed_ci(v)
    if lo is None or hi is None:
        return f"{m:.3g} (n=1, no CI)"
    return f"{m:.3g} ({seed_ci_label(v.size)}: {lo:.3g}-{hi:.3g})"
