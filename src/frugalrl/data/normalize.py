"""Per-column normalizers for datasets (SPEC §2), saved with the data.

Thesis §4.3.2 normalizes the triplets of each domain "to ensure proper weighting of the independent
components" before the inter-task mapping is learned; :class:`TripletNormalizer` does that, with one
normalizer for states (applied to both ``s`` and ``s'``) and one for actions.

- :class:`MinMaxNormalizer`: affine map of ``[low, high]`` onto ``[-1, 1]`` per column,
  ``y = (x - c) / h`` with centre ``c = (low + high) / 2`` and half-range ``h = (high - low) / 2``.
- :class:`ZScoreNormalizer`: ``y = (x - μ) / σ`` per column.

**Constant columns.** A column with zero range (``low == high``) or zero spread (``σ == 0``) would
divide by zero. Rule: its scale is set to 1, so the column is only centred — the constant maps to
exactly 0, :meth:`inverse_transform` stays exact, and no NaN or inf can appear.

All normalizers are frozen dataclasses; :meth:`to_dict` / :func:`normalizer_from_dict` give a
JSON-able form that :func:`frugalrl.data.save_npz` stores beside the arrays.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Protocol, TypeVar, cast, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray
from frugalrl.data._checks import numeric_array
from frugalrl.data.types import Trajectories, Transitions, Triplets
from frugalrl.errors import DataFormatError, EmptyDataError, ParameterError, ShapeError

__all__ = [
    "MinMaxNormalizer",
    "Normalizer",
    "TripletNormalizer",
    "ZScoreNormalizer",
    "normalizer_from_dict",
]

Dataset = TypeVar("Dataset", Triplets, Transitions, Trajectories)


@runtime_checkable
class Normalizer(Protocol):
    """A per-column invertible map for arrays of ``dim`` columns."""

    @property
    def dim(self) -> int:
        """Number of columns the normalizer is for."""
        ...

    def transform(self, x: ArrayLike) -> FloatArray:
        """Normalize ``x`` (n, dim)."""
        ...

    def inverse_transform(self, y: ArrayLike) -> FloatArray:
        """Undo :meth:`transform`."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form, read back by :func:`normalizer_from_dict`."""
        ...


def _vector(name: str, v: ArrayLike) -> FloatArray:
    arr = numeric_array(name, v, ndim=(0, 1))
    arr = np.atleast_1d(arr).astype(np.float64)
    if arr.size == 0:
        raise EmptyDataError(f"{name} is empty; a normalizer needs at least one column")
    arr = np.array(arr, copy=True)
    arr.setflags(write=False)
    return arr


def _columns(name: str, x: ArrayLike, dim: int, what: str) -> FloatArray:
    """``x`` as (n, dim); a 1-D input is one column (as in :mod:`frugalrl.data.types`)."""
    arr = numeric_array(name, x, ndim=(1, 2))
    cols = 1 if arr.ndim == 1 else arr.shape[1]
    if cols != dim:
        raise ShapeError(
            f"{what} expects {dim} column(s), got {name} with shape {arr.shape} "
            f"({cols} column(s)); use a normalizer fitted on data of the same dimension"
        )
    return arr


def _data_matrix(x: ArrayLike) -> FloatArray:
    arr = numeric_array("x", x, ndim=(1, 2))
    arr = arr.reshape(-1, 1) if arr.ndim == 1 else arr
    if arr.shape[0] == 0 or arr.shape[1] == 0:
        raise EmptyDataError(f"x has shape {arr.shape}; fitting a normalizer needs data")
    return arr


def _affine_scale(spread: FloatArray) -> FloatArray:
    """Scale per column: ``spread`` where positive, 1 where zero (the constant-column rule)."""
    return np.where(spread > 0, spread, 1.0)


