"""Cross-domain instance transfer with a generative adversarial autoencoder (GAAN; thesis §4.3,
Algorithm 3, Table 4.2; SPEC §6).

Work on normalized triplets (:class:`frugalrl.data.Triplets`): learn a target transition model
(:func:`fit_transition_model`, 4.30), then an inter-task mapping from a source domain to the target
(:func:`fit_gaan`, 4.29-4.34), use the :class:`Mapping` to turn plentiful source triplets into
synthetic target ones, :func:`pool` them with the few real target triplets, and train a transition
model on the pool. :class:`ModelEnv` / :class:`ModelVecEnv` turn a learned model into an
environment (continuous Mountain Car reward, termination and start states by default) that
stable-baselines3 trains in unchanged; importing this package registers ``ModelEnv`` with Gymnasium
as ``frugalrl/ModelEnv-v0``. :func:`prediction_errors` with the persistence and linear
references measures models (§4.3.2.1). :mod:`frugalrl.transfer.io` saves and loads mappings and
transition models.
:func:`fit_mapping` selects among Algorithm 3 and the dynamics-consistent mappings of
:mod:`frugalrl.transfer.structured` (one state map for ``s`` and ``s'``, an action map; GW
alignment in :mod:`frugalrl.transfer.gw`).
Target-model classes (persistence, linear LS, s′/Δs MLPs, linear + residual MLP, bootstrap
ensembles) are fitted by :func:`fit_predictor` into a :class:`TargetModel` that predicts in the
env's units and is saved as one bundle (:func:`save_predictor` / :func:`load_predictor`,
``ModelEnv.load(dir)``); :func:`select_predictor` chooses one on validation data.

The learned dynamics models (everything above but the mappings: target models, predictors,
:class:`ModelEnv`, bundles, :class:`TransitionModel` and its training) live in
:mod:`frugalrl.models`, which this package builds on; their names are re-exported here.
"""

from __future__ import annotations

# The learned dynamics models (target-model classes, predictors, action encodings, ModelEnv,
# bundles IO, TransitionModel and its config and training) now live in frugalrl.models; they are
# re-exported here under their old names so that existing scripts keep working.
from frugalrl.models.actions import (
    decode_discrete_actions,
    encode_discrete_actions,
    encoded_action_dim,
)
from frugalrl.models.config import NetworkConfig, TrainSettings, TransitionModelConfig
from frugalrl.models.model_env import (
    MODEL_ENV_ID,
    ArrayNormalizer,
    IdentityNormalizer,
    ModelEnv,
    ModelVecEnv,
    TaskSpec,
    UncertaintyGuard,
    mountain_car_task,
)
from frugalrl.models.networks import BranchedMLP, TransitionModel, TripletDims
from frugalrl.models.predictors import (
    LinearPredictor,
    PersistencePredictor,
    Predictor,
    compare_predictors,
    fit_linear_model,
    prediction_errors,
    reference_predictors,
)
from frugalrl.models.target_models import (
    PREDICTOR_KINDS,
    ActionEncoding,
    PredictorSpec,
    Selection,
    TargetModel,
    episode_split,
    fit_predictor,
    load_predictor,
    save_predictor,
    select_predictor,
)
from frugalrl.models.training import fit_transition_model, pool, transition_loss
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

__all__ = [
    "CORRECTIONS",
    "MODEL_ENV_ID",
    "PREDICTOR_KINDS",
    "ActionEncoding",
    "ArrayNormalizer",
    "AutoencoderLoss",
    "BranchedMLP",
    "Discriminator",
    "FittedMapping",
    "GAANConfig",
    "GAANHistory",
    "GAANResult",
    "GWConfig",
    "IdentityNormalizer",
    "LinearPredictor",
    "Mapping",
    "MappingConfig",
    "ModelEnv",
    "ModelVecEnv",
    "NetworkConfig",
    "PersistencePredictor",
    "Predictor",
    "PredictorSpec",
    "Selection",
    "SourceCorrection",
    "StructuredMapping",
    "StructuredMappingConfig",
    "TargetModel",
    "TaskSpec",
    "TrainSettings",
    "TransitionModel",
    "TransitionModelConfig",
    "TripletAutoencoder",
    "TripletDims",
    "UncertaintyGuard",
    "autoencoder_loss",
    "compare_predictors",
    "decode_discrete_actions",
    "discriminator_accuracy",
    "discriminator_loss",
    "encode_discrete_actions",
    "encoded_action_dim",
    "episode_split",
    "fit_finetuned",
    "fit_gaan",
    "fit_linear_model",
    "fit_mapping",
    "fit_multi_source",
    "fit_pooled",
    "fit_predictor",
    "fit_source_correction",
    "fit_structured",
    "fit_transition_model",
    "load_mapping",
    "load_predictor",
    "load_transition_model",
    "make_negatives",
    "mountain_car_task",
    "pool",
    "prediction_errors",
    "pretrain_discriminator",
    "reference_predictors",
    "save_mapping",
    "save_predictor",
    "save_transition_model",
    "select_predictor",
    "transition_loss",
]
