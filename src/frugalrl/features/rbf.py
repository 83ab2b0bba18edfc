"""Gaussian radial basis functions (SPEC §3), the usual linear-architecture basis for LSTDQ/LSPI
on continuous spaces (thesis §2, eqs. 2.31-2.34).

``φ_j(y) = exp(-½ Σ_i ((y_i - c_ji) / w_ji)²)`` for centres ``c_j`` and widths ``w_j`` (one per
dimension), so ``φ_j(c_j) = 1``; ``y = [parts...]``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.errors import EmptyDataError, ParameterError, ShapeError
from frugalrl.features.base import _check_dims, _with_constant, stack_parts

__all__ = ["RBFFeatures", "rbf_features"]


def rbf_features(y: ArrayLike, centers: ArrayLike, widths: ArrayLike) -> FloatArray:
    """(n, m) Gaussian RBF values of ``y`` (n, D) at ``centers`` (m, D) with ``widths``
    broadcastable to (m, D) (a scalar, one width per dimension (D,), or one per centre and
    dimension (m, D))."""
    y2 = stack_parts(y)
    c = as_float_array("centers", centers, ndim=2)
    try:
        w = np.broadcast_to(as_float_array("widths", widths), c.shape)
    except ValueError:
        raise ShapeError(
            f"widths of shape {np.shape(widths)} do not fit centres of shape {c.shape}"
        ) from None
    if np.any(w <= 0):
        raise ParameterError("RBF widths must be > 0")
    if y2.shape[1] != c.shape[1]:
        raise ShapeError(f"RBF centres are {c.shape[1]}-dimensional, inputs have {y2.shape[1]}")
    z = (y2[:, None, :] - c[None, :, :]) / w[None, :, :]
    return np.asarray(np.exp(-0.5 * np.einsum("nmd,nmd->nm", z, z)), dtype=np.float64)


@dataclass(frozen=True, eq=False)
class RBFFeatures:
    """Gaussian RBFs at fixed centres; use :meth:`grid` for a regular grid of centres."""

    centers: FloatArray
    """(m, D) centres ``c_j``."""
    widths: FloatArray
    """(m, D) widths ``w_j`` (> 0); the constructor broadcasts a scalar or a (D,) array."""
    constant: bool = False
    """Append a constant column of ones."""

    def __post_init__(self) -> None:
        c = as_float_array("centers", self.centers, ndim=2)
        if c.shape[0] == 0 or c.shape[1] == 0:
            raise EmptyDataError(f"RBF centres have shape {c.shape}; need at least one centre")
        w = as_float_array("widths", self.widths, ndim=(0, 1, 2))
        try:
            w = np.broadcast_to(w, c.shape)
        except ValueError:
            raise ShapeError(
                f"widths of shape {w.shape} do not fit centres of shape {c.shape}; give a "
                f"scalar, ({c.shape[1]},) or {c.shape}"
            ) from None
        if np.any(w <= 0):
            raise ParameterError("RBF widths must be > 0")
        for name, arr in (("centers", c), ("widths", w)):
            frozen = np.array(arr, dtype=np.float64, copy=True)
            frozen.setflags(write=False)
            object.__setattr__(self, name, frozen)

    @classmethod
    def grid(
        cls,
        low: ArrayLike,
        high: ArrayLike,
        n_per_dim: int | Any,
        *,
        width: ArrayLike | None = None,
        constant: bool = False,
    ) -> RBFFeatures:
        """Centres on the regular grid ``linspace(low_i, high_i, n_i)`` in every dimension.

        Centre order: row-major over the grid (the last dimension varies fastest, as
        ``itertools.product``). ``n_per_dim`` is an int or one int per dimension; a dimension with
        one point gets its centre at ``(low_i + high_i) / 2``. ``width`` (a scalar or one per
        dimension) defaults to the grid spacing ``(high_i - low_i) / (n_i - 1)`` (for ``n_i = 1``:
        ``high_i - low_i``, or 1 if that is 0).
        """
        lo = np.atleast_1d(as_float_array("low", low, ndim=(0, 1)))
        hi = np.atleast_1d(as_float_array("high", high, ndim=(0, 1)))
        lo, hi = np.broadcast_arrays(lo, hi)
        if np.any(hi < lo):
            raise ParameterError(f"high < low in the RBF grid bounds {lo.tolist()}, {hi.tolist()}")
        d = lo.shape[0]
        counts = np.broadcast_to(np.asarray(n_per_dim), (d,))
        if counts.dtype.kind not in "iu" or np.any(counts < 1):
            raise ParameterError(f"n_per_dim must be integer(s) >= 1, got {n_per_dim!r}")
        axes = [
            np.linspace(lo[i], hi[i], int(counts[i]))
            if counts[i] > 1
            else np.array([0.5 * (lo[i] + hi[i])])
            for i in range(d)
        ]
        centers = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, d)
        if width is None:
            span = hi - lo
            w = np.where(counts > 1, span / np.maximum(counts - 1, 1), span)
            w = np.where(w > 0, w, 1.0)
        else:
            w = np.broadcast_to(as_float_array("width", width, ndim=(0, 1)), (d,))
        return cls(centers, w, constant=constant)

    @property
    def n_centers(self) -> int:
        """Number of centres m."""
        return int(self.centers.shape[0])

    def out_dim(self, *part_dims: int) -> int:
        """m (+1 with ``constant``); the inputs must have D columns in total."""
        total = _check_dims(part_dims)
        if total != self.centers.shape[1]:
            raise ShapeError(
                f"RBF centres are {self.centers.shape[1]}-dimensional, inputs have {total}"
            )
        return self.n_centers + int(self.constant)

    def __call__(self, *parts: ArrayLike) -> FloatArray:
        """(n, m [+1]) RBF values of ``y = [parts...]``."""
        return _with_constant(
            rbf_features(stack_parts(*parts), self.centers, self.widths), self.constant
        )
