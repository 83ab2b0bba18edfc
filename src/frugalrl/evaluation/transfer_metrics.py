"""Transfer-learning metrics of learning curves (thesis §4.2.3, after Taylor & Stone 2009).

A learning curve is ``(x, y)``: ``x`` strictly increasing (training samples or iterations), ``y``
the performance measured at each ``x`` (e.g. a real-env success rate). For a curve learnt with
transfer and one learnt without it (the baseline) on the same grid:

- **Jumpstart**: ``y_transfer[0] − y_baseline[0]``, the gain in initial performance;
- **Ultimate performance**: the mean of the last ``k`` points of a curve (its final level);
- **Overall reward**: the area under the curve, ``∫ y dx`` by the trapezoid rule;
- **Transfer efficiency** (4.28): ``r = (A_transfer − A_baseline) / |A_baseline|``;
- **Time to threshold**: the first ``x`` at which ``y ≥ threshold``.

All functions are pure and reject NaN, empty or mismatched curves with a
:class:`~frugalrl.errors.FrugalError`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
import scipy.integrate
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.errors import EmptyDataError, ParameterError, ShapeError

__all__ = [
    "TransferMetrics",
    "area_under_curve",
    "jumpstart",
    "time_to_threshold",
    "transfer_efficiency",
    "ultimate_performance",
]


def _y(name: str, y: ArrayLike) -> FloatArray:
    arr = as_float_array(name, y, ndim=1)
    if arr.size == 0:
        raise EmptyDataError(f"{name} is an empty curve; give at least one point")
    return arr


def _xy(x: ArrayLike, y: ArrayLike, *, name: str = "y") -> tuple[FloatArray, FloatArray]:
    xa, ya = _y("x", x), _y(name, y)
    if xa.shape != ya.shape:
        raise ShapeError(f"x has {xa.size} points but {name} has {ya.size}; give one y per x")
    if xa.size > 1 and np.any(np.diff(xa) <= 0):
        raise ParameterError("x must be strictly increasing (sample counts or iterations)")
    return xa, ya


def _check_same_grid(x: FloatArray, x_baseline: ArrayLike | None) -> None:
    if x_baseline is None:
        return
    xb = _y("x_baseline", x_baseline)
    if xb.shape != x.shape or not np.array_equal(xb, x):
        raise ParameterError(
            "the transfer and baseline curves have different x grids; evaluate both at the "
            "same x (areas over different grids are not comparable)"
        )


def jumpstart(y_transfer: ArrayLike, y_baseline: ArrayLike) -> float:
    """Jumpstart (§4.2.3): the initial performance with transfer minus without it,
    ``y_transfer[0] − y_baseline[0]`` (both measured at the first point of the grid, x[0])."""
    return float(_y("y_transfer", y_transfer)[0] - _y("y_baseline", y_baseline)[0])


def ultimate_performance(y: ArrayLike, *, last: int = 1) -> float:
    """Ultimate (asymptotic) performance (§4.2.3): the mean of the last ``last`` points of ``y``
    (``last = 1``: the final point; more points average out evaluation noise)."""
    arr = _y("y", y)
    if isinstance(last, bool) or not isinstance(last, int | np.integer) or last < 1:
        raise ParameterError(f"last must be an integer >= 1, got {last!r}")
    if last > arr.size:
        raise ParameterError(f"last = {last} exceeds the curve's {arr.size} points; lower it")
    return float(np.mean(arr[-int(last) :]))


def area_under_curve(x: ArrayLike, y: ArrayLike) -> float:
    """Overall reward (§4.2.3): the area under the learning curve, ``∫ y dx`` over
    ``[x[0], x[-1]]`` by the trapezoid rule (``scipy.integrate.trapezoid``); needs >= 2 points."""
    xa, ya = _xy(x, y)
    if xa.size < 2:
        raise EmptyDataError("the area under a curve needs at least 2 points, got 1")
    return float(scipy.integrate.trapezoid(ya, xa))


def transfer_efficiency(
    x: ArrayLike,
    y_transfer: ArrayLike,
    y_baseline: ArrayLike,
    *,
    x_baseline: ArrayLike | None = None,
) -> float:
    """Transfer efficiency, eq. (4.28): ``r = (A_transfer − A_baseline) / |A_baseline|``, ``A``
    the :func:`area_under_curve` of each curve on the common grid ``x``.

    (4.28) divides by ``A_baseline``; the absolute value keeps ``r > 0`` meaning "more area with
    transfer" when the areas are negative (e.g. returns of a cost); for curves ``y >= 0`` (success
    rates) it is (4.28) exactly. ``x_baseline``, if given, must equal ``x``: areas over different
    grids are not comparable. Raises :class:`ParameterError` when the grids differ or the baseline
    area is 0 (the ratio is undefined; compare the areas' difference instead).
    """
    xa, yt = _xy(x, y_transfer, name="y_transfer")
    _check_same_grid(xa, x_baseline)
    _, yb = _xy(xa, y_baseline, name="y_baseline")
    a_t, a_b = area_under_curve(xa, yt), area_under_curve(xa, yb)
    if a_b == 0.0:
        raise ParameterError(
            "the baseline curve's area is 0, so transfer efficiency (4.28) is undefined; "
            "report the difference of the areas instead"
        )
    return float((a_t - a_b) / abs(a_b))


def time_to_threshold(x: ArrayLike, y: ArrayLike, threshold: float) -> float | None:
    """Time to threshold (§4.2.3): the first grid point ``x[i]`` with ``y[i] >= threshold``, or
    None if the curve never reaches it. No interpolation between grid points: the answer is a
    point where the performance was measured (``x[0]`` if the curve starts at the threshold)."""
    xa, ya = _xy(x, y)
    t = float(threshold)
    if not np.isfinite(t):
        raise ParameterError(f"threshold must be a finite number, got {threshold!r}")
    hit = np.flatnonzero(ya >= t)
    return float(xa[hit[0]]) if hit.size else None


def _finite_or_none(name: str, v: float | None) -> None:
    if v is not None and not np.isfinite(v):
        raise ParameterError(f"{name} must be finite or None, got {v!r}")


@dataclass(frozen=True)
class TransferMetrics:
    """The §4.2.3 metrics of one (transfer, baseline) pair of learning curves on one grid.

    Build it with :meth:`from_curves`.
    """

    jumpstart: float
    """``y_transfer[0] − y_baseline[0]`` (:func:`jumpstart`)."""
    ultimate_transfer: float
    """Mean of the transfer curve's last ``last`` points (:func:`ultimate_performance`)."""
    ultimate_baseline: float
    """Mean of the baseline curve's last ``last`` points."""
    auc_transfer: float
    """Area under the transfer curve (:func:`area_under_curve`)."""
    auc_baseline: float
    """Area under the baseline curve."""
    transfer_efficiency: float | None
    """(4.28) (:func:`transfer_efficiency`); None when the baseline area is 0 (undefined)."""
    time_to_threshold_transfer: float | None
    """First x where the transfer curve reaches ``threshold`` (None: never)."""
    time_to_threshold_baseline: float | None
    """First x where the baseline curve reaches ``threshold`` (None: never)."""
    threshold: float
    """The performance level of the times to threshold."""
    last: int
    """Points averaged by the ultimate performances."""

    def __post_init__(self) -> None:
        for name in (
            "jumpstart",
            "ultimate_transfer",
            "ultimate_baseline",
            "auc_transfer",
            "auc_baseline",
            "threshold",
        ):
            _finite_or_none(name, getattr(self, name))
        for name in (
            "transfer_efficiency",
            "time_to_threshold_transfer",
            "time_to_threshold_baseline",
        ):
            _finite_or_none(name, getattr(self, name))
        if isinstance(self.last, bool) or not isinstance(self.last, int) or self.last < 1:
            raise ParameterError(f"last must be an integer >= 1, got {self.last!r}")

    @property
    def ultimate_gain(self) -> float:
        """``ultimate_transfer − ultimate_baseline``."""
        return self.ultimate_transfer - self.ultimate_baseline

    @classmethod
    def from_curves(
        cls,
        x: ArrayLike,
        y_transfer: ArrayLike,
        y_baseline: ArrayLike,
        *,
        threshold: float,
        last: int = 1,
        x_baseline: ArrayLike | None = None,
    ) -> TransferMetrics:
        """All metrics of the transfer curve ``(x, y_transfer)`` against the baseline
        ``(x, y_baseline)`` (``x_baseline``, if given, must equal ``x``)."""
        xa, yt = _xy(x, y_transfer, name="y_transfer")
        _check_same_grid(xa, x_baseline)
        _, yb = _xy(xa, y_baseline, name="y_baseline")
        a_b = area_under_curve(xa, yb)
        return cls(
            jumpstart=jumpstart(yt, yb),
            ultimate_transfer=ultimate_performance(yt, last=last),
            ultimate_baseline=ultimate_performance(yb, last=last),
            auc_transfer=area_under_curve(xa, yt),
            auc_baseline=a_b,
            transfer_efficiency=None if a_b == 0.0 else transfer_efficiency(xa, yt, yb),
            time_to_threshold_transfer=time_to_threshold(xa, yt, threshold),
            time_to_threshold_baseline=time_to_threshold(xa, yb, threshold),
            threshold=float(threshold),
            last=int(last),
        )

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of the fields and ``ultimate_gain``."""
        return {**asdict(self), "ultimate_gain": self.ultimate_gain}
