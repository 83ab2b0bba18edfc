"""Target-model classes behind one interface, as self-contained bundles (SPEC §6; issue 8 part 2,
issue 10 "model bundles").

A :class:`TargetModel` is a fitted transition model of the target system that carries
everything needed to use it: its normalizer, dimensions, action encoding and prediction target.
:meth:`TargetModel.predict` takes states and actions **in the env's own units** and returns next
states in the same units, so it is a :class:`~frugalrl.models.Predictor` that
:class:`~frugalrl.models.ModelEnv` steps without any extra normalizer; errors of §4.3.2.1 are
computed on normalized rows by :meth:`TargetModel.normalized` (the model on normalized rows).
:func:`frugalrl.models.save_predictor` / :func:`frugalrl.models.load_predictor` write and
read it as one bundle directory.

Model classes (:data:`PREDICTOR_KINDS`), all fitted on normalized target triplets by
:func:`fit_predictor` from a :class:`PredictorSpec`:

- ``"persistence"``: ``ŝ' = s`` (no parameters; the SPEC §8 reference);
- ``"linear"``: ridge least squares ``ŝ' = W [s; a; 1]``
  (:func:`frugalrl.models.fit_linear_model`);
- ``"mlp"``: the branched MLP of Fig 4.2 predicting ``s'`` (4.30);
- ``"mlp_delta"``: the same network predicting ``Δs = s' − s`` (``ŝ' = s + f(s, a)``);
- ``"linear_residual"``: linear LS plus an MLP fitted to the linear model's residual, scaled per
  column by the residual's standard deviation so that the tiny residual of an almost-linear
  system is not swamped by the network's initial output: ``ŝ' = W [s; a; 1] + σ_r ⊙ f(s, a)``;
- any of them as a **bootstrap ensemble** (``ensemble_size > 1``): member ``k`` is fitted on
  ``n`` rows drawn with replacement (and its own seed); the prediction is the members' mean and
  :meth:`TargetModel.predict_with_disagreement` also returns the disagreement
  ``u(s, a) = ‖std_k f_k(s, a)‖₂`` on normalized rows (the uncertainty MOPO penalizes; Yu et al.
  2020 use the max over members of the predicted std, which a deterministic ensemble does not
  have).

Model choice (:func:`select_predictor`) is made on a validation split of the target data only
(:func:`episode_split`: whole held-out episodes where the data have several, else a trailing
contiguous block of the single trajectory — never random rows of one trajectory).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np
import torch
from numpy.typing import ArrayLike

from frugalrl._io import to_jsonable
from frugalrl._validation import FloatArray, as_float_array
from frugalrl.data.normalize import TripletNormalizer
from frugalrl.data.types import Triplets
from frugalrl.errors import (
    ConfigError,
    DataFormatError,
    EmptyDataError,
    FrugalError,
    NonFiniteError,
    ParameterError,
    ShapeError,
)
from frugalrl.models.actions import encode_discrete_actions
from frugalrl.models.bundles import (
    META_FILE,
    PREDICTOR_FORMAT,
    WEIGHTS_FILE,
    PathLike,
    _action_width,
    _build_fitting,
    _check_normalizer,
    _dims,
    _int_field,
    _load,
    _load_state,
    _model_dims,
    _save,
    _StateReader,
)
from frugalrl.models.config import NetworkConfig, TransitionModelConfig
from frugalrl.models.networks import TransitionModel, TripletDims
from frugalrl.models.predictors import (
    LinearPredictor,
    PersistencePredictor,
    Predictor,
    fit_linear_model,
    prediction_errors,
)

__all__ = [
    "PREDICTOR_KINDS",
    "ActionEncoding",
    "CorrectedCore",
    "EnsembleCore",
    "PredictorKind",
    "PredictorSpec",
    "ResidualCore",
    "Selection",
    "TargetModel",
    "episode_split",
    "fit_predictor",
    "load_predictor",
    "save_predictor",
    "select_predictor",
]

PredictorKind = Literal["persistence", "linear", "mlp", "mlp_delta", "linear_residual"]
PREDICTOR_KINDS: tuple[str, ...] = get_args(PredictorKind)
"""The model classes, in the order tables list them."""
Statistic = Literal["median", "mean"]


@dataclass(frozen=True)
class PredictorSpec:
    """A model class and its hyperparameters (choose them on validation data only)."""

    kind: PredictorKind = "mlp_delta"
    """Model class (see the module docstring)."""
    ridge: float = 1e-8
    """Ridge weight of linear least squares (``"linear"`` and the linear part of
    ``"linear_residual"``); the intercept is not penalized. A tiny default keeps the solution
    unique when there are fewer rows than coefficients."""
    transition: TransitionModelConfig = field(default_factory=TransitionModelConfig)
    """Network and Adam training of the MLP classes (Table 4.2: lr 0.001, batch 100, 100
    epochs); its ``predict_delta`` is set by ``kind``."""
    ensemble_size: int = 1
    """Members of a bootstrap ensemble (1: a single model). Each member is fitted on a bootstrap
    resample of the training rows."""

    def __post_init__(self) -> None:
        if self.kind not in PREDICTOR_KINDS:
            raise ConfigError(f"kind must be one of {list(PREDICTOR_KINDS)}, got {self.kind!r}")
        r = self.ridge
        if isinstance(r, bool) or not isinstance(r, int | float) or not np.isfinite(r) or r < 0:
            raise ConfigError(f"ridge must be a finite number >= 0, got {r!r}")
        if not isinstance(self.transition, TransitionModelConfig):
            raise ConfigError("transition must be a TransitionModelConfig")
        k = self.ensemble_size
        if isinstance(k, bool) or not isinstance(k, int) or k < 1:
            raise ConfigError(f"ensemble_size must be an integer >= 1, got {k!r}")
        if k > 1 and self.kind == "persistence":
            raise ConfigError("an ensemble of persistence models is persistence; use size 1")

    @property
    def label(self) -> str:
        """Short name, e.g. ``"mlp_delta"`` or ``"ensemble 5×mlp_delta"``."""
        return (
            self.kind if self.ensemble_size == 1 else f"ensemble {self.ensemble_size}×{self.kind}"
        )

    @property
    def prediction_target(self) -> str:
        """What the learned part predicts: ``"s'"``, ``"delta"`` or ``"residual"`` (``"none"``
        for persistence)."""
        return {
            "persistence": "none",
            "linear": "s'",
            "mlp": "s'",
            "mlp_delta": "delta",
            "linear_residual": "residual",
        }[self.kind]

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {
            "kind": self.kind,
            "ridge": float(self.ridge),
            "transition": self.transition.to_dict(),
            "ensemble_size": self.ensemble_size,
        }

    @classmethod
    def from_dict(cls, data: Any) -> PredictorSpec:
        """Inverse of :meth:`to_dict`; bad input raises :class:`ConfigError`."""
        if not isinstance(data, dict):
            raise ConfigError(f"a predictor spec must be a mapping, got {type(data).__name__}")
        unknown = sorted(set(data) - {"kind", "ridge", "transition", "ensemble_size"})
        if unknown:
            raise ConfigError(f"unknown predictor spec field(s) {unknown}")
        kwargs = dict(data)
        if "transition" in kwargs:
            kwargs["transition"] = TransitionModelConfig.from_dict(kwargs["transition"])
        try:
            return cls(**kwargs)
        except TypeError as exc:
            raise ConfigError(f"invalid predictor spec: {exc}") from None


@dataclass(frozen=True)
class ActionEncoding:
    """How env actions become the model's action columns (before normalization)."""

    scheme: Literal["identity", "signed", "onehot"] = "identity"
    """``"identity"``: Box actions (or stored indices) as they are; ``"signed"`` / ``"onehot"``:
    discrete indices encoded by :func:`frugalrl.models.encode_discrete_actions`."""
    n_actions: int | None = None
    """Number of discrete actions (required unless ``"identity"``)."""

    def __post_init__(self) -> None:
        if self.scheme not in ("identity", "signed", "onehot"):
            raise ConfigError(f"action scheme must be identity/signed/onehot, got {self.scheme!r}")
        n = self.n_actions
        if self.scheme == "identity":
            if n is not None:
                raise ConfigError("the identity action encoding takes no n_actions")
        elif isinstance(n, bool) or not isinstance(n, int) or n < 2:
            raise ConfigError(f"n_actions must be an integer >= 2, got {n!r}")

    def encode(self, acts: FloatArray) -> FloatArray:
        """Env actions (n, ·) → model action columns."""
        if self.scheme == "identity":
            return acts
        assert self.n_actions is not None
        return encode_discrete_actions(acts, self.n_actions, scheme=self.scheme)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {"scheme": self.scheme, "n_actions": self.n_actions}

    @classmethod
    def from_dict(cls, data: Any) -> ActionEncoding:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, dict) or set(data) - {"scheme", "n_actions"}:
            raise ConfigError(f"invalid action encoding {data!r}")
        return cls(**data)


