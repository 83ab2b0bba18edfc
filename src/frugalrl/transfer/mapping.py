"""The learned inter-task mapping ``M: Z_S → Z_T`` and its inverse ``M⁻¹`` (thesis §4.3), the
first-class output of :func:`~frugalrl.transfer.fit_gaan`.

A :class:`Mapping` wraps a trained :class:`~frugalrl.transfer.TripletAutoencoder`: it converts
normalized source triplets into synthetic target triplets (:meth:`Mapping.to_target`, line 11 of
Algorithm 3: ``D̂_T ← M(D_S)``) and back (:meth:`Mapping.to_source`), in batched no-grad float32
inference.
"""

from __future__ import annotations

import numpy as np
import torch

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.data.types import Triplets
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError
from frugalrl.models._torch import to_numpy, to_tensor, torch_threads
from frugalrl.models.networks import (
    BranchedMLP,
    TripletDims,
)
from frugalrl.transfer._fast import FusedNet
from frugalrl.transfer.config import GAANConfig
from frugalrl.transfer.models import TripletAutoencoder

__all__ = ["Mapping"]

_DEFAULT_BATCH = 4096  # rows per forward pass; 1k-8k measured fastest on one CPU thread


class Mapping:
    """Inter-task mapping between a source and a target domain, on normalized triplets."""

    def __init__(self, autoencoder: TripletAutoencoder, config: GAANConfig | None = None) -> None:
        if not isinstance(autoencoder, TripletAutoencoder):
            raise ParameterError(
                f"autoencoder must be a TripletAutoencoder, got {type(autoencoder).__name__}"
            )
        self.autoencoder = autoencoder.eval()
        self.config = config if config is not None else GAANConfig()

    @property
    def source_dims(self) -> TripletDims:
        """Dimensions of the source triplets (the input of ``M``)."""
        return self.autoencoder.source

    @property
    def target_dims(self) -> TripletDims:
        """Dimensions of the target triplets (the output of ``M``)."""
        return self.autoencoder.target

    def to_target(
        self,
        source: Triplets,
        *,
        batch_size: int = _DEFAULT_BATCH,
        torch_threads: int | None = None,
    ) -> Triplets:
        """``M(z_S)``: synthetic target triplets, one per source triplet."""
        self._check("source", source, self.source_dims)
        z = self.encode(source.stacked(), batch_size=batch_size, torch_threads=torch_threads)
        d = self.target_dims
        return Triplets.from_stacked(z, d.obs_dim, d.act_dim)

    def to_source(
        self,
        target: Triplets,
        *,
        batch_size: int = _DEFAULT_BATCH,
        torch_threads: int | None = None,
    ) -> Triplets:
        """``M⁻¹(z_T)``: the inverse mapping, target triplets to source triplets."""
        self._check("target", target, self.target_dims)
        z = self.decode(target.stacked(), batch_size=batch_size, torch_threads=torch_threads)
        d = self.source_dims
        return Triplets.from_stacked(z, d.obs_dim, d.act_dim)

    def encode(
        self,
        z_source: FloatArray,
        *,
        batch_size: int = _DEFAULT_BATCH,
        torch_threads: int | None = None,
    ) -> FloatArray:
        """``M`` on stacked source rows (n, 2 d_s + d_a) → stacked target rows."""
        return self._run(self.autoencoder.encoder, "z_source", z_source, batch_size, torch_threads)

    def decode(
        self,
        z_target: FloatArray,
        *,
        batch_size: int = _DEFAULT_BATCH,
        torch_threads: int | None = None,
    ) -> FloatArray:
        """``M⁻¹`` on stacked target rows → stacked source rows."""
        return self._run(self.autoencoder.decoder, "z_target", z_target, batch_size, torch_threads)

    def _check(self, what: str, triplets: object, dims: TripletDims) -> None:
        if not isinstance(triplets, Triplets):
            raise ParameterError(f"{what} must be Triplets, got {type(triplets).__name__}")
        dims.check(triplets, f"{what} triplets")

    def _run(
        self,
        net: BranchedMLP,
        name: str,
        z: FloatArray,
        batch_size: int,
        threads: int | None,
    ) -> FloatArray:
        # Validation once per call; then per batch: float32 conversion into the padded
        # branch-batched layout, the fused forward pass (one bmm per layer for all branches,
        # :mod:`frugalrl.transfer._fast`), and a float32 → float64 copy into the output.
        z = as_float_array(name, z, ndim=2)
        if z.shape[1] != net.in_dim:
            raise ShapeError(f"{name} must have {net.in_dim} columns, got {z.shape[1]}")
        if isinstance(batch_size, bool) or not isinstance(batch_size, int) or batch_size < 1:
            raise ParameterError(f"batch_size must be a positive integer, got {batch_size!r}")
        n_threads = self.config.torch_threads if threads is None else int(threads)
        device = next(net.parameters()).device
        result: FloatArray = np.empty((z.shape[0], net.out_dim), dtype=np.float64)
        with torch_threads(n_threads), torch.inference_mode():
            if device.type != "cpu":
                x = to_tensor(z, device)
                out = torch.empty((z.shape[0], net.out_dim), dtype=torch.float32, device=device)
                for start in range(0, z.shape[0], batch_size):
                    out[start : start + batch_size] = net(x[start : start + batch_size])
                result[:] = to_numpy(out)
            else:
                fused = FusedNet(net)
                source = torch.from_numpy(z)
                target = torch.from_numpy(result)
                for start in range(0, z.shape[0], batch_size):
                    rows = slice(start, start + batch_size)
                    target[rows] = fused(fused.pad_input(source[rows]))
        if not np.all(np.isfinite(result)):
            raise NonFiniteError(
                "the mapping produced NaN or infinite values: the networks diverged in "
                "training, or the inputs are far outside the normalized range"
            )
        return result

    def __repr__(self) -> str:
        s, t = self.source_dims, self.target_dims
        return (
            f"Mapping(source=(obs {s.obs_dim}, act {s.act_dim}), "
            f"target=(obs {t.obs_dim}, act {t.act_dim}))"
        )
