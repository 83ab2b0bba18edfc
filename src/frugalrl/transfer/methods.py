"""The transfer methods of ``frugalrl transfer --method`` behind one interface (issue 17).

Every method turns source data into **candidate target models** (:class:`~frugalrl.models.
recommend.Candidate`), fitted on the target's training split and chosen with the target-only
classes on the validation split (:func:`~frugalrl.models.recommend.recommend`):

- mappings between different spaces, whose synthetic rows ``M(D_S)`` are mixed with the target
  rows (``target + S [mlp]`` / ``[mlp_delta]``): ``gaan`` (thesis Algorithm 3, Table 4.2),
  ``structured`` (the dynamics-consistent affine state map,
  :func:`~frugalrl.transfer.fit_mapping` kind ``"affine"``) and ``gw`` (Gromov–Wasserstein
  correspondence, kind ``"gw"``);
- ``mapping-residual``: the mapping as a *prior* — a Δs MLP fitted on each mapping's synthetic
  rows, corrected linearly by the target rows (:func:`~frugalrl.transfer.fit_source_correction`);
- for a source with the target's spaces (same state and action dimensions): ``pooling`` (one Δs
  MLP on the target and raw source rows), ``residual`` / ``residual-mlp`` (a Δs MLP fitted on
  the source rows, corrected by the target rows with a linear / linear + MLP residual) and
  ``finetune`` (that source MLP's weights start the target-only training).

:data:`AUTO` (the default) runs ``gaan`` and ``mapping-residual``, plus the four same-space
methods where a source shares the target's dimensions (:func:`resolve_methods`). Source rows
enter the same-space methods in the target's normalization (:func:`in_target_units`).
"""

from __future__ import annotations

from collections.abc import Sequence

from frugalrl.data.normalize import TripletNormalizer
from frugalrl.data.types import Triplets
from frugalrl.errors import ConfigError
from frugalrl.models.config import TransitionModelConfig
from frugalrl.models.recommend import Candidate
from frugalrl.models.target_models import PredictorSpec, TargetModel, fit_predictor
from frugalrl.models.training import pool
from frugalrl.transfer.corrections import (
    CORRECTIONS,
    Residual,
    fit_finetuned,
    fit_source_correction,
)

__all__ = [
    "AUTO",
    "MAPPING_KINDS",
    "METHODS",
    "SAME_SPACE_METHODS",
    "correction_candidates",
    "in_target_units",
    "mapping_model",
    "resolve_methods",
    "source_model_candidates",
]

MAPPING_KINDS: dict[str, str] = {"gaan": "thesis", "structured": "affine", "gw": "gw"}
"""Mapping methods and their :func:`~frugalrl.transfer.fit_mapping` kind."""
SAME_SPACE_METHODS: tuple[str, ...] = ("pooling", "residual", "residual-mlp", "finetune")
"""Methods that use the raw source rows (a source with the target's dimensions only)."""
METHODS: tuple[str, ...] = (*MAPPING_KINDS, "mapping-residual", *SAME_SPACE_METHODS)
"""Every method name of ``--method``."""
AUTO = "auto"
"""The default: the cheap methods that apply plus the GAAN."""


def resolve_methods(requested: Sequence[str] | None, *, same_space: bool) -> tuple[str, ...]:
    """The methods to run, in :data:`METHODS` order: ``requested`` names (``"auto"`` or none:
    ``gaan``, ``mapping-residual`` and, when ``same_space`` — some source has the target's
    dimensions — the same-space methods).

    Raises:
        ConfigError: an unknown name; ``mapping-residual`` without a mapping method; a
            same-space method when no source has the target's dimensions.
    """
    names = [m.strip() for item in (requested or [AUTO]) for m in item.split(",") if m.strip()]
    unknown = sorted(set(names) - {*METHODS, AUTO})
    if unknown:
        raise ConfigError(
            f"unknown --method {', '.join(unknown)}; choose from {AUTO}, {', '.join(METHODS)}"
        )
    chosen = set(names) - {AUTO}
    if AUTO in names or not chosen:
        chosen |= {"gaan", "mapping-residual"}
        if same_space:
            chosen |= set(SAME_SPACE_METHODS)
    if "mapping-residual" in chosen and not chosen & set(MAPPING_KINDS):
        raise ConfigError(
            "--method mapping-residual corrects the model of a mapping's synthetic rows: add a "
            "mapping (gaan, structured or gw)"
        )
    same = sorted(chosen & set(SAME_SPACE_METHODS))
    if same and not same_space:
        raise ConfigError(
            f"--method {', '.join(same)} needs a source with the target's state and action "
            "dimensions, and no source has them; use a mapping (gaan, structured, gw, "
            "mapping-residual)"
        )
    return tuple(m for m in METHODS if m in chosen)


