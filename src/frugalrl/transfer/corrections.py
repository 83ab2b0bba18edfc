"""Transfer in the same state and action spaces: a source model corrected or fine-tuned on the
target rows, and naive pooling (issue 17; the sim-to-real residual-model literature, e.g.
ReDRAW, L4DC 2026).

When source and target share their spaces and differ in their physics (a pendulum with another
gravity or mass), the source's many rows pin down the *shape* of the dynamics and the few
target rows only need to say how the target differs. With a source model ``f_S`` and ``L``
target rows:

- :func:`fit_source_correction` (``residual="linear"``):

      ŝ' = f_S(s, a) + [s, a, f_S(s, a), 1] W,
      W = argmin Σ_target ‖[s, a, f_S(s, a), 1] W − (s' − f_S(s, a))‖² + ridge ‖W‖²

  a linear correction of the residual, ``2 d_s + d_a + 1`` coefficients per state column — well
  determined from a few dozen rows. ``ridge`` pulls the correction toward zero, i.e. toward the
  source model, the right prior when ``L`` is tiny. ``residual="mlp"`` adds a small Δs network
  fitted to what the linear correction leaves (scaled per column as the ``linear_residual``
  class is), for shifts a linear correction cannot express.
- :func:`fit_finetuned`: the source MLP's weights as the initialization of the target-only
  training (the same epochs and learning rate).
- :func:`fit_pooled`: the baseline that needs no modelling choice, one model fitted on the target
  rows and the raw source rows together.

For a source fitted with :func:`~frugalrl.models.fit_predictor` (a
:class:`~frugalrl.models.TargetModel`) every function returns a ``TargetModel`` — in the source's
normalization, with its task — that :func:`~frugalrl.models.save_predictor` saves as a bundle
and the planners of :mod:`frugalrl.control` run on. Any other ``predict(obs, acts)`` source (your
own simulator, in env units) gets a :class:`SourceCorrection`, which plans but is not saved.
For different spaces, map the source into the target first (:func:`frugalrl.transfer.fit_gaan`,
:func:`~frugalrl.transfer.fit_mapping`) and correct the model of the mapped rows.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal, overload

import numpy as np

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.data.types import Triplets
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError
from frugalrl.models.config import TransitionModelConfig
from frugalrl.models.networks import TransitionModel
from frugalrl.models.predictors import Predictor, ridge_least_squares
from frugalrl.models.target_models import (
    CorrectedCore,
    PredictorSpec,
    TargetModel,
    fit_predictor,
)

__all__ = [
    "CORRECTIONS",
    "SourceCorrection",
    "fit_finetuned",
    "fit_pooled",
    "fit_source_correction",
]

Residual = Literal["linear", "mlp"]
CORRECTIONS: tuple[str, ...] = ("linear", "mlp")
"""The residual kinds of :func:`fit_source_correction`."""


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
    """``ŝ' = f_S(s, a) + [s, a, f_S(s, a), 1] W`` in env units, for a source that is not a
    :class:`~frugalrl.models.TargetModel` (see the module docstring); not savable."""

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


def _check_common(source: object, target: object, ridge: object) -> None:
    if not isinstance(target, Triplets):
        raise ParameterError(f"target must be Triplets, got {type(target).__name__}")
    if not isinstance(source, Predictor):
        raise ParameterError(f"source must have predict(obs, acts), got {type(source).__name__}")
    if not (
        isinstance(ridge, int | float)
        and not isinstance(ridge, bool)
        and np.isfinite(ridge)
        and ridge >= 0
    ):
        raise ParameterError(f"ridge must be a finite number >= 0, got {ridge!r}")
    target.require_nonempty()
    if isinstance(source, TargetModel) and (source.obs_dim, source.act_dim) != (
        target.obs_dim,
        target.act_dim,
    ):
        raise ShapeError(
            f"the source model is for ({source.obs_dim}, {source.act_dim}) state/action "
            f"columns, the target rows have ({target.obs_dim}, {target.act_dim}); map the "
            "source into the target first (frugalrl.transfer.fit_gaan)"
        )


def _in_model_units(model: TargetModel, rows: Triplets) -> Triplets:
    """``rows`` (env units) as the model's core sees them: encoded actions, normalized."""
    acts = model.action_encoding.encode(rows.acts)
    if model.normalizer is None:
        return Triplets(rows.obs, acts, rows.next_obs)
    return model.normalizer.transform(Triplets(rows.obs, acts, rows.next_obs))