# --------------------------------------------------------------------------------------------
# cores: models on normalized rows


def _rows(obs: ArrayLike, acts: ArrayLike) -> tuple[FloatArray, FloatArray]:
    o = as_float_array("obs", obs, ndim=2)
    a = as_float_array("acts", acts, ndim=2)
    if o.shape[0] != a.shape[0]:
        raise ShapeError(f"obs has {o.shape[0]} rows but acts has {a.shape[0]}")
    return o, a


@dataclass(frozen=True, eq=False)
class ResidualCore:
    """``ŝ' = linear(s, a) + scale ⊙ (net(s, a) − s)`` on normalized rows, where ``net`` is a
    Δs-MLP fitted to the scaled residual (see the module docstring)."""

    linear: LinearPredictor
    """The least-squares part."""
    net: TransitionModel
    """Network with ``predict_delta=True`` whose change output is the scaled residual."""
    scale: FloatArray
    """(d_s,) per-column residual scale ``σ_r``."""

    def predict(self, obs: FloatArray, acts: FloatArray) -> FloatArray:
        """Predicted next states (normalized)."""
        o, a = _rows(obs, acts)
        out: FloatArray = self.linear.predict(o, a) + self.scale * (self.net.predict(o, a) - o)
        return out


@dataclass(frozen=True, eq=False)
class EnsembleCore:
    """Bootstrap ensemble: the mean of the members' predictions (normalized rows)."""

    members: tuple[Predictor, ...]
    """The fitted members (all of one class)."""

    def member_predictions(self, obs: FloatArray, acts: FloatArray) -> FloatArray:
        """(K, n, d_s) predictions of every member."""
        o, a = _rows(obs, acts)
        return np.stack([np.asarray(m.predict(o, a), dtype=np.float64) for m in self.members])

    def predict(self, obs: FloatArray, acts: FloatArray) -> FloatArray:
        """Mean prediction."""
        out: FloatArray = self.member_predictions(obs, acts).mean(axis=0)
        return out

    def predict_with_disagreement(
        self, obs: FloatArray, acts: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Mean prediction and the per-row disagreement ``‖std_k f_k(s, a)‖₂`` (n,)."""
        preds = self.member_predictions(obs, acts)
        spread: FloatArray = np.linalg.norm(preds.std(axis=0), axis=1)
        return preds.mean(axis=0), spread


@dataclass(frozen=True, eq=False)
class CorrectedCore:
    """A source model corrected by target rows, on normalized rows (issue 17; the sim-to-real
    residual-model literature, e.g. ReDRAW, L4DC 2026):

        ŝ' = f_S(s, a) + [s, a, f_S(s, a), 1] W  (+ σ_r ⊙ (g(s, a) − s) with a residual MLP g)

    ``base`` is the source model ``f_S``, ``weights`` the ridge least-squares ``W`` of the linear
    correction; ``net`` (a Δs network) and ``scale`` the optional MLP fitted to what the linear
    correction leaves (scaled per column as :class:`ResidualCore` does)."""

    base: Predictor
    """The source model ``f_S`` (any core but another correction)."""
    weights: FloatArray
    """(2 d_s + d_a + 1, d_s) coefficients of the linear correction."""
    net: TransitionModel | None = None
    """Optional Δs network fitted to the scaled residual left by the linear correction."""
    scale: FloatArray | None = None
    """(d_s,) per-column scale of ``net``'s residual (with ``net`` only)."""

    def __post_init__(self) -> None:
        if isinstance(self.base, CorrectedCore):
            raise ParameterError("the base of a correction cannot itself be a correction")
        if (self.net is None) != (self.scale is None):
            raise ParameterError("a residual network needs its scale, and a scale its network")

    def base_and_linear(self, obs: FloatArray, acts: FloatArray) -> FloatArray:
        """``f_S(s, a) + [s, a, f_S(s, a), 1] W`` (the prediction without the network)."""
        o, a = _rows(obs, acts)
        base = np.asarray(self.base.predict(o, a), dtype=np.float64)
        x = np.hstack([o, a, base, np.ones((o.shape[0], 1))])
        out: FloatArray = base + x @ self.weights
        return out

    def predict(self, obs: FloatArray, acts: FloatArray) -> FloatArray:
        """Predicted next states (normalized)."""
        out = self.base_and_linear(obs, acts)
        if self.net is not None and self.scale is not None:
            o, a = _rows(obs, acts)
            out = out + self.scale * (self.net.predict(o, a) - o)
        return out


# --------------------------------------------------------------------------------------------
# the bundle object


@dataclass(frozen=True, eq=False)
class TargetModel:
    """A fitted target model with its normalizer, dims and action encoding (one bundle).

    ``predict`` works in the env's own units; :meth:`normalized` is the model on normalized rows.
    """

    spec: PredictorSpec
    """Model class and hyperparameters it was fitted with."""
    core: Predictor
    """The model on normalized rows (a ``PersistencePredictor``, ``LinearPredictor``,
    ``TransitionModel``, :class:`ResidualCore` or :class:`EnsembleCore`)."""
    obs_dim: int
    """State dimension ``d_s``."""
    act_dim: int
    """Action dimension in the env's units (before any discrete encoding)."""
    normalizer: TripletNormalizer | None
    """The normalizer of the training data (None: the model was fitted in env units)."""
    action_encoding: ActionEncoding = field(default_factory=ActionEncoding)
    """How env actions become the model's action columns."""
    info: Mapping[str, Any] = field(default_factory=dict)
    """Free JSON-able provenance (training rows, sources, seed), saved in the bundle."""

    def __post_init__(self) -> None:
        if not isinstance(self.spec, PredictorSpec):
            raise ParameterError("spec must be a PredictorSpec")
        if not isinstance(self.core, Predictor):
            raise ParameterError(f"core must have predict(obs, acts), got {type(self.core)}")
        for name in ("obs_dim", "act_dim"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise ShapeError(f"{name} must be a positive integer, got {v!r}")
        if self.normalizer is not None:
            if not isinstance(self.normalizer, TripletNormalizer):
                raise ParameterError("normalizer must be a TripletNormalizer or None")
            if self.normalizer.obs.dim != self.obs_dim:
                raise ShapeError(
                    f"the normalizer is for {self.normalizer.obs.dim} state column(s), the model "
                    f"for {self.obs_dim}"
                )

    @property
    def prediction_target(self) -> str:
        """What the learned part predicts (see :attr:`PredictorSpec.prediction_target`)."""
        return self.spec.prediction_target

    @property
    def is_ensemble(self) -> bool:
        """Whether :meth:`predict_with_disagreement` has a non-zero disagreement."""
        return isinstance(self.core, EnsembleCore)

    def normalized(self) -> Predictor:
        """The model on normalized rows (for errors on normalized triplets, §4.3.2.1)."""
        return self.core

    def _to_model(self, obs: ArrayLike, acts: ArrayLike) -> tuple[FloatArray, FloatArray]:
        o, a = _rows(obs, acts)
        if o.shape[1] != self.obs_dim:
            raise ShapeError(f"the model expects {self.obs_dim} state columns, got {o.shape[1]}")
        if a.shape[1] != self.act_dim:
            raise ShapeError(f"the model expects {self.act_dim} action columns, got {a.shape[1]}")
        a = self.action_encoding.encode(a)
        if self.normalizer is not None:
            o, a = self.normalizer.obs.transform(o), self.normalizer.acts.transform(a)
        return o, a

    def _from_model(self, pred: FloatArray) -> FloatArray:
        if self.normalizer is None:
            return pred
        return self.normalizer.obs.inverse_transform(pred)

    def predict(self, obs: FloatArray, acts: FloatArray) -> FloatArray:
        """Next states in the env's units for (n, d_s) states and (n, d_a) actions in env units."""
        o, a = self._to_model(obs, acts)
        return self._from_model(np.asarray(self.core.predict(o, a), dtype=np.float64))

    @property
    def task(self) -> str | None:
        """The task name recorded when the model was fitted (``info["task"]``), or None."""
        name = self.info.get("task")
        return name if isinstance(name, str) and name else None

    @property
    def members(self) -> int:
        """Number of ensemble members (1 for a single model)."""
        return len(self.core.members) if isinstance(self.core, EnsembleCore) else 1

    def member_predictions(self, obs: FloatArray, acts: FloatArray) -> FloatArray:
        """(K, n, d_s) next states of every ensemble member in the env's units (K = 1 for a
        single model): the trajectory sampling of PETS (Chua et al. 2018) rolls each candidate
        through one member."""
        o, a = self._to_model(obs, acts)
        if isinstance(self.core, EnsembleCore):
            preds = self.core.member_predictions(o, a)
        else:
            preds = np.asarray(self.core.predict(o, a), dtype=np.float64)[None]
        if self.normalizer is None:
            return preds
        k, n, d = preds.shape
        return self._from_model(preds.reshape(k * n, d)).reshape(k, n, d)

    def predict_with_disagreement(
        self, obs: FloatArray, acts: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Next states (env units) and the ensemble disagreement (n,) on normalized rows (zero
        for a single model)."""
        o, a = self._to_model(obs, acts)
        if isinstance(self.core, EnsembleCore):
            pred, spread = self.core.predict_with_disagreement(o, a)
        else:
            pred = np.asarray(self.core.predict(o, a), dtype=np.float64)
            spread = np.zeros(pred.shape[0])
        return self._from_model(pred), spread

    @classmethod
    def fit(
        cls,
        spec: PredictorSpec,
        train: Triplets,
        *,
        seed: int,
        normalizer: TripletNormalizer | Literal["zscore", "minmax"] | None = "zscore",
        train_is_normalized: bool = False,
    ) -> TargetModel:
        """Same as :func:`fit_predictor`."""
        return fit_predictor(
            spec, train, seed=seed, normalizer=normalizer, train_is_normalized=train_is_normalized
        )

    def save(self, path: Any) -> Any:
        """Write the bundle directory (:func:`frugalrl.models.save_predictor`)."""
        return save_predictor(path, self)

    @classmethod
    def load(cls, path: Any) -> TargetModel:
        """Read a bundle directory (:func:`frugalrl.models.load_predictor`)."""
        model: TargetModel = load_predictor(path)
        return model


# --------------------------------------------------------------------------------------------
# fitting


def _seed(seed: object) -> int:
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or int(seed) < 0:
        raise ParameterError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def _fit_core(spec: PredictorSpec, train: Triplets, seed: int) -> Predictor:
    """One model of ``spec.kind`` on normalized ``train`` (no ensemble)."""
    from frugalrl.models.training import fit_transition_model

    kind = spec.kind
    if kind == "persistence":
        return PersistencePredictor()
    if kind == "linear":
        return fit_linear_model(train, ridge=spec.ridge)
    if kind in ("mlp", "mlp_delta"):
        cfg = replace(spec.transition, predict_delta=kind == "mlp_delta")
        model, _ = fit_transition_model(train, cfg, seed=seed)
        return model
    # linear_residual: the Δs network learns the scaled residual (obs + r/σ as its "s'").
    linear = fit_linear_model(train, ridge=spec.ridge)
    resid = train.next_obs - linear.predict(train.obs, train.acts)
    spread = resid.std(axis=0)
    # A column the linear model fits exactly keeps no residual term (scale 0), so the network's
    # leftover output cannot make an exact fit worse.
    live = spread > 1e-12
    target = Triplets(train.obs, train.acts, train.obs + resid / np.where(live, spread, 1.0))
    net, _ = fit_transition_model(target, replace(spec.transition, predict_delta=True), seed=seed)
    return ResidualCore(linear, net, np.where(live, spread, 0.0))


def _normalize(
    train: Triplets,
    normalizer: TripletNormalizer | str | None,
    train_is_normalized: bool,
    encoding: ActionEncoding,
) -> tuple[Triplets, TripletNormalizer | None]:
    if train_is_normalized:
        if not isinstance(normalizer, TripletNormalizer):
            raise ParameterError(
                "train_is_normalized=True needs the TripletNormalizer the data were normalized "
                "with (the bundle must carry it)"
            )
        return train, normalizer
    enc = Triplets(train.obs, encoding.encode(train.acts), train.next_obs)
    if normalizer is None:
        return enc, None
    if isinstance(normalizer, str):
        if normalizer not in ("zscore", "minmax"):
            raise ParameterError(
                "normalizer must be 'zscore', 'minmax', a TripletNormalizer or None"
            )
        norm = TripletNormalizer.from_data(enc, kind=normalizer)
    elif isinstance(normalizer, TripletNormalizer):
        norm = normalizer
    else:
        raise ParameterError(
            f"normalizer must be 'zscore', 'minmax', a TripletNormalizer or None, got "
            f"{type(normalizer).__name__}"
        )
    return norm.transform(enc), norm


def fit_predictor(
    spec: PredictorSpec,
    train: Triplets,
    *,
    seed: int,
    normalizer: TripletNormalizer | Literal["zscore", "minmax"] | None = "zscore",
    train_is_normalized: bool = False,
    action_encoding: ActionEncoding | None = None,
    info: Mapping[str, Any] | None = None,
    task: str | None = None,
) -> TargetModel:
    """Fit a model of class ``spec`` on target triplets and return it as a :class:`TargetModel`.

    ``task`` names the task the rows come from (a Gymnasium id with a built-in
    :class:`~frugalrl.models.TaskSpec`, :func:`~frugalrl.models.task_for`); it is recorded in
    ``info["task"]`` and the bundle, so that ``ModelEnv.load`` and the planners of
    :mod:`frugalrl.control` know the reward and termination without being told.

    ``train`` is in env units, normalized here by ``normalizer`` (``"zscore"`` / ``"minmax"``:
    fitted on ``train``; a :class:`TripletNormalizer`: applied; None: no normalization), or, with
    ``train_is_normalized=True``, already normalized by the given ``normalizer`` (which the
    bundle then carries). MLP losses are (4.30) on normalized rows. Same seed → same model.
    """
    if not isinstance(spec, PredictorSpec):
        raise ParameterError(f"spec must be a PredictorSpec, got {type(spec).__name__}")
    if not isinstance(train, Triplets):
        raise ParameterError(f"train must be Triplets, got {type(train).__name__}")
    train.require_nonempty()
    seed = _seed(seed)
    encoding = action_encoding if action_encoding is not None else ActionEncoding()
    if not isinstance(encoding, ActionEncoding):
        raise ParameterError("action_encoding must be an ActionEncoding")
    act_dim = train.act_dim
    if train_is_normalized and encoding.scheme != "identity":
        raise ParameterError("normalized training rows carry encoded actions; use identity")
    data, norm = _normalize(train, normalizer, train_is_normalized, encoding)
    seeds = np.random.SeedSequence(seed).generate_state(spec.ensemble_size + 1, dtype=np.uint64)
    if spec.ensemble_size == 1:
        core: Predictor = _fit_core(spec, data, int(seeds[0] >> 1))
    else:
        rng = np.random.default_rng(int(seeds[-1] >> 1))
        n = len(data)
        members = []
        for k in range(spec.ensemble_size):
            rows = rng.integers(0, n, size=n)
            members.append(_fit_core(spec, data[rows], int(seeds[k] >> 1)))
        core = EnsembleCore(tuple(members))
    if encoding.scheme != "identity":
        act_dim = train.act_dim  # env actions: the index column
    meta = dict(info or {"train_rows": len(train)})
    if task is not None:
        if not isinstance(task, str) or not task:
            raise ParameterError(f"task must be a task name (a Gymnasium id), got {task!r}")
        meta["task"] = task
    return TargetModel(spec, core, data.obs_dim, act_dim, norm, encoding, meta)


# --------------------------------------------------------------------------------------------
# validation split and model choice


def episode_split(
    episode_lengths: Sequence[int] | ArrayLike,
    val_fraction: float,
    *,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Row indices ``(train, val)`` of a validation split that never separates random rows of
    one trajectory.

    With two or more episodes (``episode_lengths``, in row order), whole episodes are held out —
    drawn at random until at least ``val_fraction`` of the rows are held out (skipping episodes
    that would overshoot it by more than half where a smaller one fits), always keeping one
    episode for training. With a single episode the trailing ``val_fraction`` of its rows (a
    contiguous block at the end of the trajectory) is held out.
    """
    lengths = np.asarray(episode_lengths, dtype=np.int64).reshape(-1)
    if lengths.size == 0 or np.any(lengths < 1):
        raise EmptyDataError("episode_split needs at least one episode of >= 1 row")
    frac = float(val_fraction)
    if not (np.isfinite(frac) and 0.0 < frac < 1.0):
        raise ParameterError(f"val_fraction must lie in (0, 1), got {val_fraction!r}")
    if not isinstance(rng, np.random.Generator):
        raise ParameterError("rng must be a numpy.random.Generator")
    n = int(lengths.sum())
    if n < 2:
        raise EmptyDataError("a validation split needs at least 2 rows")
    starts = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    is_val = np.zeros(n, dtype=bool)
    if lengths.size == 1:
        n_val = min(n - 1, max(1, round(frac * n)))
        is_val[n - n_val :] = True
    else:
        # Whole episodes in random order, skipping any that would overshoot the target by more
        # than half of it; at least one episode is held out and at least one kept.
        want, held, n_held = frac * n, 0, 0
        for e in rng.permutation(lengths.size):
            if held >= want or n_held == lengths.size - 1:
                break
            if held + lengths[e] > 1.5 * want and held + lengths.min() <= 1.5 * want:
                continue
            is_val[starts[e] : starts[e] + lengths[e]] = True
            held += int(lengths[e])
            n_held += 1
    idx = np.arange(n)
    return idx[~is_val], idx[is_val]


@dataclass(frozen=True, eq=False)
class Selection:
    """The result of :func:`select_predictor`."""

    choice: str
    """Name of the chosen candidate (lowest validation statistic)."""
    model: TargetModel
    """The chosen candidate as fitted on the training split."""
    table: dict[str, dict[str, float]]
    """Candidate → validation ``median`` and ``mean`` of ``‖T(s, a) − s'‖²`` (normalized)."""
    models: dict[str, TargetModel]
    """Every fitted candidate."""
    statistic: str
    """The statistic the choice minimized."""


def select_predictor(
    candidates: Mapping[str, PredictorSpec] | Sequence[PredictorSpec],
    train: Triplets,
    val: Triplets,
    *,
    seed: int,
    normalizer: TripletNormalizer,
    statistic: Statistic = "median",
) -> Selection:
    """Fit every candidate on ``train`` and choose the one with the lowest validation error.

    ``train`` and ``val`` are normalized target triplets (by ``normalizer``, which every fitted
    bundle carries); split them with :func:`episode_split`. A test set must never be passed as
    ``val``. Ties go to the earlier candidate.
    """
    if isinstance(candidates, Mapping):
        named = dict(candidates)
    else:
        named = {}
        for spec in candidates:
            if not isinstance(spec, PredictorSpec):
                raise ParameterError(f"candidates must be PredictorSpecs, got {type(spec)}")
            named.setdefault(spec.label, spec)
    if not named:
        raise ParameterError("no candidate model classes to choose from")
    if statistic not in ("median", "mean"):
        raise ParameterError(f"statistic must be 'median' or 'mean', got {statistic!r}")
    if not isinstance(val, Triplets) or len(val) == 0:
        raise EmptyDataError("the validation split is empty; hold out at least one row")
    models: dict[str, TargetModel] = {}
    table: dict[str, dict[str, float]] = {}
    for name, spec in named.items():
        model = fit_predictor(
            spec, train, seed=seed, normalizer=normalizer, train_is_normalized=True
        )
        err = prediction_errors(model.normalized(), val)
        models[name] = model
        table[name] = {"median": float(np.median(err)), "mean": float(np.mean(err))}
    choice = min(named, key=lambda k: table[k][statistic])
    return Selection(choice, models[choice], table, models, statistic)


# --------------------------------------------------------------------------------------------
# bundles: a TargetModel as a plain description (frugalrl.models.bundles writes and reads it)


def _core_state(core: Any, prefix: str, state: dict[str, torch.Tensor]) -> dict[str, Any]:
    """Add ``core``'s tensors to ``state`` under ``prefix``; return its JSON description."""
    if isinstance(core, PersistencePredictor):
        return {"type": "persistence"}
    if isinstance(core, LinearPredictor):
        state[prefix + "weights"] = torch.from_numpy(core.weights.copy())
        return {"type": "linear", "obs_dim": core.obs_dim, "act_dim": core.act_dim}
    if isinstance(core, TransitionModel):
        for k, v in core.state_dict().items():
            state[prefix + k] = v.detach().cpu()
        return {
            "type": "mlp",
            "dims": core.dims.to_dict(),
            "network": core.network.to_dict(),
            "predict_delta": core.predict_delta,
        }
    if isinstance(core, ResidualCore):
        state[prefix + "scale"] = torch.from_numpy(np.asarray(core.scale, dtype=np.float64).copy())
        return {
            "type": "residual",
            "linear": _core_state(core.linear, prefix + "linear.", state),
            "net": _core_state(core.net, prefix + "net.", state),
        }
    if isinstance(core, CorrectedCore):
        state[prefix + "weights"] = torch.from_numpy(np.asarray(core.weights).copy())
        desc: dict[str, Any] = {
            "type": "corrected",
            "base": _core_state(core.base, prefix + "base.", state),
            "net": None,
        }
        if core.net is not None and core.scale is not None:
            state[prefix + "scale"] = torch.from_numpy(np.asarray(core.scale).copy())
            desc["net"] = _core_state(core.net, prefix + "net.", state)
        return desc
    if isinstance(core, EnsembleCore):
        return {
            "type": "ensemble",
            "members": [
                _core_state(m, f"{prefix}members.{i}.", state) for i, m in enumerate(core.members)
            ],
        }
    raise ParameterError(
        f"cannot save a model core of type {type(core).__name__}; fit it with fit_predictor"
    )


def _core_from(desc: Any, prefix: str, reader: _StateReader) -> Any:
    where = reader.where
    if not isinstance(desc, dict):
        raise DataFormatError(f"{where / META_FILE}: a model core description must be a dict")
    kind = desc.get("type")
    if kind == "persistence":
        return PersistencePredictor()
    if kind == "linear":
        obs_dim = _int_field(desc.get("obs_dim"), "obs_dim", where)
        act_dim = _int_field(desc.get("act_dim"), "act_dim", where)
        w = reader.take(prefix + "weights").double().numpy()
        try:
            return LinearPredictor(np.asarray(w, dtype=np.float64), obs_dim, act_dim)
        except FrugalError as exc:
            raise DataFormatError(f"{where}: invalid linear weights: {exc}") from None
    if kind == "mlp":
        dims = _dims(desc, "dims", where)
        try:
            network = NetworkConfig.from_dict(desc.get("network", {}))
        except FrugalError as exc:
            raise DataFormatError(f"{where / META_FILE} has an invalid network: {exc}") from None
        delta = desc.get("predict_delta")
        if not isinstance(delta, bool):
            raise DataFormatError(f"{where / META_FILE} has no boolean 'predict_delta'")
        tensors = reader.prefixed(prefix)
        model = _build_fitting(
            lambda: TransitionModel(
                dims.obs_dim, dims.act_dim, network=network, predict_delta=delta
            ),
            tensors,
            where,
            "network",
        )
        _load_state(model, tensors, where)
        return model.eval()
    if kind == "residual":
        linear = _core_from(desc.get("linear"), prefix + "linear.", reader)
        net = _core_from(desc.get("net"), prefix + "net.", reader)
        scale = reader.take(prefix + "scale").double().numpy()
        if not isinstance(linear, LinearPredictor) or not isinstance(net, TransitionModel):
            raise DataFormatError(f"{where / META_FILE}: malformed residual model")
        if scale.shape != (linear.obs_dim,):
            raise DataFormatError(f"{where}: the residual scale has shape {scale.shape}")
        if np.any(scale < 0):
            raise DataFormatError(f"{where / WEIGHTS_FILE}: the residual scale must be >= 0")
        if net.dims != TripletDims(linear.obs_dim, linear.act_dim):
            raise DataFormatError(
                f"{where / META_FILE}: the residual network's dims differ from its linear part's"
            )
        return ResidualCore(linear, net, np.asarray(scale, dtype=np.float64))
    if kind == "ensemble":
        members = desc.get("members")
        if not isinstance(members, list) or len(members) < 2:
            raise DataFormatError(f"{where / META_FILE}: an ensemble needs >= 2 members")
        return EnsembleCore(
            tuple(_core_from(m, f"{prefix}members.{i}.", reader) for i, m in enumerate(members))
        )
    if kind == "corrected":
        return _corrected_from(desc, prefix, reader)
    raise DataFormatError(f"{where / META_FILE}: unknown model core type {kind!r}")


def _corrected_from(desc: dict[str, Any], prefix: str, reader: _StateReader) -> CorrectedCore:
    where = reader.where
    base_desc = desc.get("base")
    if isinstance(base_desc, dict) and base_desc.get("type") == "corrected":
        raise DataFormatError(f"{where / META_FILE}: a correction of a correction is not valid")
    base = _core_from(base_desc, prefix + "base.", reader)
    w = reader.take(prefix + "weights").double().numpy()
    widths = _input_widths(base if not isinstance(base, EnsembleCore) else base.members[0])
    net, scale = None, None
    if desc.get("net") is not None:
        net = _core_from(desc.get("net"), prefix + "net.", reader)
        scale = reader.take(prefix + "scale").double().numpy()
        if not isinstance(net, TransitionModel) or not net.predict_delta:
            raise DataFormatError(f"{where / META_FILE}: the correction's network must be Δs")
        widths = widths or (net.dims.obs_dim, net.dims.act_dim)
        if scale.shape != (net.dims.obs_dim,) or np.any(scale < 0):
            raise DataFormatError(f"{where / WEIGHTS_FILE}: invalid correction scale")
    if widths is not None and w.shape != (2 * widths[0] + widths[1] + 1, widths[0]):
        raise DataFormatError(
            f"{where / WEIGHTS_FILE}: the correction weights have shape {w.shape}, expected "
            f"{(2 * widths[0] + widths[1] + 1, widths[0])}"
        )
    try:
        return CorrectedCore(base, np.asarray(w, dtype=np.float64), net, scale)
    except FrugalError as exc:
        raise DataFormatError(f"{where}: invalid correction: {exc}") from None


def save_predictor(path: PathLike, model: Any) -> Path:
    """Save a :class:`TargetModel` as one self-contained bundle directory:
    ``weights.pt`` (every tensor, one state_dict) and ``meta.json`` (format and version, model
    class and hyperparameters, dims, normalizer, action encoding, prediction target, the
    SHA-256 of the weights). NaN or infinite weights are refused."""
    if not isinstance(model, TargetModel):
        raise ParameterError(
            f"model must be a TargetModel (from fit_predictor), got {type(model).__name__}"
        )
    state: dict[str, torch.Tensor] = {}
    core = _core_state(model.core, "core.", state)
    if any(v.is_floating_point() and not bool(torch.isfinite(v).all()) for v in state.values()):
        raise NonFiniteError("the model has NaN or infinite weights; retrain it before saving")
    meta = {
        "format": PREDICTOR_FORMAT,
        "spec": model.spec.to_dict(),
        "label": model.spec.label,
        "prediction_target": model.prediction_target,
        "dims": {"obs_dim": model.obs_dim, "act_dim": model.act_dim},
        "normalizer": None if model.normalizer is None else model.normalizer.to_dict(),
        "action_encoding": model.action_encoding.to_dict(),
        "core": core,
        "info": to_jsonable(dict(model.info)),
    }
    return _save(path, state, meta)


def _member_kind(core: Any) -> str:
    """The :data:`PREDICTOR_KINDS` name of one (non-ensemble) core."""
    if isinstance(core, CorrectedCore):
        return _member_kind(core.base)
    if isinstance(core, PersistencePredictor):
        return "persistence"
    if isinstance(core, LinearPredictor):
        return "linear"
    if isinstance(core, TransitionModel):
        return "mlp_delta" if core.predict_delta else "mlp"
    if isinstance(core, ResidualCore):
        return "linear_residual" if core.net.predict_delta else "residual of an s' network"
    return type(core).__name__


def _input_widths(core: Any) -> tuple[int, int] | None:
    """``(state, action)`` input widths of one core; None for persistence (no inputs)."""
    if isinstance(core, CorrectedCore):
        return _input_widths(core.base)
    if isinstance(core, LinearPredictor):
        return core.obs_dim, core.act_dim
    if isinstance(core, TransitionModel):
        return core.dims.obs_dim, core.dims.act_dim
    if isinstance(core, ResidualCore):
        return core.linear.obs_dim, core.linear.act_dim
    return None


def _check_core(spec: Any, core: Any, widths: tuple[int, int], where: Path) -> None:
    """The loaded core is what the bundle's spec says: its class (``predict_delta`` included),
    ensemble size, network shape and input widths (of the source model, for a correction)."""
    if isinstance(core, CorrectedCore):
        if core.net is not None and (core.net.dims.obs_dim, core.net.dims.act_dim) != widths:
            raise DataFormatError(
                f"{where / META_FILE}: the correction's network takes other widths than the bundle"
            )
        core = core.base
    members = core.members if isinstance(core, EnsembleCore) else (core,)
    if isinstance(core, EnsembleCore) != (spec.ensemble_size > 1) or len(members) != (
        spec.ensemble_size
    ):
        raise DataFormatError(
            f"{where / META_FILE}: the spec is {spec.label!r} but the saved core has "
            f"{len(members)} member(s)"
        )
    for member in members:
        kind = _member_kind(member)
        if kind != spec.kind:
            raise DataFormatError(
                f"{where / META_FILE}: the spec is {spec.kind!r} but the saved core is a "
                f"{kind!r} model (is predict_delta altered?)"
            )
        net = member.net if isinstance(member, ResidualCore) else member
        if isinstance(net, TransitionModel) and net.network != spec.transition.network:
            raise DataFormatError(
                f"{where / META_FILE}: the saved network differs from the spec's network"
            )
        got = _input_widths(member)
        if got is not None and got != widths:
            raise DataFormatError(
                f"{where / META_FILE}: the core takes {got[0]} state and {got[1]} action "
                f"column(s), the bundle gives {widths[0]} and {widths[1]}"
            )


def load_predictor(
    path: PathLike, *, obs_dim: int | None = None, act_dim: int | None = None
) -> Any:
    """Load a bundle written by :func:`save_predictor` as a :class:`TargetModel` (predicting in
    the env's units with its own normalizer). Anything wrong — missing, oversized or non-regular
    files, a checksum mismatch of either file, non-integer dims (``2.7``), NaN weights, a
    malformed normalizer (non-finite, scale <= 0, wrong length), a core other than the spec's
    class, dims other than the given ``obs_dim`` / ``act_dim`` — raises
    :class:`DataFormatError`."""
    directory = Path(path)
    meta, state = _load(directory, PREDICTOR_FORMAT)
    dims = _model_dims(meta, directory, obs_dim, act_dim)
    try:
        spec = PredictorSpec.from_dict(meta.get("spec"))
        encoding = ActionEncoding.from_dict(meta.get("action_encoding"))
        raw_norm = meta.get("normalizer")
        with np.errstate(all="ignore"):  # huge bounds overflow in the finiteness check's sum
            normalizer = None if raw_norm is None else TripletNormalizer.from_dict(raw_norm)
    except FrugalError as exc:
        raise DataFormatError(f"{directory / META_FILE} is invalid: {exc}") from None
    for key, want in (("label", spec.label), ("prediction_target", spec.prediction_target)):
        if meta.get(key) != want:
            raise DataFormatError(
                f"{directory / META_FILE}: {key} is {meta.get(key)!r} but its spec says {want!r}"
            )
    widths = (dims.obs_dim, _action_width(encoding, dims.act_dim, directory))
    if normalizer is not None:
        _check_normalizer(normalizer, widths, directory)
    reader = _StateReader(state, directory)
    core = _core_from(meta.get("core"), "core.", reader)
    unused = sorted(set(state) - reader.used)
    if unused:
        raise DataFormatError(
            f"{directory / WEIGHTS_FILE} holds tensors the model does not use ({unused[:3]})"
        )
    _check_core(spec, core, widths, directory)
    info = meta.get("info", {})
    if not isinstance(info, dict):
        raise DataFormatError(f"{directory / META_FILE}: info must be a dict")
    try:
        return TargetModel(spec, core, dims.obs_dim, dims.act_dim, normalizer, encoding, info)
    except FrugalError as exc:
        raise DataFormatError(f"{directory} holds an inconsistent model: {exc}") from None
