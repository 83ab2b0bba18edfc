"""Source model + residual correction, and pooling (frugalrl.transfer.corrections; issue 17)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from frugalrl.data.types import Triplets
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError
from frugalrl.models import (
    CorrectedCore,
    LinearPredictor,
    NetworkConfig,
    PredictorSpec,
    TargetModel,
    TrainSettings,
    TransitionModelConfig,
    fit_linear_model,
    fit_predictor,
    load_predictor,
    save_predictor,
)
from frugalrl.transfer import fit_finetuned, fit_pooled, fit_source_correction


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


# --------------------------------------------------------------------------------------------
# fitted sources (TargetModel): savable corrections, fine-tuning, closed forms


def _tiny_transition(epochs: int = 30) -> TransitionModelConfig:
    return TransitionModelConfig(
        network=NetworkConfig(branch_hidden=(16,), trunk_hidden=(16,)),
        train=TrainSettings(lr=1e-2, batch_size=32, epochs=epochs),
        torch_threads=1,
    )


def _fitted(kind: str, rows: Triplets, epochs: int = 30) -> TargetModel:
    spec = PredictorSpec(kind, transition=_tiny_transition(epochs))  # type: ignore[arg-type]
    return fit_predictor(spec, rows, seed=0, task=None, info={"train_rows": len(rows)})


def test_a_fitted_source_gives_an_exact_savable_correction(tmp_path: Path) -> None:
    source = _fitted("linear", _rows(A_S, B_S, 500, 0))
    target = _rows(A_T, B_T, 12, 1)
    corrected = fit_source_correction(source, target, ridge=0.0)
    assert isinstance(corrected, TargetModel) and isinstance(corrected.core, CorrectedCore)
    assert corrected.info["method"] == "source + linear correction"
    assert corrected.info["target_rows"] == 12
    test = _rows(A_T, B_T, 200, 2)
    pred = corrected.predict(test.obs, test.acts)
    assert np.abs(pred - test.next_obs).max() < 1e-8  # the closed form: exact from 12 rows
    save_predictor(tmp_path / "m", corrected)
    loaded = load_predictor(tmp_path / "m")
    assert isinstance(loaded.core, CorrectedCore)
    np.testing.assert_array_equal(loaded.predict(test.obs, test.acts), pred)


def test_an_mlp_residual_correction_round_trips_and_improves_on_a_nonlinear_shift(
    tmp_path: Path,
) -> None:
    source = _fitted("linear", _rows(A_S, B_S, 500, 0))
    rng = np.random.default_rng(3)
    s, a = rng.uniform(-1, 1, (400, 2)), rng.uniform(-1, 1, (400, 1))
    shift = np.stack([np.zeros(400), 0.3 * np.sin(3 * s[:, 0])], axis=1)  # not linear
    target = Triplets(s, a, s @ A_S.T + a @ B_S.T + shift)
    linear = fit_source_correction(source, target[:300])
    mlp = fit_source_correction(
        source, target[:300], residual="mlp", transition=_tiny_transition(200), seed=0
    )
    assert isinstance(mlp.core, CorrectedCore) and mlp.core.net is not None
    test = target[300:]

    def err(m: TargetModel) -> float:
        return float(
            np.median(np.linalg.norm(m.predict(test.obs, test.acts) - test.next_obs, axis=1))
        )

    assert err(mlp) < 0.7 * err(linear)
    save_predictor(tmp_path / "m", mlp)
    np.testing.assert_array_equal(
        load_predictor(tmp_path / "m").predict(test.obs, test.acts),
        mlp.predict(test.obs, test.acts),
    )
    again = fit_source_correction(
        source, target[:300], residual="mlp", transition=_tiny_transition(200), seed=0
    )
    np.testing.assert_array_equal(
        again.predict(test.obs, test.acts), mlp.predict(test.obs, test.acts)
    )


def test_pooling_a_linear_class_is_least_squares_on_the_joined_rows() -> None:
    source, target = _rows(A_S, B_S, 200, 0), _rows(A_T, B_T, 20, 1)
    pooled = fit_pooled(PredictorSpec("linear", ridge=0.0), source, target, seed=0)
    joined = Triplets.concatenate([target, source])
    x = np.hstack([joined.obs, joined.acts, np.ones((len(joined), 1))])
    w, *_ = np.linalg.lstsq(x, joined.next_obs, rcond=None)
    test = _rows(A_T, B_T, 50, 2)
    xt = np.hstack([test.obs, test.acts, np.ones((50, 1))])
    np.testing.assert_allclose(pooled.predict(test.obs, test.acts), xt @ w, atol=1e-9)


def test_fine_tuning_starts_at_the_source_and_moves_toward_the_target() -> None:
    source = _fitted("mlp_delta", _rows(A_S, B_S, 500, 0), epochs=60)
    target = _rows(A_T, B_T, 200, 1)
    test = _rows(A_T, B_T, 300, 2)
    unchanged = fit_finetuned(source, target, transition=_tiny_transition(0))
    np.testing.assert_allclose(
        unchanged.predict(test.obs, test.acts), source.predict(test.obs, test.acts), atol=1e-6
    )
    tuned = fit_finetuned(source, target, transition=_tiny_transition(60), seed=0)
    assert tuned.info["method"] == "source fine-tuned"

    def err(m: TargetModel) -> float:
        return float(
            np.median(np.linalg.norm(m.predict(test.obs, test.acts) - test.next_obs, axis=1))
        )

    assert err(tuned) < 0.5 * err(source)
    # the source itself is not changed by fine-tuning
    np.testing.assert_allclose(
        unchanged.predict(test.obs, test.acts), source.predict(test.obs, test.acts), atol=1e-6
    )


def test_fitted_source_bad_input_is_refused() -> None:
    linear = _fitted("linear", _rows(A_S, B_S, 100, 0))
    target = _rows(A_T, B_T, 10, 1)
    with pytest.raises(ParameterError, match="one MLP"):
        fit_finetuned(linear, target)
    with pytest.raises(ParameterError, match="residual must be"):
        fit_source_correction(linear, target, residual="cubic")  # type: ignore[arg-type]
    with pytest.raises(ParameterError, match="needs a source fitted"):
        fit_source_correction(LinearPredictor(np.zeros((4, 2)), 2, 1), target, residual="mlp")
    other = Triplets(np.zeros((5, 3)), np.zeros((5, 1)), np.zeros((5, 3)))
    with pytest.raises(ShapeError, match="map the source"):
        fit_source_correction(linear, other)
    with pytest.raises(ParameterError, match="ridge"):
        fit_source_correction(linear, target, ridge=True)  # type: ignore[arg-type]