@dataclass(frozen=True, eq=False)
class MinMaxNormalizer:
    """Maps ``[low, high]`` onto ``[-1, 1]`` per column; constant columns are only centred."""

    low: FloatArray
    """(d,) lower bound per column, mapped to -1."""
    high: FloatArray
    """(d,) upper bound per column, mapped to +1 (``high >= low``)."""

    KIND: ClassVar[str] = "minmax"

    def __post_init__(self) -> None:
        low = _vector("low", self.low)
        high = _vector("high", self.high)
        if low.shape != high.shape:
            raise ShapeError(f"low has shape {low.shape} but high has shape {high.shape}")
        if np.any(high < low):
            bad = np.flatnonzero(high < low).tolist()
            raise ParameterError(f"high < low in column(s) {bad}; swap the bounds")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)

    @classmethod
    def from_bounds(cls, low: ArrayLike, high: ArrayLike) -> MinMaxNormalizer:
        """From finite bounds, e.g. ``space.low, space.high`` of a ``gymnasium.spaces.Box``.

        Infinite bounds (CartPole's velocities) cannot be mapped to [-1, 1]:
        :class:`ParameterError`, fit :meth:`from_data` instead.
        """
        lo = np.atleast_1d(numeric_array("low", low, finite=False)).ravel()
        hi = np.atleast_1d(numeric_array("high", high, finite=False)).ravel()
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ParameterError(
                "min-max bounds must be finite, got an infinite or NaN bound; "
                "use MinMaxNormalizer.from_data(x) for unbounded columns"
            )
        return cls(lo, hi)

    @classmethod
    def from_space(cls, space: Any) -> MinMaxNormalizer:
        """From a ``gymnasium.spaces.Box`` (flattened) or ``Discrete`` (indices
        ``start .. start+n-1``, as :func:`frugalrl.data.collect` stores them)."""
        import gymnasium.spaces as gs

        if isinstance(space, gs.Box):
            return cls.from_bounds(space.low, space.high)
        if isinstance(space, gs.Discrete):
            start = float(space.start)
            return cls.from_bounds([start], [start + float(space.n) - 1.0])
        raise ParameterError(
            f"cannot take min-max bounds from a {type(space).__name__} space; "
            "pass low/high to MinMaxNormalizer.from_bounds"
        )

    @classmethod
    def from_data(cls, x: ArrayLike) -> MinMaxNormalizer:
        """Column-wise min and max of ``x`` (n, d), n >= 1."""
        arr = _data_matrix(x)
        return cls(arr.min(axis=0), arr.max(axis=0))

    @property
    def dim(self) -> int:
        """Number of columns."""
        return int(self.low.shape[0])

    @property
    def center(self) -> FloatArray:
        """(d,) ``(low + high) / 2``, mapped to 0."""
        return np.asarray((self.low + self.high) / 2.0, dtype=np.float64)

    @property
    def scale(self) -> FloatArray:
        """(d,) ``(high - low) / 2``, or 1 for constant columns."""
        return _affine_scale((self.high - self.low) / 2.0)

    def transform(self, x: ArrayLike) -> FloatArray:
        """``(x - center) / scale``; shape of ``x`` is kept."""
        arr = _columns("x", x, self.dim, "this MinMaxNormalizer")
        c, s = (self.center, self.scale) if arr.ndim == 2 else (self.center[0], self.scale[0])
        return np.asarray((arr - c) / s, dtype=np.float64)

    def inverse_transform(self, y: ArrayLike) -> FloatArray:
        """``y * scale + center``."""
        arr = _columns("y", y, self.dim, "this MinMaxNormalizer")
        c, s = (self.center, self.scale) if arr.ndim == 2 else (self.center[0], self.scale[0])
        return np.asarray(arr * s + c, dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "minmax", "low": [...], "high": [...]}``."""
        return {"kind": self.KIND, "low": self.low.tolist(), "high": self.high.tolist()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> MinMaxNormalizer:
        """Inverse of :meth:`to_dict`; malformed input raises :class:`DataFormatError`."""
        _check_kind(d, cls.KIND, ("low", "high"))
        return _rebuild(cls, low=d["low"], high=d["high"])


@dataclass(frozen=True, eq=False)
class ZScoreNormalizer:
    """``y = (x - mean) / std`` per column; columns with zero std are only centred."""

    mean: FloatArray
    """(d,) per-column mean, mapped to 0."""
    std: FloatArray
    """(d,) per-column standard deviation (>= 0; 0 means a constant column, scale 1)."""

    KIND: ClassVar[str] = "zscore"

    def __post_init__(self) -> None:
        mean = _vector("mean", self.mean)
        std = _vector("std", self.std)
        if mean.shape != std.shape:
            raise ShapeError(f"mean has shape {mean.shape} but std has shape {std.shape}")
        if np.any(std < 0):
            raise ParameterError(f"std must be >= 0, got {std.tolist()}")
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "std", std)

    @classmethod
    def from_data(cls, x: ArrayLike) -> ZScoreNormalizer:
        """Column-wise mean and (population, ddof=0) standard deviation of ``x`` (n, d), n >= 1."""
        arr = _data_matrix(x)
        return cls(arr.mean(axis=0), arr.std(axis=0))

    @property
    def dim(self) -> int:
        """Number of columns."""
        return int(self.mean.shape[0])

    @property
    def scale(self) -> FloatArray:
        """(d,) std, or 1 for constant columns."""
        return _affine_scale(self.std)

    def transform(self, x: ArrayLike) -> FloatArray:
        """``(x - mean) / scale``; shape of ``x`` is kept."""
        arr = _columns("x", x, self.dim, "this ZScoreNormalizer")
        m, s = (self.mean, self.scale) if arr.ndim == 2 else (self.mean[0], self.scale[0])
        return np.asarray((arr - m) / s, dtype=np.float64)

    def inverse_transform(self, y: ArrayLike) -> FloatArray:
        """``y * scale + mean``."""
        arr = _columns("y", y, self.dim, "this ZScoreNormalizer")
        m, s = (self.mean, self.scale) if arr.ndim == 2 else (self.mean[0], self.scale[0])
        return np.asarray(arr * s + m, dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "zscore", "mean": [...], "std": [...]}``."""
        return {"kind": self.KIND, "mean": self.mean.tolist(), "std": self.std.tolist()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> ZScoreNormalizer:
        """Inverse of :meth:`to_dict`; malformed input raises :class:`DataFormatError`."""
        _check_kind(d, cls.KIND, ("mean", "std"))
        return _rebuild(cls, mean=d["mean"], std=d["std"])


def _fit(kind: str, x: ArrayLike) -> Normalizer:
    if kind == MinMaxNormalizer.KIND:
        return MinMaxNormalizer.from_data(x)
    if kind == ZScoreNormalizer.KIND:
        return ZScoreNormalizer.from_data(x)
    raise ParameterError(f"unknown normalizer kind {kind!r}; use 'minmax' or 'zscore'")


@dataclass(frozen=True, eq=False)
class TripletNormalizer:
    """Normalizes datasets: ``obs`` for states ``s`` and ``s'``, ``acts`` for actions (§4.3.2).

    Rewards and flags of :class:`Transitions` pass through unchanged.
    """

    obs: Normalizer
    """Normalizer of states, applied to both ``obs`` and ``next_obs``."""
    acts: Normalizer
    """Normalizer of actions."""

    KIND: ClassVar[str] = "triplet"

    def __post_init__(self) -> None:
        for name in ("obs", "acts"):
            if not isinstance(getattr(self, name), Normalizer):
                raise ParameterError(
                    f"{name} must be a normalizer (MinMaxNormalizer or ZScoreNormalizer), "
                    f"got {type(getattr(self, name)).__name__}"
                )

    @classmethod
    def from_data(cls, data: Triplets | Transitions, *, kind: str = "minmax") -> TripletNormalizer:
        """Fit on a dataset: states from ``obs`` and ``next_obs`` together, actions from ``acts``.

        ``kind`` is ``"minmax"`` (to [-1, 1]) or ``"zscore"``.
        """
        if len(data) == 0:
            raise EmptyDataError("cannot fit a normalizer on an empty dataset")
        return cls(_fit(kind, np.vstack([data.obs, data.next_obs])), _fit(kind, data.acts))

    @classmethod
    def from_spaces(cls, observation_space: Any, action_space: Any) -> TripletNormalizer:
        """Min-max normalizers from the bounds of Gymnasium spaces (finite bounds only)."""
        return cls(
            MinMaxNormalizer.from_space(observation_space),
            MinMaxNormalizer.from_space(action_space),
        )

    def _check(self, data: Triplets | Transitions) -> None:
        if data.obs_dim != self.obs.dim:
            raise ShapeError(
                f"the state normalizer is for {self.obs.dim} column(s) but the data has states of "
                f"dimension {data.obs_dim}; use the normalizer fitted on this domain"
            )
        if data.act_dim != self.acts.dim:
            raise ShapeError(
                f"the action normalizer is for {self.acts.dim} column(s) but the data has actions "
                f"of dimension {data.act_dim}; use the normalizer fitted on this domain"
            )

    def _maps(
        self, inverse: bool
    ) -> tuple[Callable[[Any], FloatArray], Callable[[Any], FloatArray]]:
        if inverse:
            return self.obs.inverse_transform, self.acts.inverse_transform
        return self.obs.transform, self.acts.transform

    def _apply_transitions(self, data: Transitions, inverse: bool) -> Transitions:
        self._check(data)
        fo, fa = self._maps(inverse)
        return Transitions(
            fo(data.obs),
            fa(data.acts),
            data.rews,
            fo(data.next_obs),
            data.terminated,
            data.truncated,
        )

    def _apply(
        self, data: Triplets | Transitions | Trajectories, inverse: bool
    ) -> Triplets | Transitions | Trajectories:
        if isinstance(data, Trajectories):
            return Trajectories(tuple(self._apply_transitions(e, inverse) for e in data.episodes))
        if isinstance(data, Transitions):
            return self._apply_transitions(data, inverse)
        if not isinstance(data, Triplets):
            raise ParameterError(
                f"expected Triplets, Transitions or Trajectories, got {type(data).__name__}"
            )
        self._check(data)
        fo, fa = self._maps(inverse)
        return Triplets(fo(data.obs), fa(data.acts), fo(data.next_obs))

    def transform(self, data: Dataset) -> Dataset:
        """Normalized copy of ``data`` (Triplets, Transitions or Trajectories)."""
        return cast(Dataset, self._apply(data, inverse=False))

    def inverse_transform(self, data: Dataset) -> Dataset:
        """Undo :meth:`transform`."""
        return cast(Dataset, self._apply(data, inverse=True))

    def to_dict(self) -> dict[str, Any]:
        """``{"kind": "triplet", "obs": {...}, "acts": {...}}``."""
        return {"kind": self.KIND, "obs": self.obs.to_dict(), "acts": self.acts.to_dict()}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TripletNormalizer:
        """Inverse of :meth:`to_dict`; malformed input raises :class:`DataFormatError`."""
        _check_kind(d, cls.KIND, ("obs", "acts"))
        obs, acts = normalizer_from_dict(d["obs"]), normalizer_from_dict(d["acts"])
        if not (isinstance(obs, Normalizer) and isinstance(acts, Normalizer)) or isinstance(
            obs, TripletNormalizer
        ):
            raise DataFormatError("a triplet normalizer must hold two column normalizers")
        return cls(obs, acts)


def _check_kind(d: Any, kind: str, keys: tuple[str, ...]) -> None:
    if not isinstance(d, dict):
        raise DataFormatError(f"a normalizer description must be a dict, got {type(d).__name__}")
    if d.get("kind") != kind:
        raise DataFormatError(f"normalizer kind is {d.get('kind')!r}, expected {kind!r}")
    missing = [k for k in keys if k not in d]
    if missing:
        raise DataFormatError(f"{kind} normalizer description lacks key(s) {missing}")


_T = TypeVar("_T")


def _rebuild(cls: type[_T], **kwargs: Any) -> _T:
    try:
        return cls(**kwargs)
    except (ShapeError, ParameterError, EmptyDataError, ValueError) as exc:
        raise DataFormatError(f"invalid {cls.__name__} description: {exc}") from exc


def normalizer_from_dict(d: dict[str, Any]) -> Normalizer | TripletNormalizer:
    """Rebuild any normalizer from its :meth:`to_dict` form, dispatching on ``d["kind"]``."""
    kinds: dict[str, Any] = {
        MinMaxNormalizer.KIND: MinMaxNormalizer,
        ZScoreNormalizer.KIND: ZScoreNormalizer,
        TripletNormalizer.KIND: TripletNormalizer,
    }
    kind = d.get("kind") if isinstance(d, dict) else None
    if not isinstance(kind, str) or kind not in kinds:
        got = kind if isinstance(d, dict) else type(d).__name__
        raise DataFormatError(f"unknown normalizer kind {got!r}; expected one of {sorted(kinds)}")
    result: Normalizer | TripletNormalizer = kinds[d["kind"]].from_dict(d)
    return result
