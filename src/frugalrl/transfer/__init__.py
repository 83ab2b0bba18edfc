"""Cross-domain instance transfer with a generative adversarial autoencoder (GAAN; thesis §4.3,
Algorithm 3, Table 4.2; SPEC §6), and the source corrections the field uses.

Work on normalized triplets (:class:`frugalrl.data.Triplets`): learn a target transition model
(:func:`frugalrl.models.fit_transition_model`, 4.30), then an inter-task mapping from a source
domain to the target (:func:`fit_gaan`, 4.29-4.34), use the :class:`Mapping` to turn plentiful
source triplets into synthetic target ones, pool them with the few real target triplets
(:func:`frugalrl.models.pool`), and train a transition model on the pool.
:func:`fit_mapping` selects among Algorithm 3 and the dynamics-consistent mappings of
:mod:`frugalrl.transfer.structured` (one state map for ``s`` and ``s'``, an action map; GW
alignment in :mod:`frugalrl.transfer.gw`). :func:`fit_pooled`, :func:`fit_source_correction`
and :func:`fit_finetuned` correct a source model with the target rows instead
(:mod:`frugalrl.transfer.corrections`). :mod:`frugalrl.transfer.io` saves and loads mappings
and transition models.

The learned dynamics models (target-model classes, predictors, ``ModelEnv``, bundles,
``TransitionModel`` and its training) live in :mod:`frugalrl.models`, which this package
builds on. ``__all__`` lists this package's own subject, the mappings and the corrections; the
model names it exported before (``frugalrl.transfer.fit_predictor``, ``.ModelEnv``, …,
:data:`MOVED_TO_MODELS`) still resolve, with a :class:`DeprecationWarning` naming their home.
"""

from __future__ import annotations

import warnings
from typing import Any

# importing frugalrl.models registers ModelEnv with Gymnasium (``frugalrl/ModelEnv-v0``)
import frugalrl.models as _models
from frugalrl.transfer.config import GAANConfig
from frugalrl.transfer.corrections import (
    CORRECTIONS,
    SourceCorrection,
    fit_finetuned,
    fit_pooled,
    fit_source_correction,
)
from frugalrl.transfer.gw import GWConfig
from frugalrl.transfer.io import (
    load_mapping,
    load_transition_model,
    save_mapping,
    save_transition_model,
)
from frugalrl.transfer.mapping import Mapping
from frugalrl.transfer.models import Discriminator, TripletAutoencoder
from frugalrl.transfer.structured import (
    FittedMapping,
    MappingConfig,
    StructuredMapping,
    StructuredMappingConfig,
    fit_mapping,
    fit_structured,
)
from frugalrl.transfer.train import (
    AutoencoderLoss,
    GAANHistory,
    GAANResult,
    autoencoder_loss,
    discriminator_accuracy,
    discriminator_loss,
    fit_gaan,
    fit_multi_source,
    make_negatives,
    pretrain_discriminator,
)

MOVED_TO_MODELS: frozenset[str] = frozenset(
    {
        "MODEL_ENV_ID",
        "PREDICTOR_KINDS",
        "ActionEncoding",
        "ArrayNormalizer",
        "BranchedMLP",
        "IdentityNormalizer",
        "LinearPredictor",
        "ModelEnv",
        "ModelVecEnv",
        "NetworkConfig",
        "PersistencePredictor",
        "Predictor",
        "PredictorSpec",
        "Selection",
        "TargetModel",
        "TaskSpec",
        "TrainSettings",
        "TransitionModel",
        "TransitionModelConfig",
        "TripletDims",
        "UncertaintyGuard",
        "compare_predictors",
        "decode_discrete_actions",
        "encode_discrete_actions",
        "encoded_action_dim",
        "episode_split",
        "fit_linear_model",
        "fit_predictor",
        "fit_transition_model",
        "load_predictor",
        "mountain_car_task",
        "pool",
        "prediction_errors",
        "reference_predictors",
        "save_predictor",
        "select_predictor",
        "transition_loss",
    }
)
"""Names this package exported before the learned dynamics models moved to
:mod:`frugalrl.models` (issue 20); they resolve through :func:`__getattr__` with a warning."""


def __getattr__(name: str) -> Any:
    if name in MOVED_TO_MODELS:
        warnings.warn(
            f"frugalrl.transfer.{name} is a learned-dynamics-model name: import it from "
            f"frugalrl.models (frugalrl.transfer keeps only the mappings and corrections)",
            DeprecationWarning,
            stacklevel=2,
        )
        return getattr(_models, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = [
    "CORRECTIONS",
    "AutoencoderLoss",
    "Discriminator",
    "FittedMapping",
    "GAANConfig",
    "GAANHistory",
    "GAANResult",
    "GWConfig",
    "Mapping",
    "MappingConfig",
    "SourceCorrection",
    "StructuredMapping",
    "StructuredMappingConfig",
    "TripletAutoencoder",
    "autoencoder_loss",
    "discriminator_accuracy",
    "discriminator_loss",
    "fit_finetuned",
    "fit_gaan",
    "fit_mapping",
    "fit_multi_source",
    "fit_pooled",
    "fit_source_correction",
    "fit_structured",
    "load_mapping",
    "load_transition_model",
    "make_negatives",
    "pretrain_discriminator",
    "save_mapping",
    "save_transition_model",
]
