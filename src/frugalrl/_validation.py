"""Input checks shared by the whole package: they turn bad input into a named :mod:`frugalrl.errors`
exception instead of a bare numpy traceback or a silent NaN further down."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from frugalrl.errors import EmptyDataError, NonFiniteError, ParameterError, ShapeError

FloatArray = NDArray[np.float64]

__all__ = [
    "FloatArray",
    "as_float_array",
    "check_discount",
    "check_finite",
    "check_positive",
    "check_rows",
]


def check_finite(name: str, x: NDArray[Any]) -> None:
    """Raise :class:`NonFiniteError` if ``x`` holds NaN or inf."""
    # The sum is finite iff (barring overflow) every entry is: a cheap first test on big arrays.
    if x.dtype.kind in "fc" and not np.isfinite(x.sum()) and not np.all(np.isfinite(x)):
        bad = int(np.size(x) - np.count_nonzero(np.isfinite(x)))
        raise NonFiniteError(f"{name} holds {bad} NaN or infinite value(s); clean the data first")


def as_float_array(
    name: str,
    x: ArrayLike,
    *,
    ndim: int | tuple[int, ...] | None = None,
    finite: bool = True,
    allow_empty: bool = True,
) -> FloatArray:
    """Convert ``x`` to a float64 array and check its number of dimensions and finiteness."""
    try:
        arr = np.asarray(x, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} must be a numeric array: {exc}") from None
    if ndim is not None:
        allowed = (ndim,) if isinstance(ndim, int) else ndim
        if arr.ndim not in allowed:
            raise ShapeError(
                f"{name} must have {' or '.join(map(str, allowed))} dimension(s), "
                f"got shape {arr.shape}"
            )
    if not allow_empty and arr.size == 0:
        raise EmptyDataError(f"{name} is empty; at least one row is required")
    if finite:
        check_finite(name, arr)
    return arr


def check_rows(name: str, x: NDArray[Any], n: int) -> None:
    """Raise :class:`ShapeError` unless ``x`` has ``n`` rows."""
    if x.shape[0] != n:
        raise ShapeError(f"{name} has {x.shape[0]} rows, expected {n}")


def check_discount(gamma: float, *, name: str = "gamma", allow_one: bool = False) -> float:
    """Return ``gamma`` as a float, or raise :class:`ParameterError` if it is not in [0, 1)."""
    g = float(gamma)
    upper_ok = g <= 1.0 if allow_one else g < 1.0
    if not (np.isfinite(g) and g >= 0.0 and upper_ok):
        interval = "[0, 1]" if allow_one else "[0, 1)"
        raise ParameterError(f"{name} must lie in {interval}, got {gamma!r}")
    return g


def check_positive(name: str, value: float, *, strict: bool = True) -> float:
    """Return ``value`` as a float, or raise :class:`ParameterError` unless it is (strictly)
    positive and finite."""
    v = float(value)
    ok = v > 0 if strict else v >= 0
    if not (np.isfinite(v) and ok):
        raise ParameterError(f"{name} must be {'> 0' if strict else '>= 0'}, got {value!r}")
    return v