def in_target_units(
    rows: Triplets, source_normalizer: TripletNormalizer, target_normalizer: TripletNormalizer
) -> Triplets:
    """Source rows normalized by ``source_normalizer`` as rows in the target's normalization
    (same spaces): back to env units, then the target normalizer."""
    raw = source_normalizer.inverse_transform(rows)
    return target_normalizer.transform(raw)


def _source_spec(transition: TransitionModelConfig) -> PredictorSpec:
    return PredictorSpec("mlp_delta", transition=transition)


def _fit_source(
    rows: Triplets, norm: TripletNormalizer, transition: TransitionModelConfig, seed: int
) -> TargetModel:
    """The Δs MLP of the source rows (normalized target units) as a target-normalized bundle."""
    return fit_predictor(
        _source_spec(transition),
        rows,
        seed=seed,
        normalizer=norm,
        train_is_normalized=True,
        info={"source_rows": len(rows)},
    )


def correction_candidates(
    label: str,
    source_model: TargetModel,
    train: Triplets,
    norm: TripletNormalizer,
    *,
    method: str,
    residuals: Sequence[Residual] = ("linear",),
    transition: TransitionModelConfig,
    seed: int,
) -> list[Candidate]:
    """``{label} model + {residual} correction`` for each residual kind: ``source_model``
    corrected by the normalized target rows ``train`` (:func:`fit_source_correction`)."""
    out = []
    for residual in residuals:
        if residual not in CORRECTIONS:
            raise ConfigError(f"residual must be one of {list(CORRECTIONS)}, got {residual!r}")

        def fit(rows: Triplets, residual: Residual = residual) -> TargetModel:
            return fit_source_correction(
                source_model,
                norm.inverse_transform(rows),
                residual=residual,
                transition=transition,
                seed=seed,
            )

        name = f"{label} model + {residual} correction"
        out.append(Candidate(name, source_model.spec, (), fit(train), method=method, refit=fit))
    return out


def source_model_candidates(
    methods: Sequence[str],
    name: str,
    source: Triplets,
    train: Triplets,
    norm: TripletNormalizer,
    transition: TransitionModelConfig,
    *,
    seed: int,
) -> list[Candidate]:
    """The same-space candidates of one source (``source`` and ``train`` in the target's
    normalization): pooling, the corrected source model and the fine-tuned one, as ``methods``
    ask."""
    out: list[Candidate] = []
    spec = _source_spec(transition)
    if "pooling" in methods:

        def pooled(rows: Triplets) -> TargetModel:
            return fit_predictor(
                spec,
                pool(rows, source),
                seed=seed,
                normalizer=norm,
                train_is_normalized=True,
                info={"target_rows": len(rows), "source_rows": len(source), "method": "pooling"},
            )

        out.append(
            Candidate(f"pooled {name} [mlp_delta]", spec, (), pooled(train), "pooling", pooled)
        )
    kinds: tuple[tuple[str, Residual], ...] = (("residual", "linear"), ("residual-mlp", "mlp"))
    residuals = [r for m, r in kinds if m in methods]
    if not residuals and "finetune" not in methods:
        return out
    source_model = _fit_source(source, norm, transition, seed)
    out += correction_candidates(
        name,
        source_model,
        train,
        norm,
        method="residual",
        residuals=residuals,
        transition=transition,
        seed=seed,
    )
    if "finetune" in methods:

        def tuned(rows: Triplets) -> TargetModel:
            return fit_finetuned(
                source_model, norm.inverse_transform(rows), transition=transition, seed=seed
            )

        out.append(Candidate(f"{name} model fine-tuned", spec, (), tuned(train), "finetune", tuned))
    return out


def mapping_model(
    synthetic: Triplets, norm: TripletNormalizer, transition: TransitionModelConfig, *, seed: int
) -> TargetModel:
    """The Δs MLP of a mapping's synthetic rows (the prior that ``mapping-residual`` corrects)."""
    return _fit_source(synthetic, norm, transition, seed)
