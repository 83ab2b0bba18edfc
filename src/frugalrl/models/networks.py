"""The networks of learned dynamics models (thesis §4.3, Fig. 4.2; SPEC §6).

- :class:`TransitionModel` ``T̂_T: (s, a) → s'``, trained on (4.30)
  (:func:`frugalrl.models.fit_transition_model`);
- :class:`BranchedMLP`, the network shape it (and GAAN's discriminator and autoencoder,
  :mod:`frugalrl.transfer.models`) is built from;
- :class:`TripletDims`, the state/action dimensions of a domain.

All are :class:`BranchedMLP` s: each input part (``s``, ``a``, ``s'``) passes its own branch
(64 → 128 by default), the branch outputs are concatenated (384 for a triplet, 256 for ``(s, a)``),
then a trunk (64) and a linear output layer. Triplets enter stacked as ``[s, a, s']`` rows
(:meth:`frugalrl.data.Triplets.stacked`). Networks work in float32 on already normalized data.

Constructors take an optional ``torch.Generator``: with one, every weight is drawn from it (the
same scheme as ``torch.nn.Linear``'s default), so models are reproducible without touching
torch's global random state.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
from torch import nn

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.data.types import Triplets
from frugalrl.errors import ParameterError, ShapeError
from frugalrl.models._torch import to_numpy, to_tensor
from frugalrl.models.config import NetworkConfig

__all__ = [
    "BranchedMLP",
    "TransitionModel",
    "TripletDims",
]

_ACTIVATIONS: dict[str, type[nn.Module]] = {
    "relu": nn.ReLU,
    "tanh": nn.Tanh,
    "elu": nn.ELU,
    "leaky_relu": nn.LeakyReLU,
}


@dataclass(frozen=True)
class TripletDims:
    """Dimensions of one domain's triplets ``(s, a, s')``."""

    obs_dim: int
    """Dimension of a state ``s`` (and of ``s'``)."""
    act_dim: int
    """Dimension of an action ``a``."""

    def __post_init__(self) -> None:
        for name in ("obs_dim", "act_dim"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ShapeError(f"{name} must be a positive integer, got {value!r}")
            object.__setattr__(self, name, int(value))

    @property
    def stacked_dim(self) -> int:
        """Columns of a stacked triplet ``[s, a, s']``: ``2 d_s + d_a``."""
        return 2 * self.obs_dim + self.act_dim

    @property
    def parts(self) -> tuple[int, int, int]:
        """Column counts of ``(s, a, s')``."""
        return (self.obs_dim, self.act_dim, self.obs_dim)

    @classmethod
    def of(cls, triplets: Triplets) -> TripletDims:
        """The dimensions of a triplet set."""
        return cls(triplets.obs_dim, triplets.act_dim)

    def check(self, triplets: Triplets, what: str) -> None:
        """Raise :class:`ShapeError` unless ``triplets`` have these dimensions."""
        got = TripletDims.of(triplets)
        if got != self:
            raise ShapeError(
                f"{what} have obs_dim={got.obs_dim}, act_dim={got.act_dim}; expected "
                f"obs_dim={self.obs_dim}, act_dim={self.act_dim}"
            )

    def to_dict(self) -> dict[str, int]:
        """``{"obs_dim": ..., "act_dim": ...}``."""
        return {"obs_dim": self.obs_dim, "act_dim": self.act_dim}


def _reset_linear(layer: nn.Linear, generator: torch.Generator) -> None:
    # torch.nn.Linear.reset_parameters, drawing from ``generator``.
    nn.init.kaiming_uniform_(layer.weight, a=math.sqrt(5), generator=generator)
    bound = 1.0 / math.sqrt(layer.in_features)
    nn.init.uniform_(layer.bias, -bound, bound, generator=generator)


def _mlp(widths: Sequence[int], activation: str, *, last_activation: bool) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i, (w_in, w_out) in enumerate(itertools.pairwise(widths)):
        layers.append(nn.Linear(w_in, w_out))
        if last_activation or i < len(widths) - 2:
            layers.append(_ACTIVATIONS[activation]())
    return nn.Sequential(*layers)


class BranchedMLP(nn.Module):
    """``f(x) = out(trunk(concat(branch_1(x_1), …, branch_k(x_k))))`` on stacked inputs.

    ``part_dims`` gives the column count of each part of a stacked input row (e.g. ``(d_s, d_a,
    d_s)`` for a triplet); each part has its own branch MLP.
    """

    def __init__(
        self,
        part_dims: Sequence[int],
        out_dim: int,
        network: NetworkConfig,
        *,
        output_activation: str = "linear",
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        if not part_dims or any(int(d) < 1 for d in part_dims) or out_dim < 1:
            raise ShapeError(f"invalid network dimensions: parts {list(part_dims)}, out {out_dim}")
        self.part_dims = tuple(int(d) for d in part_dims)
        self.in_dim = sum(self.part_dims)
        self.out_dim = int(out_dim)
        self.activation_name: str = network.activation
        branch = list(network.branch_hidden)
        self.branches = nn.ModuleList(
            _mlp([d, *branch], network.activation, last_activation=True) for d in self.part_dims
        )
        trunk = [branch[-1] * len(self.part_dims), *network.trunk_hidden, self.out_dim]
        self.trunk = _mlp(trunk, network.activation, last_activation=False)
        if output_activation == "tanh":
            self.trunk.append(nn.Tanh())
        elif output_activation != "linear":
            raise ParameterError(f"unknown output activation {output_activation!r}")
        if generator is not None:
            for module in self.modules():
                if isinstance(module, nn.Linear):
                    _reset_linear(module, generator)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, in_dim) stacked rows → (B, out_dim)."""
        return self.forward_parts(torch.split(x, list(self.part_dims), dim=1))

    def forward_parts(self, parts: Sequence[torch.Tensor]) -> torch.Tensor:
        """The same on the parts given separately, ``parts[i]`` of shape (B, part_dims[i])."""
        hidden = torch.cat([b(p) for b, p in zip(self.branches, parts, strict=True)], dim=1)
        out: torch.Tensor = self.trunk(hidden)
        return out


def _device(module: nn.Module) -> torch.device:
    return next(module.parameters()).device


class TransitionModel(nn.Module):
    """Deterministic target transition model ``T̂_T: S_T × A_T → S_T`` (4.30).

    ``forward(s, a)`` returns the predicted ``s'`` (with ``predict_delta`` the network outputs
    ``s' − s`` and ``s`` is added back). :meth:`predict` is the numpy, no-grad, batched form that
    makes this a :class:`~frugalrl.models.Predictor`.
    """

    def __init__(
        self,
        obs_dim: int,
        act_dim: int,
        *,
        network: NetworkConfig | None = None,
        predict_delta: bool = False,
        generator: torch.Generator | None = None,
    ) -> None:
        super().__init__()
        self.dims = TripletDims(obs_dim, act_dim)
        self.network = network if network is not None else NetworkConfig()
        self.predict_delta = bool(predict_delta)
        self.net = BranchedMLP(
            (self.dims.obs_dim, self.dims.act_dim),
            self.dims.obs_dim,
            self.network,
            generator=generator,
        )

    @property
    def obs_dim(self) -> int:
        """State dimension ``d_s``."""
        return self.dims.obs_dim

    @property
    def act_dim(self) -> int:
        """Action dimension ``d_a``."""
        return self.dims.act_dim

    def forward(self, obs: torch.Tensor, acts: torch.Tensor) -> torch.Tensor:
        """(B, d_s), (B, d_a) → predicted (B, d_s) next states."""
        out = self.net.forward_parts((obs, acts))
        return obs + out if self.predict_delta else out

    def predict(self, obs: FloatArray, acts: FloatArray, *, batch_size: int = 8192) -> FloatArray:
        """Predicted next states for numpy batches (no gradient), float64 (n, d_s)."""
        obs = as_float_array("obs", obs, ndim=2)
        acts = as_float_array("acts", acts, ndim=2)
        if obs.shape[1] != self.obs_dim or acts.shape[1] != self.act_dim:
            raise ShapeError(
                f"model expects obs with {self.obs_dim} and acts with {self.act_dim} columns, "
                f"got {obs.shape[1]} and {acts.shape[1]}"
            )
        if obs.shape[0] != acts.shape[0]:
            raise ShapeError(f"obs has {obs.shape[0]} rows but acts has {acts.shape[0]}")
        device = _device(self)
        out = np.empty_like(obs)
        with torch.inference_mode():
            for start in range(0, obs.shape[0], batch_size):
                sl = slice(start, start + batch_size)
                pred = self(to_tensor(obs[sl], device), to_tensor(acts[sl], device))
                out[sl] = to_numpy(pred)
        return out
