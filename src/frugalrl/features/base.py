"""The feature-map protocol and the generic feature maps (SPEC §3).

A feature map is a callable on batches, ``f(*parts) -> (n, d)``: it takes one or more arrays of
``n`` rows (e.g. states and actions, ``ψ(s, a)`` for LSTDQ, thesis eq. 2.31; or states alone,
``φ(s)`` for a policy linear in state features, eq. 2.38) and returns float64 features, one row per
sample, with ``out_dim(*part_dims)`` columns. Most maps act on the concatenation ``y = [parts...]``
of their inputs. As everywhere in :mod:`frugalrl`, a 1-D input is read as **one column** of ``n``
rows, so pass a single sample of a d-dimensional input as ``x.reshape(1, d)``.

Every map checks its inputs (2-D, equal row counts, finite) and raises :class:`ShapeError` or
:class:`NonFiniteError` naming the problem.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array, check_finite
from frugalrl.errors import ParameterError, ShapeError

__all__ = [
    "CallableFeatures",
    "ConcatFeatures",
    "Features",
    "LinearFeatures",
    "as_parts",
    "stack_parts",
]


@runtime_checkable
class Features(Protocol):
    """A batched feature map ``f(*parts) -> (n, out_dim(*part_dims))``."""

    def __call__(self, *parts: ArrayLike) -> FloatArray:
        """Features of ``n`` samples given as arrays of ``n`` rows."""
        ...

    def out_dim(self, *part_dims: int) -> int:
        """Number of output columns for inputs with these numbers of columns."""
        ...


def as_parts(*parts: ArrayLike) -> list[FloatArray]:
    """The inputs as finite float64 (n, d_i) arrays of equal row count (1-D → one column)."""
    if not parts:
        raise ShapeError("a feature map needs at least one input array")
    arrs = []
    for i, p in enumerate(parts):
        a = as_float_array(f"feature input {i}", p, ndim=(1, 2))
        arrs.append(a.reshape(-1, 1) if a.ndim == 1 else a)
    rows = {a.shape[0] for a in arrs}
    if len(rows) > 1:
        shapes = [a.shape for a in arrs]
        raise ShapeError(f"feature inputs have different numbers of rows: shapes {shapes}")
    return arrs


def stack_parts(*parts: ArrayLike) -> FloatArray:
    """``y = [parts...]``: the checked inputs concatenated column-wise, (n, Σ d_i)."""
    arrs = as_parts(*parts)
    return arrs[0] if len(arrs) == 1 else np.hstack(arrs)


def _check_dims(part_dims: tuple[int, ...]) -> int:
    if not part_dims or any(int(d) < 0 for d in part_dims):
        raise ShapeError(f"out_dim needs the column count of each input, got {part_dims}")
    return int(sum(part_dims))


def _with_constant(y: FloatArray, constant: bool) -> FloatArray:
    return np.hstack([y, np.ones((y.shape[0], 1))]) if constant else y


@dataclass(frozen=True)
class LinearFeatures:
    """``f(y) = [y]`` or ``[y, 1]``: the inputs themselves, e.g. the state features of a linear
    policy ``π(s) = ηᵀ φ(s)`` (thesis eq. 2.38) with ``φ(s) = s`` or ``[s, 1]``."""

    constant: bool = False
    """Append a constant column of ones (a bias)."""

    def out_dim(self, *part_dims: int) -> int:
        """``Σ d_i`` (+1 with ``constant``)."""
        return _check_dims(part_dims) + int(self.constant)

    def __call__(self, *parts: ArrayLike) -> FloatArray:
        """(n, Σ d_i [+1]) copy of the concatenated inputs."""
        return _with_constant(np.array(stack_parts(*parts), dtype=np.float64), self.constant)


@dataclass(frozen=True)
class CallableFeatures:
    """A user function ``fn(*parts) -> (n, dim)`` as a checked feature map.

    ``fn`` receives the checked inputs as float64 (n, d_i) arrays. Its output is checked on every
    call: shape (n, dim) (a 1-D (n,) output is accepted when ``dim == 1``, e.g. a Q-function
    ``Q(s, a)`` used as a reward feature, thesis §3.4.3) and finite values; otherwise
    :class:`ShapeError` / :class:`NonFiniteError`.
    """

    fn: Callable[..., Any]
    """The feature function."""
    dim: int
    """Number of columns ``fn`` returns."""
    name: str = ""
    """Name used in error messages (default: the function's ``__name__``)."""

    def __post_init__(self) -> None:
        if not callable(self.fn):
            raise ParameterError(f"fn must be callable, got {type(self.fn).__name__}")
        if isinstance(self.dim, bool) or not isinstance(self.dim, int | np.integer) or self.dim < 1:
            raise ParameterError(f"dim must be an integer >= 1, got {self.dim!r}")
        object.__setattr__(self, "dim", int(self.dim))
        if not self.name:
            object.__setattr__(self, "name", getattr(self.fn, "__name__", type(self.fn).__name__))

    def out_dim(self, *part_dims: int) -> int:
        """``dim``, whatever the inputs."""
        _check_dims(part_dims)
        return self.dim

    def __call__(self, *parts: ArrayLike) -> FloatArray:
        """``fn(*parts)``, checked."""
        arrs = as_parts(*parts)
        n = arrs[0].shape[0]
        raw = self.fn(*arrs)
        try:
            out = np.asarray(raw, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ShapeError(
                f"feature function {self.name!r} returned a non-numeric value: {exc}"
            ) from None
        if out.ndim == 1 and self.dim == 1:
            out = out.reshape(-1, 1)
        if out.shape != (n, self.dim):
            raise ShapeError(
                f"feature function {self.name!r} returned shape {out.shape}, expected "
                f"({n}, {self.dim}) for {n} input rows"
            )
        check_finite(f"the output of feature function {self.name!r}", out)
        return out


@dataclass(frozen=True, init=False)
class ConcatFeatures:
    """Column-wise concatenation ``[f_1(*parts), f_2(*parts), ...]`` of feature maps."""

    features: tuple[Features, ...]
    """The maps, in output-column order."""

    def __init__(self, *features: Features) -> None:
        if not features:
            raise ParameterError("ConcatFeatures needs at least one feature map")
        for i, f in enumerate(features):
            if not isinstance(f, Features):
                raise ParameterError(
                    f"ConcatFeatures argument {i} is a {type(f).__name__}, not a feature map "
                    "(callable with .out_dim); wrap plain functions in CallableFeatures(fn, dim)"
                )
        object.__setattr__(self, "features", tuple(features))

    def out_dim(self, *part_dims: int) -> int:
        """Sum of the maps' dimensions."""
        return sum(f.out_dim(*part_dims) for f in self.features)

    def __call__(self, *parts: ArrayLike) -> FloatArray:
        """(n, Σ out_dim) features."""
        arrs = as_parts(*parts)
        return np.hstack([f(*arrs) for f in self.features])
