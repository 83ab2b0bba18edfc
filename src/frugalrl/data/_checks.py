"""Input checks of the data layer: numeric dtypes only, and bounded JSON nesting.

``np.asarray(x, dtype=float)`` silently turns text (``"1.5"``), complex numbers (dropping the
imaginary part) and some structured arrays into floats; datasets refuse them instead, with a
message that says what to convert.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.errors import ShapeError

__all__ = ["MAX_JSON_DEPTH", "json_depth_exceeds", "numeric_array", "numeric_kind_problem"]

MAX_JSON_DEPTH = 100
"""Deepest nesting of lists/objects accepted in metadata and normalizer JSON."""

_NUMERIC_KINDS = "biuf"  # bool, signed and unsigned integers, floats


def numeric_kind_problem(name: str, dtype: np.dtype[Any]) -> str | None:
    """Why an array of ``dtype`` is not numeric data, or None if it is."""
    kind = dtype.kind
    if kind in _NUMERIC_KINDS:
        return None
    if kind in "US":
        return f"{name} holds text (dtype {dtype}); convert it to numbers first"
    if kind == "c":
        return (
            f"{name} holds complex numbers (dtype {dtype}); pass the real part (x.real) if that "
            "is what you mean"
        )
    if kind == "V":
        return (
            f"{name} is a structured array (dtype {dtype}); pass a plain numeric array, e.g. "
            "numpy.lib.recfunctions.structured_to_unstructured(x)"
        )
    if kind == "O":
        return (
            f"{name} holds non-numeric Python objects or rows of different lengths; pass a "
            "rectangular array of numbers"
        )
    return f"{name} has dtype {dtype}, which is not numeric; pass numbers"


def numeric_array(
    name: str, x: ArrayLike, *, ndim: int | tuple[int, ...] | None = None, finite: bool = True
) -> FloatArray:
    """``x`` as a float64 array (finite unless ``finite=False``), refusing text, complex,
    structured and object dtypes (:class:`ShapeError`) before the conversion that would silently
    coerce them."""
    try:
        raw = np.asarray(x)
    except (TypeError, ValueError) as exc:
        raise ShapeError(f"{name} must be a rectangular numeric array: {exc}") from None
    problem = numeric_kind_problem(name, raw.dtype)
    if problem is not None:
        raise ShapeError(problem)
    return as_float_array(name, raw, ndim=ndim, finite=finite)


def json_depth_exceeds(obj: Any, limit: int = MAX_JSON_DEPTH) -> bool:
    """True if lists/dicts in ``obj`` nest deeper than ``limit`` (iterative: no recursion, and a
    self-referencing object stops at the limit instead of looping)."""
    stack: list[tuple[Any, int]] = [(obj, 1)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children: Any = item.values()
        elif isinstance(item, list | tuple):
            children = item
        else:
            continue
        if depth > limit:
            return True
        stack.extend((child, depth + 1) for child in children)
    return False
