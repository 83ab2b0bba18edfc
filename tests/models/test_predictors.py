"""Prediction errors (§4.3.2.1) and the persistence / linear reference predictors (SPEC §8)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from frugalrl.data.types import Triplets
from frugalrl.errors import EmptyDataError, NonFiniteError, ParameterError, ShapeError
from frugalrl.models import (
    LinearPredictor,
    PersistencePredictor,
    Predictor,
    TransitionModel,
    compare_predictors,
    fit_linear_model,
    prediction_errors,
    reference_predictors,
)


def test_persistence_error_is_squared_step_length(rng: np.random.Generator, domains: Any) -> None:
    tr = domains.target(50, rng)
    err = prediction_errors(PersistencePredictor(), tr)
    np.testing.assert_allclose(err, np.sum((tr.next_obs - tr.obs) ** 2, axis=1))
    assert err.shape == (50,)


def test_linear_model_recovers_linear_dynamics(rng: np.random.Generator, domains: Any) -> None:
    tr = domains.target(30, rng)
    lin = fit_linear_model(tr)
    np.testing.assert_allclose(lin.weights[:2], domains.A.T, atol=1e-10)
    np.testing.assert_allclose(lin.weights[2:3], domains.B.T, atol=1e-10)
    np.testing.assert_allclose(lin.weights[3], 0.0, atol=1e-10)
    assert np.max(prediction_errors(lin, domains.target(20, rng))) < 1e-20


def test_ridge_shrinks_but_keeps_intercept(rng: np.random.Generator, domains: Any) -> None:
    tr = domains.target(30, rng)
    shifted = Triplets(tr.obs, tr.acts, tr.next_obs + 5.0)
    big = fit_linear_model(shifted, ridge=1e6)
    assert np.abs(big.weights[:3]).max() < 1e-3
    np.testing.assert_allclose(big.weights[3], shifted.next_obs.mean(axis=0), rtol=1e-2)


def test_underdetermined_linear_fit_still_predicts(rng: np.random.Generator, domains: Any) -> None:
    lin = fit_linear_model(domains.target(2, rng))
    assert np.all(np.isfinite(lin.predict(np.zeros((3, 2)), np.zeros((3, 1)))))


def test_predictor_protocol_and_comparison(rng: np.random.Generator, domains: Any) -> None:
    tr = domains.target(40, rng)
    model = TransitionModel(2, 1)
    assert isinstance(model, Predictor)
    refs = reference_predictors(tr)
    assert set(refs) == {"persistence", "linear"}
    table = compare_predictors({"model": model, **refs}, tr)
    assert {k: v.shape for k, v in table.items()} == {k: (40,) for k in table}
    assert np.median(table["linear"]) < np.median(table["persistence"])


class _Bad:
    def __init__(self, out: np.ndarray) -> None:
        self.out = out

    def predict(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        return self.out


def test_bad_inputs(rng: np.random.Generator, domains: Any) -> None:
    tr = domains.target(5, rng)
    with pytest.raises(ShapeError, match="returned shape"):
        prediction_errors(_Bad(np.zeros((5, 3))), tr)
    with pytest.raises(NonFiniteError, match="NaN"):
        prediction_errors(_Bad(np.full((5, 2), np.nan)), tr)
    with pytest.raises(ParameterError, match="predict"):
        prediction_errors(object(), tr)  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="Triplets"):
        prediction_errors(PersistencePredictor(), tr.stacked())  # type: ignore[arg-type]
    with pytest.raises(EmptyDataError):
        fit_linear_model(tr[:0])
    with pytest.raises(ParameterError, match="ridge"):
        fit_linear_model(tr, ridge=-1.0)
    with pytest.raises(ShapeError, match="columns"):
        LinearPredictor(np.zeros((4, 2)), 2, 1).predict(np.zeros((1, 3)), np.zeros((1, 1)))
    with pytest.raises(ShapeError, match="weights"):
        LinearPredictor(np.zeros((3, 2)), 2, 1)
    with pytest.raises(NonFiniteError):
        PersistencePredictor().predict(np.array([[np.nan, 0.0]]), np.zeros((1, 1)))
    with pytest.raises(ParameterError, match="no predictors"):
        compare_predictors({}, tr)
