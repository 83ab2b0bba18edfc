"""Confidence intervals over independent runs and aggregated learning curves (SPEC §8).

The thesis reports its learning curves as the mean of 5-20 runs with a 95 % confidence interval
(Figs 3.2-3.6, 4.4, 4.6). :func:`mean_ci` is the Student-t interval

    x̄ ± t_{(1+c)/2, n-1} · s / √n,        s² = Σ (x_i - x̄)² / (n - 1),

and :class:`CurveStats` puts the curves of several runs on a common grid of sample counts (linear
interpolation, never extrapolation) before taking it point by point.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.stats
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.errors import EmptyDataError, ParameterError, ShapeError

__all__ = ["CurveStats", "mean_ci"]


def _check_confidence(confidence: float) -> float:
    c = float(confidence)
    if not (np.isfinite(c) and 0.0 < c < 1.0):
        raise ParameterError(f"confidence must lie in (0, 1), got {confidence!r}")
    return c


def mean_ci(
    x: ArrayLike, axis: int = 0, confidence: float = 0.95, *, allow_single: bool = False
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Mean and Student-t confidence interval of ``x`` over ``axis`` (runs).

    Args:
        x: values, runs along ``axis``; must be finite.
        axis: the axis of the runs.
        confidence: confidence level in (0, 1).
        allow_single: with a single run the interval is undefined; by default this raises
            :class:`ParameterError`; with ``allow_single=True`` the interval is ``(-inf, inf)``.

    Returns:
        ``(mean, lo, hi)``, arrays of ``x``'s shape without ``axis`` (0-d for a 1-D ``x``; use
        ``float()``). With zero spread ``lo = hi = mean``.
    """
    c = _check_confidence(confidence)
    arr = as_float_array("x", x)
    if arr.ndim == 0:
        raise ShapeError("x must have at least one dimension (the runs)")
    n = arr.shape[axis]
    if n == 0:
        raise EmptyDataError("x has no runs along the given axis")
    mean = np.asarray(np.mean(arr, axis=axis), dtype=np.float64)
    if n < 2:
        if not allow_single:
            raise ParameterError(
                "a confidence interval needs at least 2 runs, got 1; "
                "add runs or pass allow_single=True for an infinite interval"
            )
        inf = np.full_like(mean, np.inf)
        return mean, -inf, inf
    sem = np.asarray(np.std(arr, axis=axis, ddof=1), dtype=np.float64) / np.sqrt(n)
    half = float(scipy.stats.t.ppf(0.5 * (1.0 + c), df=n - 1)) * sem
    return mean, mean - half, mean + half


def _check_x(i: int, x: FloatArray) -> None:
    if x.size == 0:
        raise EmptyDataError(f"run {i} has an empty curve")
    if x.size > 1 and np.any(np.diff(x) <= 0):
        raise ParameterError(f"run {i}: the x values (sample counts) must be strictly increasing")


@dataclass(frozen=True, eq=False)
class CurveStats:
    """Learning curves of several runs on a common x-grid, with their mean and confidence interval.

    Build it with :meth:`from_runs`; ``values[r]`` is run r interpolated on :attr:`x`.
    """

    x: FloatArray
    """(g,) common grid (e.g. samples used)."""
    values: FloatArray
    """(runs, g) each run's curve on the grid."""
    mean: FloatArray
    """(g,) mean over runs."""
    lo: FloatArray
    """(g,) lower end of the confidence interval."""
    hi: FloatArray
    """(g,) upper end of the confidence interval."""
    confidence: float
    """Confidence level of ``[lo, hi]``."""

    @property
    def n_runs(self) -> int:
        """Number of runs."""
        return int(self.values.shape[0])

    @classmethod
    def from_runs(
        cls,
        xs: Sequence[ArrayLike],
        ys: Sequence[ArrayLike],
        *,
        grid: ArrayLike | None = None,
        confidence: float = 0.95,
        allow_single: bool = False,
    ) -> CurveStats:
        """Aggregate runs ``(xs[r], ys[r])`` with strictly increasing ``xs[r]``.

        Args:
            xs: per run, (k_r,) x values (sample counts).
            ys: per run, (k_r,) curve values.
            grid: the common grid; None uses the runs' x values when they are all identical, and
                otherwise the union of all x values inside the range every run covers. A grid point
                outside a run's range raises :class:`ParameterError` (no extrapolation).
            confidence: confidence level of the interval (:func:`mean_ci`).
            allow_single: passed to :func:`mean_ci` (one run gives an infinite interval).
        """
        if len(xs) != len(ys):
            raise ShapeError(f"got {len(xs)} x arrays but {len(ys)} y arrays")
        if len(xs) == 0:
            raise EmptyDataError("no runs to aggregate")
        xr = [as_float_array(f"xs[{i}]", x, ndim=1) for i, x in enumerate(xs)]
        yr = [as_float_array(f"ys[{i}]", y, ndim=1) for i, y in enumerate(ys)]
        for i, (x, y) in enumerate(zip(xr, yr, strict=True)):
            if x.shape != y.shape:
                raise ShapeError(f"run {i}: x has shape {x.shape} but y has shape {y.shape}")
            _check_x(i, x)
        lo_x = max(float(x[0]) for x in xr)
        hi_x = min(float(x[-1]) for x in xr)
        if grid is None:
            if all(x.shape == xr[0].shape and np.array_equal(x, xr[0]) for x in xr):
                g = xr[0].copy()
            else:
                u = np.unique(np.concatenate(xr))
                g = u[(u >= lo_x) & (u <= hi_x)]
                if g.size == 0:
                    raise ParameterError(
                        f"the runs cover no common x range (starts up to {lo_x}, ends from {hi_x})"
                    )
        else:
            g = as_float_array("grid", grid, ndim=1, allow_empty=False)
            if g.min() < lo_x or g.max() > hi_x:
                raise ParameterError(
                    f"grid [{g.min()}, {g.max()}] leaves the range every run covers "
                    f"[{lo_x}, {hi_x}]; curves are not extrapolated, shrink the grid"
                )
        values = np.vstack([np.interp(g, x, y) for x, y in zip(xr, yr, strict=True)])
        mean, lo, hi = mean_ci(values, axis=0, confidence=confidence, allow_single=allow_single)
        return cls(g, values, mean, lo, hi, _check_confidence(confidence))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {
            "x": self.x.tolist(),
            "values": self.values.tolist(),
            "mean": self.mean.tolist(),
            "lo": self.lo.tolist(),
            "hi": self.hi.tolist(),
            "confidence": self.confidence,
        }
