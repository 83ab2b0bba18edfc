"""Datasets as frozen, validated dataclasses (SPEC §2).

- :class:`Transitions`: flat ``(s, a, r, s', terminated, truncated)`` rows, the input of LSTDQ.
- :class:`Trajectories`: a list of episodes, each a :class:`Transitions` of at least one step.
- :class:`Triplets`: ``(s, a, s')`` rows, the unit of the transfer method of thesis §4.3.

Every array is checked on construction: 2-D observations/actions with matching row counts and at
least one column, numeric dtype (text, complex, structured and object arrays are refused rather
than coerced to float), finite values. Arrays are stored read-only, so a dataset cannot change
after validation.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, fields
from typing import Any, ClassVar, Self

import numpy as np
from numpy.typing import NDArray

from frugalrl._validation import FloatArray, check_rows
from frugalrl.data._checks import numeric_array, numeric_kind_problem
from frugalrl.errors import EmptyDataError, ShapeError

__all__ = ["Trajectories", "Transitions", "Triplets"]

BoolArray = NDArray[np.bool_]


def _rows2d(name: str, x: Any) -> FloatArray:
    arr = numeric_array(name, x, ndim=(1, 2))
    if arr.ndim == 1:
        arr = arr.reshape(-1, 1)
    if arr.shape[1] == 0:
        raise ShapeError(
            f"{name} has shape {arr.shape}: 0 columns; every row needs at least one value"
        )
    return arr


def _row_index(idx: Any, n: int) -> Any:
    """An integer index selects one row but keeps the 2-D shape; out of range it raises
    ``IndexError``, as a sequence does (so iterating over a dataset stops)."""
    if isinstance(idx, int | np.integer):
        i = int(idx)
        if not -n <= i < n:
            raise IndexError(f"row {i} is out of range for a dataset of {n} rows")
        i %= n
        return slice(i, i + 1)
    return idx


def _freeze(obj: object, name: str, value: NDArray[Any]) -> None:
    value = np.array(value, copy=True)
    value.setflags(write=False)
    object.__setattr__(obj, name, value)


def _state_action_rows(
    obs: Any, acts: Any, next_obs: Any
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Validate the ``(s, a, s')`` columns shared by every row dataset."""
    obs2 = _rows2d("obs", obs)
    acts2 = _rows2d("acts", acts)
    next2 = _rows2d("next_obs", next_obs)
    n = obs2.shape[0]
    check_rows("acts", acts2, n)
    check_rows("next_obs", next2, n)
    if next2.shape[1] != obs2.shape[1]:
        raise ShapeError(f"next_obs has {next2.shape[1]} columns but obs has {obs2.shape[1]}")
    return obs2, acts2, next2


class _RowDataset:
    """Behaviour shared by the row datasets: length, dimensions, row selection, concatenation."""

    obs: FloatArray
    acts: FloatArray
    _noun: ClassVar[str]
    __dataclass_fields__: ClassVar[dict[str, Any]]  # every subclass is a dataclass

    def __len__(self) -> int:
        return int(self.obs.shape[0])

    @property
    def obs_dim(self) -> int:
        """Dimension of a state."""
        return int(self.obs.shape[1])

    @property
    def act_dim(self) -> int:
        """Dimension of an action."""
        return int(self.acts.shape[1])

    def __getitem__(self, idx: Any) -> Self:
        """Rows ``idx`` (an integer keeps one row, 2-D)."""
        idx = _row_index(idx, len(self))
        return type(self)(**{f.name: getattr(self, f.name)[idx] for f in fields(self)})

    def require_nonempty(self) -> Self:
        """Return ``self``, or raise :class:`EmptyDataError` if there are no rows."""
        if len(self) == 0:
            raise EmptyDataError(f"the {self._noun} dataset is empty")
        return self

    @classmethod
    def concatenate(cls, parts: Sequence[Self]) -> Self:
        """Row-wise concatenation of datasets of equal dimensions."""
        if not parts:
            raise EmptyDataError("nothing to concatenate")
        dims = {(p.obs_dim, p.act_dim) for p in parts}
        if len(dims) > 1:
            raise ShapeError(
                f"cannot concatenate {cls._noun}s of different dimensions {sorted(dims)}"
            )
        names = [f.name for f in fields(parts[0])]
        return cls(**{k: np.concatenate([getattr(p, k) for p in parts]) for k in names})