@overload
def fit_source_correction(
    source: TargetModel,
    target: Triplets,
    *,
    ridge: float = ...,
    residual: Residual = ...,
    transition: TransitionModelConfig | None = ...,
    seed: int = ...,
) -> TargetModel: ...
@overload
def fit_source_correction(
    source: Predictor,
    target: Triplets,
    *,
    ridge: float = ...,
    residual: Residual = ...,
    transition: TransitionModelConfig | None = ...,
    seed: int = ...,
) -> TargetModel | SourceCorrection: ...
def fit_source_correction(
    source: Predictor,
    target: Triplets,
    *,
    ridge: float = 1e-6,
    residual: Residual = "linear",
    transition: TransitionModelConfig | None = None,
    seed: int = 0,
) -> TargetModel | SourceCorrection:
    """Correct ``source`` by the target rows ``target`` (env units; module docstring).

    A :class:`~frugalrl.models.TargetModel` source gives a savable ``TargetModel`` whose core is
    a :class:`~frugalrl.models.CorrectedCore` (the correction fitted in the source's
    normalization); ``residual="mlp"`` adds the residual network (trained with ``transition``,
    default the source's own training settings, and ``seed``). Any other source gives a
    linear :class:`SourceCorrection` in env units.

    Raises:
        ParameterError: ``target`` is not Triplets, ``ridge`` is negative or not finite, an
            unknown ``residual``, ``residual="mlp"`` for a source that is not a TargetModel.
        ShapeError: the source model does not predict the target's states.
        NonFiniteError: the source model predicts NaN or infinite states on the target rows.
    """
    _check_common(source, target, ridge)
    if residual not in CORRECTIONS:
        raise ParameterError(f"residual must be one of {list(CORRECTIONS)}, got {residual!r}")
    if not isinstance(source, TargetModel):
        if residual != "linear":
            raise ParameterError(
                "residual='mlp' needs a source fitted with fit_predictor (a TargetModel)"
            )
        x, base = _features(source, target.obs, target.acts)
        w = ridge_least_squares(x, target.next_obs - base, float(ridge))
        return SourceCorrection(source, w, target.obs_dim, target.act_dim)
    from frugalrl.models.training import fit_transition_model

    rows = _in_model_units(source, target)
    x, base = _features(source.core, rows.obs, rows.acts)
    w = ridge_least_squares(x, rows.next_obs - base, float(ridge))
    net, scale = None, None
    if residual == "mlp":
        cfg = transition if transition is not None else source.spec.transition
        left = rows.next_obs - (base + x @ w)
        spread = left.std(axis=0)
        live = spread > 1e-12
        scaled = Triplets(rows.obs, rows.acts, rows.obs + left / np.where(live, spread, 1.0))
        net, _ = fit_transition_model(scaled, replace(cfg, predict_delta=True), seed=seed)
        scale = np.where(live, spread, 0.0)
    info = {
        **{k: v for k, v in source.info.items() if k == "task"},
        "method": f"source + {residual} correction",
        "source": dict(source.info),
        "target_rows": len(target),
        "ridge": float(ridge),
    }
    core = CorrectedCore(source.core, w, net, scale)
    return replace(source, core=core, info=info)


def fit_finetuned(
    source: TargetModel,
    target: Triplets,
    *,
    transition: TransitionModelConfig | None = None,
    seed: int = 0,
) -> TargetModel:
    """The source MLP fine-tuned on the target rows (env units): its weights start the (4.30)
    training of ``transition`` (default: the source's own settings) on the target rows,
    normalized with the source's normalizer.

    Raises:
        ParameterError: ``source`` is not a TargetModel whose core is one MLP (``mlp`` or
            ``mlp_delta``, no ensemble), ``target`` is not Triplets.
        ShapeError: other dimensions than the source model's.
    """
    if not isinstance(source, TargetModel) or not isinstance(source.core, TransitionModel):
        raise ParameterError(
            "fine-tuning needs a source fitted with fit_predictor whose model is one MLP "
            "(kind 'mlp' or 'mlp_delta', ensemble_size 1)"
        )
    _check_common(source, target, 0.0)
    from frugalrl.models.training import fit_transition_model

    cfg = transition if transition is not None else source.spec.transition
    cfg = replace(cfg, predict_delta=source.core.predict_delta)
    net, _ = fit_transition_model(_in_model_units(source, target), cfg, seed=seed, init=source.core)
    info = {
        **{k: v for k, v in source.info.items() if k == "task"},
        "method": "source fine-tuned",
        "source": dict(source.info),
        "target_rows": len(target),
    }
    return replace(source, core=net, info=info)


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
