"""Source model + residual correction, and pooling (frugalrl.transfer.corrections; issue 17)."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.data.types import Triplets
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError
from frugalrl.models import LinearPredictor, PredictorSpec, fit_linear_model
from frugalrl.transfer import fit_pooled, fit_source_correction


def _rows(A: np.ndarray, B: np.ndarray, n: int, seed: int) -> Triplets:
    rng = np.random.default_rng(seed)
    s, a = rng.uniform(-1, 1, (n, A.shape[0])), rng.uniform(-1, 1, (n, B.shape[1]))
    return Triplets(s, a, s @ A.T + a @ B.T)


A_S = np.array([[1.0, 0.1], [-0.2, 0.9]])
B_S = np.array([[0.0], [0.5]])
A_T = np.array([[1.0, 0.1], [-0.35, 0.9]])  # the target: another "gravity"
B_T = np.array([[0.0], [0.8]])


def test_a_linear_correction_recovers_a_linearly_changed_target_from_few_rows() -> None:
    source = fit_linear_model(_rows(A_S, B_S, 500, 0))
    target = _rows(A_T, B_T, 12, 1)  # 12 rows, 7 coefficients per state column
    corrected = fit_source_correction(source, target, ridge=0.0)
    test = _rows(A_T, B_T, 200, 2)
    err = np.abs(corrected.predict(test.obs, test.acts) - test.next_obs).max()
    assert err < 1e-8
    source_err = np.abs(source.predict(test.obs, test.acts) - test.next_obs).max()
    assert source_err > 0.1  # the source alone is wrong: the correction did the work


def test_ridge_pulls_the_correction_toward_the_source() -> None:
    source = fit_linear_model(_rows(A_S, B_S, 500, 0))
    target = _rows(A_T, B_T, 3, 1)
    strong = fit_source_correction(source, target, ridge=1e6)
    assert np.abs(strong.weights).max() < 1e-3
    test = _rows(A_T, B_T, 50, 2)
    np.testing.assert_allclose(
        strong.predict(test.obs, test.acts), source.predict(test.obs, test.acts), atol=1e-3
    )


def test_pooling_fits_one_model_on_both_and_refuses_other_spaces() -> None:
    source, target = _rows(A_S, B_S, 200, 0), _rows(A_T, B_T, 20, 1)
    pooled = fit_pooled(PredictorSpec("linear"), source, target, seed=0, task=None)
    assert pooled.info["target_rows"] == 20 and pooled.info["source_rows"] == 200
    other = Triplets(np.zeros((5, 3)), np.zeros((5, 1)), np.zeros((5, 3)))
    with pytest.raises(ShapeError, match="same spaces"):
        fit_pooled(PredictorSpec("linear"), other, target, seed=0)


class _NaN:
    def predict(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        return np.full_like(obs, np.nan)


def test_bad_input_is_refused() -> None:
    target = _rows(A_T, B_T, 10, 1)
    source = LinearPredictor(np.zeros((4, 2)), 2, 1)
    with pytest.raises(ParameterError, match="ridge"):
        fit_source_correction(source, target, ridge=-1.0)
    with pytest.raises(ParameterError, match="Triplets"):
        fit_source_correction(source, "rows")  # type: ignore[arg-type]
    with pytest.raises(NonFiniteError, match="source model"):
        fit_source_correction(_NaN(), target)  # type: ignore[arg-type]
    wrong = LinearPredictor(np.zeros((5, 3)), 3, 1)
    with pytest.raises(ShapeError):
        fit_source_correction(wrong, target)
    corrected = fit_source_correction(source, target)
    with pytest.raises(ShapeError, match="expected"):
        corrected.predict(np.zeros((2, 3)), np.zeros((2, 1)))
