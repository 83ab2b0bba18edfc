"""Diagnostics of a learned inter-task mapping: does ``M(D_S)`` carry source information?

A GAAN mapping can fool its discriminator while collapsing every source row onto a few target
points, or while producing ``(s, a, s')`` rows whose ``s'`` no true target step would give. Two
numbers tell these apart, both on mapped rows in normalized target units:

- :func:`mapping_coverage`: how much of the target's state spread the mapped states span,
  ``mean_j (q99_j − q1_j)(mapped) / (q99_j − q1_j)(reference)`` (≈ 0 for a collapsed mapping,
  1 for mapped states spread like the reference's);
- :func:`true_step_error`: the median Euclidean distance between the mapped ``s'`` and the true
  target step from the mapped ``(s, a)``, given a simulator (0 for dynamics-consistent rows).

:func:`~frugalrl.transfer.fit_gaan` records both per adversarial iteration in
:class:`~frugalrl.transfer.GAANHistory` (``mapped_coverage``, ``mapped_state_range``,
``mapped_true_step_error``). All functions are pure: they draw no random numbers.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from frugalrl._validation import FloatArray
from frugalrl.data.types import Triplets
from frugalrl.errors import ShapeError

__all__ = [
    "COVERAGE_QUANTILES",
    "TrueStep",
    "coverage_from_width",
    "mapping_coverage",
    "state_width",
    "true_step_error",
]

TrueStep = Callable[[FloatArray, FloatArray], FloatArray]
"""A simulator in normalized target units: ``(obs (n, d_s), acts (n, d_a)) → next obs (n, d_s)``."""

COVERAGE_QUANTILES = (1.0, 99.0)
"""Percentiles whose gap is a column's spread in :func:`mapping_coverage` (robust to outliers)."""


def state_width(states: FloatArray) -> FloatArray:
    """Per column ``q99 − q1`` of ``states`` ``(n, d)`` (numpy's linear percentiles) → ``(d,)``."""
    x = np.asarray(states, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] == 0:
        raise ShapeError(f"states must be a non-empty (n, d) array, got shape {x.shape}")
    lo, hi = np.percentile(x, COVERAGE_QUANTILES, axis=0)
    width: FloatArray = hi - lo
    return width


def coverage_from_width(states: FloatArray, reference_width: FloatArray) -> float:
    """:func:`mapping_coverage` of the states ``(n, d)`` against a precomputed
    :func:`state_width` ``(d,)`` of the reference states.

    Columns where the reference width is 0 (a constant target column) are left out of the mean;
    NaN if every column is, or if ``states`` hold a non-finite value.
    """
    ref = np.asarray(reference_width, dtype=np.float64)
    x = np.asarray(states, dtype=np.float64)
    if x.ndim != 2 or x.shape[1] != ref.shape[0]:
        raise ShapeError(
            f"states of shape {x.shape} do not match a reference of {ref.shape[0]} columns"
        )
    if not np.all(np.isfinite(x)):
        return float("nan")
    keep = ref > 0
    if not np.any(keep):
        return float("nan")
    return float(np.mean(state_width(x)[keep] / ref[keep]))


def mapping_coverage(mapped: Triplets, reference: Triplets) -> float:
    """The fraction of the reference's state spread that the mapped states span.

    ``coverage = mean_j (q99_j − q1_j of mapped.obs) / (q99_j − q1_j of reference.obs)`` over
    the state columns ``j`` (1st and 99th percentiles, numpy's linear interpolation; columns
    where the reference's gap is 0 are left out, NaN if all are). A mapping that collapses every
    row to one point scores 0; mapped states spread like the reference's score 1 (the same rows:
    exactly 1); above 1 means wider than the reference. ``mapped`` is ``M(D_S)`` in normalized
    target units, ``reference`` the target training triplets ``D_T``.
    """
    if mapped.obs_dim != reference.obs_dim:
        raise ShapeError(
            f"mapped states have {mapped.obs_dim} columns, the reference's {reference.obs_dim}"
        )
    return coverage_from_width(mapped.obs, state_width(reference.obs))


def true_step_error(
    obs: FloatArray, acts: FloatArray, next_obs: FloatArray, true_step: TrueStep
) -> float:
    """``median_i ‖next_obs_i − true_step(obs, acts)_i‖₂`` over the rows: how far the mapped
    ``s'`` lie from where the target's true dynamics would take the mapped ``(s, a)``.

    ``true_step`` must return an ``(n, d_s)`` array; NaN if any value is non-finite.
    """
    expected = np.asarray(true_step(obs, acts), dtype=np.float64)
    nxt = np.asarray(next_obs, dtype=np.float64)
    if expected.shape != nxt.shape:
        raise ShapeError(
            f"true_step returned shape {expected.shape} for {nxt.shape[0]} rows; expected "
            f"{nxt.shape} (normalized next states)"
        )
    if not (np.all(np.isfinite(expected)) and np.all(np.isfinite(nxt))):
        return float("nan")
    return float(np.median(np.linalg.norm(nxt - expected, axis=1)))
