"""Learned dynamics models of a target system (thesis §4.3; SPEC §6).

Fit a model of the target's transitions ``(s, a) → s'`` on its triplets and use it in place of
the system:

- target-model classes (persistence, linear LS, s′/Δs MLPs, linear + residual MLP, bootstrap
  ensembles) fitted by :func:`fit_predictor` from a :class:`PredictorSpec` into a
  :class:`TargetModel` that predicts in the env's units, saved as one bundle
  (:func:`save_predictor` / :func:`load_predictor`, ``ModelEnv.load(dir)``);
  :func:`select_predictor` and :func:`recommend` choose one on validation data
  (:func:`episode_split`, :func:`split_by_episode`);
- the branched-MLP :class:`TransitionModel` of Fig. 4.2 and its training
  :func:`fit_transition_model` (:class:`TransitionModelConfig`, :class:`NetworkConfig`,
  :class:`TrainSettings`);
- :func:`prediction_errors` with the persistence and linear references (§4.3.2.1), and the test
  sets of :func:`build_test_sets` / :func:`uniform_box_triplets`;
- tasks (:class:`TaskSpec`, :func:`task_for`: Mountain Car, Pendulum, the LQG envs, your own):
  the known reward, termination, start states and bounds, and named planning shapings;
- :class:`ModelEnv` / :class:`ModelVecEnv` turn a learned model into an environment of its task
  (given, or recorded in the bundle) that stable-baselines3 trains in unchanged; importing this
  package registers ``ModelEnv`` with Gymnasium as ``frugalrl/ModelEnv-v0``.

The inter-task mappings that produce synthetic target data for these models (GAAN, structured
maps, GW) are :mod:`frugalrl.transfer`, which builds on this package; nothing here imports it.
"""

from __future__ import annotations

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
    UncertaintyGuard,
    recorded_task,
    resolve_task,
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
from frugalrl.models.recommend import (
    Candidate,
    Split,
    fit_candidates,
    recommend,
    split_by_episode,
    target_only_specs,
)
from frugalrl.models.target_models import (
    PREDICTOR_KINDS,
    ActionEncoding,
    CorrectedCore,
    PredictorSpec,
    Selection,
    TargetModel,
    episode_split,
    fit_predictor,
    load_predictor,
    save_predictor,
    select_predictor,
)
from frugalrl.models.tasks import (
    SHAPINGS,
    TaskSpec,
    inverted_pendulum_task,
    known_tasks,
    lqg_task,
    mountain_car_task,
    pendulum_task,
    register_task,
    task_for,
)
from frugalrl.models.testsets import (
    TEST_SET_NAMES,
    box_triplets_of,
    build_test_sets,
    goal_trajectory_triplets,
    random_exploration_test_triplets,
    simulator_mismatch,
    step_from_states,
    uniform_box_triplets,
)
from frugalrl.models.training import fit_transition_model, pool, transition_loss

__all__ = [
    "MODEL_ENV_ID",
    "PREDICTOR_KINDS",
    "SHAPINGS",
    "TEST_SET_NAMES",
    "ActionEncoding",
    "ArrayNormalizer",
    "BranchedMLP",
    "Candidate",
    "CorrectedCore",
    "IdentityNormalizer",
    "LinearPredictor",
    "ModelEnv",
    "ModelVecEnv",
    "NetworkConfig",
    "PersistencePredictor",
    "Predictor",
    "PredictorSpec",
    "Selection",
    "Split",
    "TargetModel",
    "TaskSpec",
    "TrainSettings",
    "TransitionModel",
    "TransitionModelConfig",
    "TripletDims",
    "UncertaintyGuard",
    "box_triplets_of",
    "build_test_sets",
    "compare_predictors",
    "decode_discrete_actions",
    "encode_discrete_actions",
    "encoded_action_dim",
    "episode_split",
    "fit_candidates",
    "fit_linear_model",
    "fit_predictor",
    "fit_transition_model",
    "goal_trajectory_triplets",
    "inverted_pendulum_task",
    "known_tasks",
    "load_predictor",
    "lqg_task",
    "mountain_car_task",
    "pendulum_task",
    "pool",
    "prediction_errors",
    "random_exploration_test_triplets",
    "recommend",
    "recorded_task",
    "reference_predictors",
    "register_task",
    "resolve_task",
    "save_predictor",
    "select_predictor",
    "simulator_mismatch",
    "split_by_episode",
    "step_from_states",
    "target_only_specs",
    "task_for",
    "transition_loss",
    "uniform_box_triplets",
]