@dataclass(frozen=True, eq=False)
class Triplets(_RowDataset):
    """Transition triplets ``z = (s, a, s')`` (thesis §4.3). 1-D inputs are read as one column."""

    obs: FloatArray
    """(n, d_s) states ``s``."""
    acts: FloatArray
    """(n, d_a) actions ``a`` (discrete actions as float codes: see
    :func:`frugalrl.data.encode_discrete_actions`; :func:`frugalrl.data.collect` stores the
    index)."""
    next_obs: FloatArray
    """(n, d_s) successor states ``s'``."""

    _noun: ClassVar[str] = "triplet"

    def __post_init__(self) -> None:
        obs, acts, next_obs = _state_action_rows(self.obs, self.acts, self.next_obs)
        _freeze(self, "obs", obs)
        _freeze(self, "acts", acts)
        _freeze(self, "next_obs", next_obs)

    def stacked(self) -> FloatArray:
        """(n, 2 d_s + d_a) array ``[s, a, s']``, the triplet as one vector."""
        return np.hstack([self.obs, self.acts, self.next_obs])

    @classmethod
    def from_stacked(cls, z: Any, obs_dim: int, act_dim: int) -> Triplets:
        """Inverse of :meth:`stacked`."""
        z = numeric_array("z", z, ndim=2)
        if z.shape[1] != 2 * obs_dim + act_dim:
            raise ShapeError(
                f"stacked triplets need {2 * obs_dim + act_dim} columns, got {z.shape[1]}"
            )
        return cls(z[:, :obs_dim], z[:, obs_dim : obs_dim + act_dim], z[:, obs_dim + act_dim :])


@dataclass(frozen=True, eq=False)
class Transitions(_RowDataset):
    """Flat transitions ``(s, a, r, s', terminated, truncated)``; 1-D obs/acts are one column."""

    obs: FloatArray
    """(n, d_s) states."""
    acts: FloatArray
    """(n, d_a) actions."""
    rews: FloatArray
    """(n,) rewards."""
    next_obs: FloatArray
    """(n, d_s) successor states."""
    terminated: BoolArray
    """(n,) True where ``next_obs`` is terminal (no bootstrapping past it)."""
    truncated: BoolArray
    """(n,) True where the episode was cut (time limit) after this step."""

    _noun: ClassVar[str] = "transition"

    def __post_init__(self) -> None:
        obs, acts, next_obs = _state_action_rows(self.obs, self.acts, self.next_obs)
        n = obs.shape[0]
        rews = numeric_array("rews", self.rews, ndim=1)
        check_rows("rews", rews, n)
        flags = {}
        for name in ("terminated", "truncated"):
            try:
                raw = np.asarray(getattr(self, name))
            except (TypeError, ValueError) as exc:
                raise ShapeError(f"{name} must be a 1-D boolean array: {exc}") from None
            problem = numeric_kind_problem(name, raw.dtype)
            if problem is not None:
                raise ShapeError(f"{problem} (booleans are required)")
            if raw.ndim != 1:
                raise ShapeError(f"{name} must be 1-D, got shape {raw.shape}")
            if raw.dtype != np.bool_ and not np.all(np.isin(raw, (0, 1))):
                raise ShapeError(f"{name} must be boolean")
            check_rows(name, raw, n)
            flags[name] = raw.astype(np.bool_)
        _freeze(self, "obs", obs)
        _freeze(self, "acts", acts)
        _freeze(self, "rews", rews)
        _freeze(self, "next_obs", next_obs)
        _freeze(self, "terminated", flags["terminated"])
        _freeze(self, "truncated", flags["truncated"])

    @property
    def dones(self) -> BoolArray:
        """(n,) episode ends: terminated or truncated."""
        return np.logical_or(self.terminated, self.truncated)

    def triplets(self) -> Triplets:
        """The ``(s, a, s')`` part of these transitions."""
        return Triplets(self.obs, self.acts, self.next_obs)


@dataclass(frozen=True, eq=False)
class Trajectories:
    """Episodes, each a :class:`Transitions` of at least one step, with rows in time order
    (an episode of length 0 is refused: :class:`~frugalrl.errors.ShapeError`). No episodes at
    all is an empty dataset."""

    episodes: tuple[Transitions, ...]
    """The episodes, in collection order."""

    def __post_init__(self) -> None:
        if isinstance(self.episodes, Transitions) or not isinstance(
            self.episodes, Sequence | Iterator
        ):
            raise ShapeError(
                f"episodes must be a sequence of Transitions, got {type(self.episodes).__name__}"
            )
        eps = tuple(self.episodes)
        for i, ep in enumerate(eps):
            if not isinstance(ep, Transitions):
                raise ShapeError(f"episode {i} is a {type(ep).__name__}, expected Transitions")
            if len(ep) == 0:
                raise ShapeError(
                    f"episode {i} has no steps; an episode holds at least one transition "
                    "(drop the empty ones)"
                )
        dims = {(e.obs_dim, e.act_dim) for e in eps}
        if len(dims) > 1:
            raise ShapeError(f"episodes have different dimensions {sorted(dims)}")
        object.__setattr__(self, "episodes", eps)

    def __len__(self) -> int:
        return len(self.episodes)

    def __iter__(self) -> Iterator[Transitions]:
        return iter(self.episodes)

    @property
    def lengths(self) -> NDArray[np.int64]:
        """(n_episodes,) number of steps of each episode."""
        return np.array([len(e) for e in self.episodes], dtype=np.int64)

    def flatten(self) -> Transitions:
        """All steps of all episodes as one :class:`Transitions`."""
        return Transitions.concatenate(self.episodes)
