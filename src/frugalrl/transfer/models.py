"""The GAAN networks of instance transfer (thesis §4.3, Fig. 4.2, Algorithm 3; SPEC §6).

- :class:`TransitionModel` ``T̂_T: (s, a) → s'``, trained on (4.30) (defined in
  :mod:`frugalrl.models.networks`, re-exported here);
- :class:`Discriminator` ``D̂_T: Z_T → (0, 1)``, trained on (4.32);
- :class:`TripletAutoencoder` with encoder ``M: Z_S → Z_T`` and decoder ``M⁻¹: Z_T → Z_S``,
  trained on (4.34).

All are :class:`BranchedMLP` s (:mod:`frugalrl.models.networks`): each input part (``s``, ``a``,
``s'``) passes its own branch, the branch outputs are concatenated, then a trunk and a linear
output layer. Networks work in float32 on already normalized data.
"""

from __future__ import annotations

import torch
from torch import nn

from frugalrl.models.config import NetworkConfig
from frugalrl.models.networks import BranchedMLP, TransitionModel, TripletDims

__all__ = [
    "BranchedMLP",
    "Discriminator",
    "TransitionModel",
    "TripletAutoencoder",
    "TripletDims",
]


class Discriminator(nn.Module):
    """Target discriminator ``D̂_T: Z_T → (0, 1)`` (4.32), ``D̂_T(z) = sigmoid(logit(z))``.

    ``forward`` returns the logit: losses use ``binary_cross_entropy_with_logits``, whose
    ``log σ`` / ``log(1 − σ)`` are computed stably (``−log D̂`` of (4.33) is ``softplus(−logit)``).
    :meth:`probability` gives ``D̂_T`` itself.
    """

    def __init__(
        self,
        dims: TripletDims,
        *,
        network: NetworkConfig | None = None,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        self.dims = dims
        self.network = network if network is not None else NetworkConfig()
        self.net = BranchedMLP(dims.parts, 1, self.network, generator=generator)

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        """(B, 2 d_s + d_a) stacked target triplets → (B,) logits."""
        out: torch.Tensor = self.net(z).squeeze(1)
        return out

    def probability(self, z: torch.Tensor) -> torch.Tensor:
        """``D̂_T(z)`` in (0, 1): the probability that ``z`` is a genuine target triplet."""
        return torch.sigmoid(self(z))


class TripletAutoencoder(nn.Module):
    """Encoder ``M: Z_S → Z_T`` and decoder ``M⁻¹: Z_T → Z_S`` on stacked triplets (§4.3.1).

    The encoder maps a source row ``[s_S, a_S, s'_S]`` to a target row ``[ŝ_T, â_T, ŝ'_T]``; the
    decoder maps back. ``forward(z_S)`` returns ``(M(z_S), M⁻¹(M(z_S)))``.
    """

    def __init__(
        self,
        source: TripletDims,
        target: TripletDims,
        *,
        network: NetworkConfig | None = None,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        self.source = source
        self.target = target
        self.network = network if network is not None else NetworkConfig()
        out = self.network.autoencoder_output
        self.encoder = BranchedMLP(
            source.parts,
            target.stacked_dim,
            self.network,
            output_activation=out,
            generator=generator,
        )
        self.decoder = BranchedMLP(
            target.parts,
            source.stacked_dim,
            self.network,
            output_activation=out,
            generator=generator,
        )

    def forward(self, z_source: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(B, source.stacked_dim) → (mapped (B, target.stacked_dim), reconstruction)."""
        z_target = self.encoder(z_source)
        return z_target, self.decoder(z_target)
