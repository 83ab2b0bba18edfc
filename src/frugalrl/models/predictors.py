"""Transition predictors and their prediction error (thesis §4.3.2.1; SPEC §8).

A :class:`Predictor` is anything with ``predict(obs, acts) -> next_obs`` on numpy batches: the
learned :class:`~frugalrl.models.TransitionModel`, and two reference predictors that every
prediction-error report sets beside it, fitted on the same data:

- :class:`PersistencePredictor`: ``ŝ' = s`` (on continuous Mountain Car random-exploration data it
  already has a median error of about 0.0105 on normalized triplets);
- :class:`LinearPredictor`: ``ŝ' = W [s; a; 1]``, least squares (:func:`fit_linear_model`).

:func:`prediction_errors` is the per-sample error ``‖T(s, a) − s'‖²₂`` of §4.3.2.1, on normalized
triplets.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from frugalrl._validation import FloatArray, as_float_array, check_positive
from frugalrl.data.types import Triplets
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError

__all__ = [
    "LinearPredictor",
    "PersistencePredictor",
    "Predictor",
    "compare_predictors",
    "fit_linear_model",
    "prediction_errors",
    "reference_predictors",
]


@runtime_checkable
class Predictor(Protocol):
    """Predicts next states: ``predict((n, d_s), (n, d_a)) -> (n, d_s)``."""

    def predict(self, obs: FloatArray, acts: FloatArray) -> FloatArray:
        """Predicted next states, one row per input row."""
        ...


@dataclass(frozen=True)
class PersistencePredictor:
    """The reference ``ŝ' = s`` ("nothing changes")."""

    def predict(self, obs: FloatArray, acts: FloatArray) -> FloatArray:
        """Return a copy of ``obs``."""
        obs = as_float_array("obs", obs, ndim=2)
        acts = as_float_array("acts", acts, ndim=2)
        if acts.shape[0] != obs.shape[0]:
            raise ShapeError(f"obs has {obs.shape[0]} rows but acts has {acts.shape[0]}")
        return obs.copy()


@dataclass(frozen=True, eq=False)
class LinearPredictor:
    """Affine model ``ŝ' = [s, a, 1] W``."""

    weights: FloatArray
    """(d_s + d_a + 1, d_s) coefficients; the last row is the intercept."""
    obs_dim: int
    """State dimension ``d_s``."""
    act_dim: int
    """Action dimension ``d_a``."""

    def __post_init__(self) -> None:
        w = as_float_array("weights", self.weights, ndim=2)
        if w.shape != (self.obs_dim + self.act_dim + 1, self.obs_dim):
            raise ShapeError(
                f"weights must have shape {(self.obs_dim + self.act_dim + 1, self.obs_dim)}, "
                f"got {w.shape}"
            )
        w = w.copy()
        w.setflags(write=False)
        object.__setattr__(self, "weights", w)

    def predict(self, obs: FloatArray, acts: FloatArray) -> FloatArray:
        """Predicted next states ``[s, a, 1] W``."""
        obs = as_float_array("obs", obs, ndim=2)
        acts = as_float_array("acts", acts, ndim=2)
        if obs.shape[1] != self.obs_dim or acts.shape[1] != self.act_dim:
            raise ShapeError(
                f"linear model expects obs with {self.obs_dim} and acts with {self.act_dim} "
                f"columns, got {obs.shape[1]} and {acts.shape[1]}"
            )
        if acts.shape[0] != obs.shape[0]:
            raise ShapeError(f"obs has {obs.shape[0]} rows but acts has {acts.shape[0]}")
        w = self.weights
        out: FloatArray = obs @ w[: self.obs_dim] + acts @ w[self.obs_dim : -1] + w[-1]
        return out


def fit_linear_model(triplets: Triplets, *, ridge: float = 0.0) -> LinearPredictor:
    """Least-squares affine predictor ``min_W Σ ‖[s, a, 1] W − s'‖² + ridge ‖W_{s,a}‖²``.

    With ``ridge = 0`` it is the minimum-norm least-squares solution (so fewer rows than
    coefficients still give a model); the intercept is never penalized.
    """
    triplets = _check_triplets(triplets).require_nonempty()
    ridge = check_positive("ridge", ridge, strict=False)
    n = len(triplets)
    X = np.hstack([triplets.obs, triplets.acts, np.ones((n, 1))])
    W = ridge_least_squares(X, triplets.next_obs, ridge, penalize_last=False)
    return LinearPredictor(W, triplets.obs_dim, triplets.act_dim)


def ridge_least_squares(
    X: FloatArray, Y: FloatArray, ridge: float, *, penalize_last: bool = True
) -> FloatArray:
    """``argmin_W ‖X W − Y‖² + ridge ‖W‖²`` (minimum-norm least squares for ``ridge = 0``);
    ``penalize_last=False`` leaves the last row of ``W`` (an intercept) unpenalized."""
    if ridge > 0:
        reg = np.sqrt(ridge) * np.eye(X.shape[1])
        if not penalize_last:
            reg = reg[:-1]
        X = np.vstack([X, reg])
        Y = np.vstack([Y, np.zeros((reg.shape[0], Y.shape[1]))])
    W, *_ = np.linalg.lstsq(X, Y, rcond=None)
    return np.asarray(W, dtype=np.float64)


def prediction_errors(predictor: Predictor, triplets: Triplets) -> FloatArray:
    """Per-sample prediction error ``‖T(s, a) − s'‖²₂`` (§4.3.2.1), shape (n,).

    Use normalized triplets, as the thesis does, so that each state column weighs the same.
    """
    triplets = _check_triplets(triplets)
    if not isinstance(predictor, Predictor):
        raise ParameterError(
            f"predictor must have a predict(obs, acts) method, got {type(predictor).__name__}"
        )
    pred = np.asarray(predictor.predict(triplets.obs, triplets.acts), dtype=np.float64)
    if pred.shape != triplets.next_obs.shape:
        raise ShapeError(
            f"predictor returned shape {pred.shape}, expected {triplets.next_obs.shape}"
        )
    if not np.all(np.isfinite(pred)):
        raise NonFiniteError("the predictor returned NaN or infinite next states")
    errors: FloatArray = np.sum((pred - triplets.next_obs) ** 2, axis=1)
    return errors


def reference_predictors(train: Triplets, *, ridge: float = 0.0) -> dict[str, Predictor]:
    """The two references of SPEC §8 for a model trained on ``train``: ``"persistence"`` and
    ``"linear"`` (least squares on the same triplets)."""
    return {
        "persistence": PersistencePredictor(),
        "linear": fit_linear_model(train, ridge=ridge),
    }


def compare_predictors(
    predictors: Mapping[str, Predictor], test: Triplets
) -> dict[str, FloatArray]:
    """Per-sample errors of each named predictor on the same test triplets."""
    if not predictors:
        raise ParameterError("no predictors to compare")
    return {name: prediction_errors(p, test) for name, p in predictors.items()}


def _check_triplets(triplets: object) -> Triplets:
    if not isinstance(triplets, Triplets):
        raise ParameterError(
            f"expected frugalrl.data.Triplets, got {type(triplets).__name__}; build one with "
            "Triplets(obs, acts, next_obs)"
        )
    return triplets
