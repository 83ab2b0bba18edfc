"""Confidence intervals over independent runs and aggregated learning curves (SPEC §8).

The thesis reports its learning curves as the mean of 5-20 runs with a 95 % confidence interval
(Figs 3.2-3.6, 4.4, 4.6). Two intervals of the mean are available:

- :func:`mean_ci`, the Student-t interval

      x̄ ± t_{(1+c)/2, n-1} · s / √n,        s² = Σ (x_i - x̄)² / (n - 1),

  exact for normal values, and what the decisions of the experiments use. With few, skewed runs
  it can leave the range of possible values (an H = 2 return band reaching +3 when every reward
  is ≤ 0, from n = 3 runs).
- :func:`bootstrap_ci`, the percentile bootstrap interval (Efron & Tibshirani 1993, §13.3):
  the c/2 and 1 - c/2 quantiles of the means of resamples drawn with replacement
  (``scipy.stats.bootstrap``). Every resample mean lies between the smallest and the largest
  value, so the interval never leaves the range the values can take. It is the default of
  :class:`CurveStats`, whose bands the figures draw. Its coverage is below nominal for n < 5
  runs, which the figures say.

:class:`CurveStats` puts the curves of several runs on a common grid of sample counts (linear
interpolation, never extrapolation) before taking the interval point by point; ``bounds`` can clip
either interval to a known range of the quantity.
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import scipy.stats
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.errors import EmptyDataError, ParameterError, ShapeError

__all__ = [
    "CI_METHODS",
    "CIMethod",
    "CurveStats",
    "bootstrap_ci",
    "ci_method_label",
    "mean_ci",
    "seed_ci",
    "seed_ci_label",
]

CIMethod = Literal["bootstrap", "t"]
"""How an interval of the mean is computed: ``"bootstrap"`` (:func:`bootstrap_ci`) or ``"t"``
(:func:`mean_ci`)."""

CI_METHODS: tuple[CIMethod, ...] = ("bootstrap", "t")

_METHOD_LABELS = {"bootstrap": "percentile bootstrap", "t": "Student t"}

#: Largest number of floats a bootstrap batch may hold (bounds its memory to ~80 MB).
_BATCH_FLOATS = 10_000_000


def ci_method_label(method: CIMethod) -> str:
    """The name of ``method`` as figures print it."""
    if method not in _METHOD_LABELS:
        raise ParameterError(f"unknown interval method {method!r}; use one of {CI_METHODS}")
    return _METHOD_LABELS[method]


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


def bootstrap_ci(
    x: ArrayLike,
    axis: int = 0,
    confidence: float = 0.95,
    *,
    n_resamples: int = 2000,
    seed: int | np.random.Generator = 0,
    allow_single: bool = False,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Mean and percentile-bootstrap confidence interval of ``x`` over ``axis`` (runs).

    The interval is ``[q_{(1-c)/2}, q_{(1+c)/2}]`` of the means of ``n_resamples`` resamples of
    the runs drawn with replacement (Efron & Tibshirani 1993, §13.3; ``scipy.stats.bootstrap``
    with ``method="percentile"``). It lies within ``[min x, max x]`` along ``axis``, so it
    respects any range the values respect.

    Args:
        x: values, runs along ``axis``; must be finite.
        axis: the axis of the runs.
        confidence: confidence level in (0, 1).
        n_resamples: bootstrap resamples (>= 100).
        seed: seed or generator of the resampling; the same seed gives the same interval.
        allow_single: as in :func:`mean_ci` (one run gives ``(-inf, inf)``).

    Returns:
        ``(mean, lo, hi)``, arrays of ``x``'s shape without ``axis``. With zero spread
        ``lo = hi = mean``.
    """
    c = _check_confidence(confidence)
    if isinstance(n_resamples, bool) or not isinstance(n_resamples, int | np.integer):
        raise ParameterError(f"n_resamples must be an integer, got {n_resamples!r}")
    if n_resamples < 100:
        raise ParameterError(f"n_resamples must be >= 100 for a usable interval, got {n_resamples}")
    if not isinstance(seed, np.random.Generator) and (
        isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0
    ):
        raise ParameterError(f"seed must be an integer >= 0 or a numpy Generator, got {seed!r}")
    arr = as_float_array("x", x)
    if arr.ndim == 0:
        raise ShapeError("x must have at least one dimension (the runs)")
    arr = np.moveaxis(arr, axis, -1)
    n = arr.shape[-1]
    if n == 0:
        raise EmptyDataError("x has no runs along the given axis")
    mean = np.asarray(np.mean(arr, axis=-1), dtype=np.float64)
    if n < 2:
        if not allow_single:
            raise ParameterError(
                "a confidence interval needs at least 2 runs, got 1; "
                "add runs or pass allow_single=True for an infinite interval"
            )
        inf = np.full_like(mean, np.inf)
        return mean, -inf, inf
    rng = np.random.default_rng(seed)
    batch = max(1, min(int(n_resamples), _BATCH_FLOATS // max(1, arr.size)))
    # scipy >= 1.15 names the generator ``rng``; older releases ``random_state``.
    gen_kw = (
        "rng" if "rng" in inspect.signature(scipy.stats.bootstrap).parameters else "random_state"
    )
    res = scipy.stats.bootstrap(
        (arr,),
        np.mean,
        n_resamples=int(n_resamples),
        batch=batch,
        vectorized=True,
        axis=-1,
        confidence_level=c,
        method="percentile",
        **{gen_kw: rng},
    )
    lo = np.asarray(res.confidence_interval.low, dtype=np.float64)
    hi = np.asarray(res.confidence_interval.high, dtype=np.float64)
    # Rounding can put the mean or a quantile of resample means an ulp outside [min, max] (the
    # mean of equal values need not equal them), or lo above the mean for zero spread; keep the
    # promises exactly.
    lo_x, hi_x = np.min(arr, axis=-1), np.max(arr, axis=-1)
    mean = np.clip(mean, lo_x, hi_x)
    lo = np.minimum(np.maximum(lo, lo_x), mean)
    hi = np.maximum(np.minimum(hi, hi_x), mean)
    return mean, lo, hi


def seed_ci(
    values: ArrayLike, *, confidence: float = 0.95, seed: int = 0
) -> tuple[float, float | None, float | None]:
    """Mean over seeds (runs) and the percentile-bootstrap interval of :func:`bootstrap_ci`, as
    plain floats: the interval every experiment summary prints and its verdicts use.

    The resampling is seeded by ``seed`` (default 0), so a summary is the same on every
    aggregation; the interval stays within ``[min, max]`` of the values (a count of steps or an
    error is never given a negative bound). Label it with :func:`seed_ci_label`.

    Args:
        values: one finite value per seed (any shape; flattened).
        confidence: confidence level in (0, 1).
        seed: seed of the bootstrap resampling.

    Returns:
        ``(mean, lo, hi)``; ``(mean, None, None)`` for a single value; ``lo = hi = mean`` when all
        values are equal.
    """
    v = as_float_array("values", values).reshape(-1)
    if v.size == 0:
        raise EmptyDataError("no seeds to summarize; pass at least one value")
    m = float(np.mean(v))
    if v.size < 2:
        _check_confidence(confidence)
        return m, None, None
    if np.all(v == v[0]):
        _check_confidence(confidence)
        return float(v[0]), float(v[0]), float(v[0])
    mean, lo, hi = bootstrap_ci(v, confidence=confidence, seed=seed)
    return float(mean), float(lo), float(hi)


def seed_ci_label(n: int, confidence: float = 0.95) -> str:
    """How :func:`seed_ci` intervals are named in text: ``"95 % bootstrap CI over 10 seeds"``."""
    c = _check_confidence(confidence)
    pct = f"{100 * c:.3g}"
    return f"{pct} % bootstrap CI over {int(n)} seed{'s' if int(n) != 1 else ''}"


def _check_bounds(bounds: tuple[float | None, float | None] | None) -> tuple[float, float]:
    if bounds is None:
        return -np.inf, np.inf
    try:
        lo_b, hi_b = bounds
    except (TypeError, ValueError):
        raise ParameterError(f"bounds must be a pair (low, high), got {bounds!r}") from None
    low = -np.inf if lo_b is None else float(lo_b)
    high = np.inf if hi_b is None else float(hi_b)
    if np.isnan(low) or np.isnan(high) or low > high:
        raise ParameterError(f"bounds must satisfy low <= high, got {bounds!r}")
    return low, high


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
    method: CIMethod = "t"
    """How ``[lo, hi]`` was computed (``"bootstrap"``: :func:`bootstrap_ci`, ``"t"``:
    :func:`mean_ci`)."""

    def __post_init__(self) -> None:
        g = self.x.shape
        if self.x.ndim != 1 or self.values.ndim != 2 or self.values.shape[1:] != g:
            raise ShapeError(
                f"values must have shape (runs, {g[0] if g else '?'}), got {self.values.shape}"
            )
        for name in ("mean", "lo", "hi"):
            if getattr(self, name).shape != g:
                raise ShapeError(f"{name} must have shape {g}, got {getattr(self, name).shape}")
        ci_method_label(self.method)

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
        method: CIMethod = "bootstrap",
        seed: int | np.random.Generator = 0,
        n_resamples: int = 2000,
        bounds: tuple[float | None, float | None] | None = None,
    ) -> CurveStats:
        """Aggregate runs ``(xs[r], ys[r])`` with strictly increasing ``xs[r]``.

        Args:
            xs: per run, (k_r,) x values (sample counts).
            ys: per run, (k_r,) curve values.
            grid: the common grid; None uses the runs' x values when they are all identical, and
                otherwise the union of all x values inside the range every run covers. A grid point
                outside a run's range raises :class:`ParameterError` (no extrapolation).
            confidence: confidence level of the interval.
            allow_single: one run gives an infinite interval instead of an error.
            method: ``"bootstrap"`` (:func:`bootstrap_ci`, the default: never leaves the range
                of the runs' values) or ``"t"`` (:func:`mean_ci`).
            seed: seed or generator of the bootstrap resampling (same seed, same bands).
            n_resamples: bootstrap resamples.
            bounds: ``(low, high)`` range the quantity cannot leave (either may be None), e.g.
                ``(None, 0.0)`` for returns of a reward that is never positive; the interval is
                clipped to it (useful with ``method="t"``).
        """
        ci_method_label(method)
        low_b, high_b = _check_bounds(bounds)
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
        if method == "bootstrap":
            mean, lo, hi = bootstrap_ci(
                values,
                axis=0,
                confidence=confidence,
                n_resamples=n_resamples,
                seed=seed,
                allow_single=allow_single,
            )
        else:
            mean, lo, hi = mean_ci(values, axis=0, confidence=confidence, allow_single=allow_single)
        if bounds is not None and values.shape[0] > 1:
            lo, hi = np.clip(lo, low_b, high_b), np.clip(hi, low_b, high_b)
        return cls(g, values, mean, lo, hi, _check_confidence(confidence), method)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {
            "x": self.x.tolist(),
            "values": self.values.tolist(),
            "mean": self.mean.tolist(),
            "lo": self.lo.tolist(),
            "hi": self.hi.tolist(),
            "confidence": self.confidence,
            "method": self.method,
            "n_runs": self.n_runs,
        }
