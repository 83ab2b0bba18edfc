"""Transfer in the same state and action spaces: a source model corrected by the target rows,
and naive pooling (issue 17; the sim-to-real residual-model literature, e.g. ReDRAW, L4DC 2026).

When source and target share their spaces and differ in their physics (a pendulum with another
gravity or mass), the source's many rows pin down the *shape* of the dynamics and the few
target rows only need to say how the target differs. With a source model ``f_S`` (fitted on the
source rows, in env units) and ``L`` target rows:

    ŝ' = f_S(s, a) + [s, a, f_S(s, a), 1] W,
    W = argmin Σ_target ‖[s, a, f_S(s, a), 1] W − (s' − f_S(s, a))‖² + ridge ‖W‖²

(:func:`fit_source_correction`): a linear correction of the residual, so ``d_s + d_a + d_s + 1``
coefficients per state column — well determined from a few dozen rows. ``ridge`` pulls the
correction toward zero, i.e. toward the source model, which is the right prior when ``L`` is
tiny. :func:`fit_pooled` is the baseline that needs no modelling choice: one model fitted on the
target rows and the raw source rows together.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.data.types import Triplets
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError
from frugalrl.models.predictors import Predictor, ridge_least_squares
from frugalrl.models.target_models import PredictorSpec, TargetModel, fit_predictor

__all__ = ["SourceCorrection", "fit_pooled", "fit_source_correction"]


def _features(
    source: Predictor, obs: FloatArray, acts: FloatArray
) -> tuple[FloatArray, FloatArray]:
    base = np.asarray(source.predict(obs, acts), dtype=np.float64)
    if base.shape != obs.shape:
        raise ShapeError(f"the source model predicts shape {base.shape}, expected {obs.shape}")
    if not np.isfinite(base).all():
        raise NonFiniteError("the source model predicted NaN or infinite next states")
    x = np.hstack([obs, acts, base, np.ones((obs.shape[0], 1))])
    return x, base


@dataclass(frozen=True, eq=False)
class SourceCorrection:
    """``ŝ' = f_S(s, a) + [s, a, f_S(s, a), 1] W`` in env units (see the module docstring)."""

    source: Predictor
    """The source model ``f_S`` (env units)."""
    weights: FloatArray
    """(2 d_s + d_a + 1, d_s) coefficients of the residual correction."""
    obs_dim: int
    """State dimension."""
    act_dim: int
    """Action dimension."""

    def predict(self, obs: FloatArray, acts: FloatArray) -> FloatArray:
        """Corrected next states for (n, d_s) states and (n, d_a) actions in env units."""
        o = as_float_array("obs", obs, ndim=2)
        a = as_float_array("acts", acts, ndim=2)
        if o.shape[1] != self.obs_dim or a.shape[1] != self.act_dim or o.shape[0] != a.shape[0]:
            raise ShapeError(
                f"expected (n, {self.obs_dim}) states and (n, {self.act_dim}) actions, got "
                f"{o.shape} and {a.shape}"
            )
        x, base = _features(self.source, o, a)
        out: FloatArray = base + x @ self.weights
        return out


def fit_source_correction(
    source: Predictor, target: Triplets, *, ridge: float = 1e-6
) -> SourceCorrection:
    """Fit the linear residual correction of ``source`` on the target rows (module docstring).

    Raises:
        ParameterError: ``target`` is not Triplets, ``ridge`` is negative or not finite.
        ShapeError: the source model does not predict the target's states.
    """
    if not isinstance(target, Triplets):
        raise ParameterError(f"target must be Triplets, got {type(target).__name__}")
    if not isinstance(source, Predictor):
        raise ParameterError(f"source must have predict(obs, acts), got {type(source).__name__}")
    if not (isinstance(ridge, int | float) and np.isfinite(ridge) and ridge >= 0):
        raise ParameterError(f"ridge must be a finite number >= 0, got {ridge!r}")
    target.require_nonempty()
    x, base = _features(source, target.obs, target.acts)
    w = ridge_least_squares(x, target.next_obs - base, float(ridge))
    return SourceCorrection(source, w, target.obs_dim, target.act_dim)


def fit_pooled(
    spec: PredictorSpec, source: Triplets, target: Triplets, *, seed: int, task: str | None = None
) -> TargetModel:
    """Naive pooling: one model of class ``spec`` fitted on the target and source rows together
    (same spaces only), normalized on the pooled rows."""
    for name, rows in (("source", source), ("target", target)):
        if not isinstance(rows, Triplets):
            raise ParameterError(f"{name} must be Triplets, got {type(rows).__name__}")
    if (source.obs_dim, source.act_dim) != (target.obs_dim, target.act_dim):
        raise ShapeError(
            f"pooling needs the same spaces: the source has ({source.obs_dim}, {source.act_dim}) "
            f"state/action columns, the target ({target.obs_dim}, {target.act_dim}); map the "
            "source first (frugalrl.transfer.fit_gaan)"
        )
    return fit_predictor(
        spec,
        Triplets.concatenate([target, source]),
        seed=seed,
        task=task,
        info={"target_rows": len(target), "source_rows": len(source), "method": "pooling"},
    )
