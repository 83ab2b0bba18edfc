"""Dynamics-consistent inter-task mappings (classical inter-task mapping structure, Taylor et al.
2007, trained on the terms of the thesis's (4.34); issue 8; SPEC §6 "Beyond Algorithm 3").

The thesis's GAAN encoder maps a whole triplet ``(s, a, s')`` at once, so ``s`` and ``s'`` can be
sent through different functions and the source's dynamics are not carried over. Here a mapping is
a *state map* ``χ_S: S_S → S_T`` applied to both ``s`` and ``s'`` and an *action map*
``χ_A: A_S → A_T``:

    M(s, a, s') = (χ_S(s), χ_A(a), χ_S(s')),    M⁻¹(ŝ, â, ŝ') = (χ_S⁻¹(ŝ), χ_A⁻¹(â), χ_S⁻¹(ŝ')),

with the inverse maps learned as separate maps of the same class. Map classes
(:data:`MapClass`): ``"affine-diag"`` (each target component an affine function of one assigned
source component), ``"affine"`` (full affine) and ``"mlp"`` (affine plus a small tanh MLP
residual, enough to express Pendulum's angle from ``(cos θ, sin θ)``). Training minimizes (4.34)
with the structure built in (:func:`structured_loss`):

    λ_R ‖z_S − M⁻¹(M(z_S))‖₁ + λ_T w(ŝ, â) ‖T̂_T(ŝ, â) − ŝ'‖²₂ + λ_D (−log D̂_T(φ(M(z_S)))),

alternating with the discriminator as Algorithm 3 does (:func:`fit_structured`). Two variants let
the mapped data reach beyond the target data's footprint (both off by default):

- **support-weighted model consistency** (``support_weighting="knn"``): ``w`` is a Gaussian of the
  distance from the mapped ``(ŝ, â)`` to its k-th nearest target ``(s, a)``, so ``T̂_T`` — which
  was fitted on ``D_T`` and extrapolates arbitrarily — is trusted only where it has data;
- **a discriminator on dynamics** (``discriminator_input``): ``φ`` gives ``D̂_T`` the triplet
  ``(s, a, s')`` (the thesis), ``(s, a, s' − s)``, or only ``(a, s' − s)`` — what a transition
  does, not where it happens, so the state marginal of ``D_T`` is no longer imposed.

The state map can be initialised from a Gromov–Wasserstein correspondence
(:mod:`frugalrl.transfer.gw`; ``init="gw"``), and kind ``"gw"`` of :func:`fit_mapping` is that
alignment alone (no adversarial training), the non-adversarial baseline. :func:`fit_mapping` is
the selector over every kind, the thesis's Algorithm 3 (``"thesis"``, :func:`fit_gaan` unchanged)
included; every result has ``to_target(source) -> Triplets`` like
:class:`~frugalrl.transfer.Mapping`, so it pools with target data the same way.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Literal, Protocol, get_args, runtime_checkable

import numpy as np
import torch
from scipy.optimize import linear_sum_assignment
from torch import nn
from torch.nn import functional

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.config import (
    Count,
    Iterations,
    NonNegativeFloat,
    NonNegativeInt,
    PositiveFloat,
    Width,
    check_fields,
)
from frugalrl.data.types import Triplets
from frugalrl.errors import NonFiniteError, ParameterError, ShapeError
from frugalrl.models._torch import (
    adam,
    check_seed,
    child_seeds,
    frozen,
    make_generator,
    run_epochs,
    to_numpy,
    to_tensor,
    torch_threads,
)
from frugalrl.models.config import (
    NetworkConfig,
    Reduction,
    TrainSettings,
    TransitionModelConfig,
)
from frugalrl.models.networks import (
    BranchedMLP,
    TransitionModel,
    TripletDims,
)
from frugalrl.models.training import _check_triplets, fit_transition_model
from frugalrl.transfer.config import GAANConfig
from frugalrl.transfer.gw import GWConfig, barycentric_targets, gw_coupling, gw_features
from frugalrl.transfer.train import (
    AutoencoderLoss,
    fit_gaan,
    history_to_dict,
)

__all__ = [
    "DiscriminatorInput",
    "FittedMapping",
    "InterTaskMaps",
    "MapClass",
    "MappingConfig",
    "MappingKind",
    "StructuredHistory",
    "StructuredMapping",
    "StructuredMappingConfig",
    "StructuredResult",
    "TripletMapping",
    "discriminator_features",
    "fit_mapping",
    "fit_structured",
    "knn_support_weights",
    "map_from_spec",
    "map_spec",
    "structured_loss",
]

MapClass = Literal["affine-diag", "affine", "mlp"]
MappingKind = Literal["thesis", "affine-diag", "affine", "mlp", "gw"]
DiscriminatorInput = Literal["triplet", "delta", "dynamics"]
SupportWeighting = Literal["none", "knn"]
Init = Literal["gw", "random"]

_BATCH = 8192


# --------------------------------------------------------------------------------------------
# configuration


@dataclass(frozen=True)
class StructuredMappingConfig:
    """Hyperparameters of a dynamics-consistent mapping (:func:`fit_structured`).

    Loss weights and the discriminator settings default to Table 4.2's; the mapping's own
    training (``mapping``, ``adversarial_iterations``) is shorter than the thesis's autoencoder
    (68 epochs × 20 iterations), since an affine map has a handful of parameters.
    """

    state_map: MapClass = "affine"
    """Class of ``χ_S`` (and of its inverse): ``"affine-diag"``, ``"affine"`` or ``"mlp"``."""
    action_map: MapClass = "affine"
    """Class of ``χ_A`` (and of its inverse). Affine by default: the thesis's actions are 1-D,
    and a discrete source's actions (CartPole's ±1 codes) take two values, which any class maps
    to two target actions."""
    state_assignment: tuple[NonNegativeInt, ...] | None = None
    """For ``"affine-diag"``: the source component feeding each target state component. None:
    with ``init="gw"``, by largest absolute correlation with the (oriented) GW correspondence,
    one-to-one where the dimensions allow; with ``init="random"``, ``j mod d_S``."""
    mlp_hidden: tuple[Width, ...] = (32, 32)
    """Hidden widths of the residual MLP of ``"mlp"`` maps (tanh activations)."""
    init: Init = "gw"
    """``"gw"``: fit the maps to a Gromov–Wasserstein correspondence first
    (:mod:`frugalrl.transfer.gw`); ``"random"``: PyTorch's default layer initialisation."""
    gw: GWConfig = field(default_factory=GWConfig)
    """Settings of the GW alignment used by ``init="gw"`` and by kind ``"gw"``."""
    orient: bool = True
    """Resolve the symmetries GW cannot see (reflections and axis swaps of box-like data): among
    the signed permutations of the matched target states and sign flips of the matched actions,
    keep the one whose least-squares map best satisfies the model consistency (4.31)."""
    gw_fit_steps: Iterations = 300
    """Adam steps fitting an MLP map's residual to the GW correspondence (affine parts are
    solved in closed form by least squares)."""
    lambda_r: NonNegativeFloat = 12.62707
    """λ_R, weight of the L1 reconstruction through the inverse maps (4.29); Table 4.2."""
    lambda_t: NonNegativeFloat = 1.14826
    """λ_T, weight of the model-consistency term ``‖T̂_T(ŝ, â) − ŝ'‖²`` (4.31); Table 4.2."""
    lambda_d: NonNegativeFloat = 5.31979
    """λ_D, weight of the adversarial term ``−log D̂_T`` (4.33); Table 4.2. 0 turns the
    discriminator off (no pre-training, no adversarial steps)."""
    support_weighting: SupportWeighting = "none"
    """``"knn"``: weight each row's λ_T term by :func:`knn_support_weights` of its mapped
    ``(ŝ, â)`` against the target ``(s, a)`` rows (weights normalized to mean 1 within a batch);
    ``"none"``: (4.31) as printed."""
    support_k: Count = 5
    """k of the k-th-nearest-neighbour distance in the support weights."""
    support_scale: PositiveFloat = 1.0
    """Bandwidth of the support weights, in units of the median k-NN distance among the target
    rows themselves (so a weight of exp(−1/2) at a typical in-data distance × scale)."""
    discriminator_input: DiscriminatorInput = "triplet"
    """What ``D̂_T`` sees of a triplet: ``"triplet"`` ``(s, a, s')`` (the thesis),
    ``"delta"`` ``(s, a, s' − s)``, ``"dynamics"`` ``(a, s' − s)`` (no state position)."""
    discriminator_pretrain: TrainSettings = field(
        default_factory=lambda: TrainSettings(lr=0.00256, batch_size=237, epochs=23)
    )
    """Pre-training of ``D̂_T`` on target rows vs box/shuffled negatives (Table 4.2)."""
    discriminator_adversarial: TrainSettings = field(
        default_factory=lambda: TrainSettings(lr=0.00256, batch_size=176, epochs=18)
    )
    """Discriminator training per adversarial iteration, ``D_T`` vs ``M(D_S)`` (Table 4.2)."""
    mapping: TrainSettings = field(
        default_factory=lambda: TrainSettings(lr=0.005, batch_size=256, epochs=10)
    )
    """Adam training of the four maps per adversarial iteration."""
    adversarial_iterations: Iterations = 8
    """Alternations of map training and discriminator training (Algorithm 3's loop)."""
    network: NetworkConfig = field(default_factory=NetworkConfig)
    """Discriminator network (the thesis's branched MLP, one branch per input part)."""
    transition: TransitionModelConfig = field(default_factory=TransitionModelConfig)
    """``T̂_T`` trained on the target rows when none is given."""
    loss_reduction: Reduction = "sum"
    """Per-triplet combination of columns in (4.29) and (4.31), as in :class:`GAANConfig`."""
    torch_threads: Count = 1
    """Torch intra-op threads while fitting and mapping."""

    def __post_init__(self) -> None:
        for name in ("state_assignment", "mlp_hidden"):
            value = getattr(self, name)
            if isinstance(value, list):
                object.__setattr__(self, name, tuple(value))
        for name, cls in (
            ("gw", GWConfig),
            ("discriminator_pretrain", TrainSettings),
            ("discriminator_adversarial", TrainSettings),
            ("mapping", TrainSettings),
            ("network", NetworkConfig),
            ("transition", TransitionModelConfig),
        ):
            if not isinstance(getattr(self, name), cls):
                raise ParameterError(f"{name} must be a {cls.__name__}")
        check_fields(self)


@dataclass(frozen=True)
class MappingConfig:
    """Settings of every kind of :func:`fit_mapping`."""

    gaan: GAANConfig = field(default_factory=GAANConfig)
    """Algorithm 3 for kind ``"thesis"`` (Table 4.2 by default)."""
    structured: StructuredMappingConfig = field(default_factory=StructuredMappingConfig)
    """Kinds ``"affine-diag"``, ``"affine"``, ``"mlp"`` (the kind sets ``state_map``) and
    ``"gw"`` (uses ``gw``, ``state_map`` as the fitted class, ``action_map``)."""

    def __post_init__(self) -> None:
        if not isinstance(self.gaan, GAANConfig):
            raise ParameterError("gaan must be a GAANConfig")
        if not isinstance(self.structured, StructuredMappingConfig):
            raise ParameterError("structured must be a StructuredMappingConfig")
        check_fields(self)


# --------------------------------------------------------------------------------------------
# maps


def _init_linear(layer: nn.Linear, generator: torch.Generator) -> None:
    # torch.nn.Linear.reset_parameters, drawn from ``generator``.
    nn.init.kaiming_uniform_(layer.weight, a=math.sqrt(5), generator=generator)
    bound = 1.0 / math.sqrt(layer.in_features)
    nn.init.uniform_(layer.bias, -bound, bound, generator=generator)


class _DiagAffine(nn.Module):
    """``y_j = w_j x_{index_j} + b_j``; ``index_j = -1`` gives a constant component ``b_j``."""

    def __init__(self, in_dim: int, out_dim: int, index: tuple[int, ...]) -> None:
        super().__init__()
        if len(index) != out_dim or any(not -1 <= k < in_dim for k in index):
            raise ShapeError(
                f"a diagonal map from {in_dim} to {out_dim} components needs {out_dim} source "
                f"indices in [0, {in_dim - 1}] (or -1), got {list(index)}"
            )
        self.in_dim, self.out_dim = in_dim, out_dim
        self.index = tuple(int(k) for k in index)
        self.weight = nn.Parameter(torch.tensor([1.0 if k >= 0 else 0.0 for k in self.index]))
        self.bias = nn.Parameter(torch.zeros(out_dim))
        # constant index tensors (CPU), plain attributes rather than buffers
        self.gather = torch.tensor([max(k, 0) for k in self.index])
        self.mask = torch.tensor([float(k >= 0) for k in self.index])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        picked = x[:, self.gather] * self.mask
        return picked * self.weight + self.bias

    def set_least_squares(self, x: FloatArray, y: FloatArray) -> None:
        """Per-component least squares of ``y_j`` on ``x_{index_j}``."""
        w, b = np.zeros(self.out_dim), np.zeros(self.out_dim)
        for j, k in enumerate(self.index):
            if k < 0:
                b[j] = float(np.mean(y[:, j]))
                continue
            xc = x[:, k] - x[:, k].mean()
            var = float(xc @ xc)
            w[j] = float(xc @ (y[:, j] - y[:, j].mean())) / var if var > 0 else 0.0
            b[j] = float(y[:, j].mean() - w[j] * x[:, k].mean())
        with torch.no_grad():
            self.weight.copy_(torch.as_tensor(w, dtype=torch.float32))
            self.bias.copy_(torch.as_tensor(b, dtype=torch.float32))


class _Affine(nn.Module):
    """``y = x Wᵀ + b`` (full)."""

    def __init__(self, in_dim: int, out_dim: int, generator: torch.Generator) -> None:
        super().__init__()
        self.in_dim, self.out_dim = in_dim, out_dim
        self.linear = nn.Linear(in_dim, out_dim)
        _init_linear(self.linear, generator)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out: torch.Tensor = self.linear(x)
        return out

    def set_least_squares(self, x: FloatArray, y: FloatArray) -> None:
        """Ordinary least squares (minimum norm) of ``y`` on ``[x, 1]``."""
        X = np.hstack([x, np.ones((x.shape[0], 1))])
        coef, *_ = np.linalg.lstsq(X, y, rcond=None)
        with torch.no_grad():
            self.linear.weight.copy_(torch.as_tensor(coef[:-1].T, dtype=torch.float32))
            self.linear.bias.copy_(torch.as_tensor(coef[-1], dtype=torch.float32))


class _AffineMLP(nn.Module):
    """``y = affine(x) + mlp(x)``, a tanh MLP residual whose output layer starts at zero (the
    map starts affine)."""

    def __init__(
        self, in_dim: int, out_dim: int, hidden: tuple[int, ...], generator: torch.Generator
    ) -> None:
        super().__init__()
        self.in_dim, self.out_dim = in_dim, out_dim
        self.affine = _Affine(in_dim, out_dim, generator)
        layers: list[nn.Module] = []
        for w_in, w_out in itertools.pairwise([in_dim, *hidden]):
            lin = nn.Linear(w_in, w_out)
            _init_linear(lin, generator)
            layers += [lin, nn.Tanh()]
        out = nn.Linear(hidden[-1] if hidden else in_dim, out_dim)
        nn.init.zeros_(out.weight)
        nn.init.zeros_(out.bias)
        self.residual = nn.Sequential(*layers, out)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        out: torch.Tensor = self.affine(x) + self.residual(x)
        return out

    def set_least_squares(self, x: FloatArray, y: FloatArray) -> None:
        """Affine part by least squares (the residual is then fitted by Adam)."""
        self.affine.set_least_squares(x, y)


_Map = _DiagAffine | _Affine | _AffineMLP


def map_spec(m: nn.Module) -> dict[str, Any]:
    """The architecture of one map of :class:`InterTaskMaps` as plain JSON values (kind, dims,
    the diagonal map's index, the MLP residual's hidden widths): what :func:`map_from_spec`
    needs to rebuild it before its saved weights are loaded."""
    if isinstance(m, _DiagAffine):
        return {
            "kind": "affine-diag",
            "in_dim": m.in_dim,
            "out_dim": m.out_dim,
            "index": list(m.index),
        }
    if isinstance(m, _AffineMLP):
        hidden = [int(layer.out_features) for layer in m.residual if isinstance(layer, nn.Linear)]
        return {"kind": "mlp", "in_dim": m.in_dim, "out_dim": m.out_dim, "hidden": hidden[:-1]}
    if isinstance(m, _Affine):
        return {"kind": "affine", "in_dim": m.in_dim, "out_dim": m.out_dim}
    raise ParameterError(f"not a map of a structured mapping: {type(m).__name__}")


def map_from_spec(spec: Any) -> _Map:
    """The map :func:`map_spec` describes, with fresh weights (load the saved ones next).

    Raises:
        ParameterError: the spec is not one :func:`map_spec` writes (unknown kind, bad dims).
    """
    if not isinstance(spec, dict):
        raise ParameterError(f"a map spec must be a table, got {spec!r}")
    kind = spec.get("kind")
    try:
        d_in, d_out = int(spec["in_dim"]), int(spec["out_dim"])
    except (KeyError, TypeError, ValueError):
        raise ParameterError(f"a map spec needs integer in_dim and out_dim, got {spec!r}") from None
    if not (1 <= d_in <= 4096 and 1 <= d_out <= 4096):
        raise ParameterError(f"map dims must lie in [1, 4096], got {d_in} and {d_out}")
    generator = torch.Generator().manual_seed(0)
    if kind == "affine-diag":
        index = spec.get("index")
        if not isinstance(index, list) or not all(isinstance(k, int) for k in index):
            raise ParameterError(f"a diagonal map spec needs an integer index list, got {index!r}")
        return _DiagAffine(d_in, d_out, tuple(index))
    if kind == "affine":
        return _Affine(d_in, d_out, generator)
    if kind == "mlp":
        hidden = spec.get("hidden")
        if not isinstance(hidden, list) or not all(
            isinstance(w, int) and 1 <= w <= 4096 for w in hidden
        ):
            raise ParameterError(
                f"an MLP map spec needs hidden widths in [1, 4096], got {hidden!r}"
            )
        return _AffineMLP(d_in, d_out, tuple(hidden), generator)
    raise ParameterError(f"unknown map kind {kind!r} (affine-diag, affine or mlp)")


def _make_map(
    kind: MapClass,
    in_dim: int,
    out_dim: int,
    *,
    index: tuple[int, ...] | None,
    hidden: tuple[int, ...],
    generator: torch.Generator,
) -> _Map:
    if kind == "affine-diag":
        idx = index if index is not None else tuple(j % in_dim for j in range(out_dim))
        return _DiagAffine(in_dim, out_dim, idx)
    if kind == "affine":
        return _Affine(in_dim, out_dim, generator)
    return _AffineMLP(in_dim, out_dim, hidden, generator)


def _inverse_index(index: tuple[int, ...], in_dim: int) -> tuple[int, ...]:
    """For a diagonal map with target→source ``index``, the source→target index of its inverse
    (each source component read from the first target component assigned to it, else -1)."""
    inv = [-1] * in_dim
    for j, k in enumerate(index):
        if k >= 0 and inv[k] < 0:
            inv[k] = j
    return tuple(inv)


class InterTaskMaps(nn.Module):
    """``χ_S``, ``χ_A`` and their learned inverses; ``encode``/``decode`` act on stacked
    triplets ``[s, a, s']`` and apply the state map to ``s`` and ``s'`` alike."""

    def __init__(
        self,
        source: TripletDims,
        target: TripletDims,
        state: nn.Module,
        action: nn.Module,
        state_inverse: nn.Module,
        action_inverse: nn.Module,
    ) -> None:
        super().__init__()
        self.source, self.target = source, target
        self.state, self.action = state, action
        self.state_inverse, self.action_inverse = state_inverse, action_inverse

    def encode(self, z_source: torch.Tensor) -> torch.Tensor:
        """``M(z_S) = [χ_S(s), χ_A(a), χ_S(s')]``, (B, 2 d_sS + d_aS) → (B, 2 d_sT + d_aT)."""
        s, a, s2 = torch.split(z_source, list(self.source.parts), dim=1)
        return torch.cat([self.state(s), self.action(a), self.state(s2)], dim=1)

    def decode(self, z_target: torch.Tensor) -> torch.Tensor:
        """``M⁻¹(z_T) = [χ_S⁻¹(ŝ), χ_A⁻¹(â), χ_S⁻¹(ŝ')]``."""
        s, a, s2 = torch.split(z_target, list(self.target.parts), dim=1)
        inv = self.state_inverse
        return torch.cat([inv(s), self.action_inverse(a), inv(s2)], dim=1)


# --------------------------------------------------------------------------------------------
# losses


def knn_support_weights(
    points: torch.Tensor, reference: torch.Tensor, k: int, bandwidth: float
) -> torch.Tensor:
    """``w_i = exp(−d_k(x_i)² / (2 h²))``, ``d_k`` the distance from ``points[i]`` to its k-th
    nearest row of ``reference`` and ``h = bandwidth``: 1 inside the data, → 0 far from it.
    (B, d), (n, d) → (B,), no gradient. Weights the model-consistency term (4.31) by how much
    ``T̂_T``, fitted on ``reference``, can be trusted at each mapped point."""
    if points.shape[1] != reference.shape[1]:
        raise ShapeError(
            f"points have {points.shape[1]} columns, the reference {reference.shape[1]}"
        )
    if bandwidth <= 0 or not math.isfinite(bandwidth):
        raise ParameterError(f"bandwidth must be a finite number > 0, got {bandwidth!r}")
    kk = min(int(k), reference.shape[0])
    with torch.no_grad():
        d = torch.cdist(points, reference).topk(kk, dim=1, largest=False).values[:, -1]
        return torch.exp(-0.5 * (d / bandwidth) ** 2)


def _support_bandwidth(reference: torch.Tensor, k: int, scale: float) -> float:
    """``scale`` × the median distance from each reference row to its k-th nearest other row."""
    n = reference.shape[0]
    if n < 2:
        return float(scale)
    kk = min(int(k), n - 1)
    with torch.no_grad():
        d = torch.cdist(reference, reference).topk(kk + 1, dim=1, largest=False).values[:, -1]
    h = float(d.median()) * scale
    return h if h > 0 else float(scale)


def discriminator_features(
    z: torch.Tensor, dims: TripletDims, kind: DiscriminatorInput
) -> torch.Tensor:
    """What the discriminator sees of stacked target triplets: ``[s, a, s']`` (``"triplet"``),
    ``[s, a, s' − s]`` (``"delta"``) or ``[a, s' − s]`` (``"dynamics"``)."""
    s, a, s2 = torch.split(z, list(dims.parts), dim=1)
    if kind == "triplet":
        return z
    if kind == "delta":
        return torch.cat([s, a, s2 - s], dim=1)
    if kind == "dynamics":
        return torch.cat([a, s2 - s], dim=1)
    raise ParameterError(f"discriminator_input must be triplet, delta or dynamics, not {kind!r}")


def _feature_parts(dims: TripletDims, kind: DiscriminatorInput) -> tuple[int, ...]:
    return (dims.act_dim, dims.obs_dim) if kind == "dynamics" else dims.parts


@dataclass(frozen=True, eq=False)
class _Support:
    reference: torch.Tensor  # (n, d_s + d_a) target [s, a]
    k: int
    bandwidth: float


def _reduce(x: torch.Tensor, reduction: str) -> torch.Tensor:
    return x.sum(dim=1) if reduction == "sum" else x.mean(dim=1)


def structured_loss(
    maps: InterTaskMaps,
    transition_model: Callable[[torch.Tensor, torch.Tensor], torch.Tensor],
    discriminator: nn.Module | None,
    z_source: torch.Tensor,
    config: StructuredMappingConfig,
    *,
    support: _Support | None = None,
) -> AutoencoderLoss:
    """(4.34) with the inter-task structure on a batch of stacked source triplets.

    ``λ_R mean ‖z_S − M⁻¹(M(z_S))‖₁ + λ_T Σ_i w_i ‖T̂_T(ŝ_i, â_i) − ŝ'_i‖² / Σ_i w_i
    + λ_D mean −log D̂_T(φ(M(z_S)))`` with ``w ≡ 1`` unless ``support`` is given (then
    :func:`knn_support_weights`, detached) and ``φ`` = :func:`discriminator_features`. Returns the
    total and the three weighted terms (the same record as the thesis's
    :func:`~frugalrl.transfer.autoencoder_loss`).
    """
    dims = maps.target
    z_t = maps.encode(z_source)
    z_rec = maps.decode(z_t)
    s_hat, a_hat, s2_hat = torch.split(z_t, list(dims.parts), dim=1)
    j_r = _reduce((z_source - z_rec).abs(), config.loss_reduction).mean()
    per_row = _reduce((transition_model(s_hat, a_hat) - s2_hat) ** 2, config.loss_reduction)
    if support is not None:
        w = knn_support_weights(
            torch.cat([s_hat, a_hat], dim=1).detach(),
            support.reference,
            support.k,
            support.bandwidth,
        )
        j_t = (w * per_row).sum() / (w.sum() + 1e-12)
    else:
        j_t = per_row.mean()
    rec, mod = config.lambda_r * j_r, config.lambda_t * j_t
    if discriminator is not None and config.lambda_d > 0:
        feats = discriminator_features(z_t, dims, config.discriminator_input)
        adv = config.lambda_d * functional.softplus(-discriminator(feats).squeeze(1)).mean()
    else:
        adv = torch.zeros((), device=z_t.device)
    return AutoencoderLoss(rec + mod + adv, rec, mod, adv)


# --------------------------------------------------------------------------------------------
# discriminator training


def _negatives(real: torch.Tensor, last: int, generator: torch.Generator) -> torch.Tensor:
    """Half uniform in the bounding box of ``real``, half real rows whose last ``last`` columns
    come from another row (the two schemes of the thesis's default pre-training)."""
    n, d = real.shape
    lo, hi = real.min(dim=0).values, real.max(dim=0).values
    box = lo + (hi - lo) * torch.rand(n - n // 2, d, generator=generator)
    i = torch.randint(n, (n // 2,), generator=generator)
    j = torch.randint(n, (n // 2,), generator=generator)
    shuffled = torch.cat([real[i, : d - last], real[j, d - last :]], dim=1)
    return torch.cat([box, shuffled], dim=0)


def _train_discriminator(
    disc: nn.Module,
    real: torch.Tensor,
    make_fake: Callable[[], torch.Tensor],
    settings: TrainSettings,
    generator: torch.Generator,
    optimizer: torch.optim.Optimizer,
) -> FloatArray:
    """Class-balanced BCE (``−(4.32)``); fakes redrawn each epoch. Returns per-epoch loss."""
    batch: dict[str, torch.Tensor] = {}

    def draw() -> None:
        fake = make_fake()
        n_r, n_f = real.shape[0], fake.shape[0]
        batch["x"] = torch.cat([real, fake])
        batch["y"] = torch.cat([torch.ones(n_r), torch.zeros(n_f)])
        batch["w"] = torch.cat(
            [torch.full((n_r,), (n_r + n_f) / n_r), torch.full((n_f,), (n_r + n_f) / n_f)]
        )

    draw()
    first = [True]

    def on_epoch() -> None:
        if not first[0]:
            draw()
        first[0] = False

    def loss(idx: torch.Tensor) -> tuple[torch.Tensor]:
        logits = disc(batch["x"][idx]).squeeze(1)
        bce = functional.binary_cross_entropy_with_logits(logits, batch["y"][idx], reduction="none")
        return ((batch["w"][idx] * bce).mean(),)

    return run_epochs(
        optimizer,
        batch["x"].shape[0],
        settings.batch_size,
        settings.epochs,
        loss,
        generator,
        what="discriminator",
        on_epoch=on_epoch,
    )[:, 0]


def _constant(x: torch.Tensor) -> Callable[[], torch.Tensor]:
    def get() -> torch.Tensor:
        return x

    return get


def _accuracy(disc: nn.Module, real: torch.Tensor, fake: torch.Tensor) -> float:
    with torch.no_grad():
        r = float((disc(real).squeeze(1) > 0).float().mean())
        f = float((disc(fake).squeeze(1) <= 0).float().mean())
    return 0.5 * (r + f)


# --------------------------------------------------------------------------------------------
# results


def _frozen_array(x: Any) -> FloatArray:
    arr = np.array(x, dtype=np.float64)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class StructuredHistory:
    """Loss and accuracy records of one :func:`fit_structured` run; the adversarial game stays
    visible (accuracy before and after each discriminator step)."""

    transition_loss: FloatArray
    """(epochs,) (4.30) per epoch of ``T̂_T``; empty if the model was given."""
    pretrain_loss: FloatArray
    """(epochs,) discriminator pre-training loss ``−(4.32)``; empty without a discriminator."""
    mapping_total: FloatArray
    """(iterations, epochs) the structured (4.34) per epoch of map training."""
    mapping_reconstruction: FloatArray
    """(iterations, epochs) its ``λ_R`` (4.29) part."""
    mapping_model: FloatArray
    """(iterations, epochs) its ``λ_T`` (4.31) part (support-weighted if configured)."""
    mapping_adversarial: FloatArray
    """(iterations, epochs) its ``λ_D`` (4.33) part."""
    discriminator_loss: FloatArray
    """(iterations, epochs) ``−(4.32)`` per epoch of adversarial discriminator training."""
    discriminator_accuracy_before: FloatArray
    """(iterations,) balanced accuracy of ``D̂_T`` on ``D_T`` vs ``M(D_S)`` before its step."""
    discriminator_accuracy: FloatArray
    """(iterations,) the same after its step."""
    gw_cost: float | None = None
    """GW objective of the correspondence used to initialise or fit the maps (None: not used)."""
    orientation_score: float | None = None
    """Relative model-consistency residual of the chosen symmetry of the GW correspondence
    (``orient``; None: not used)."""
    state_assignment: tuple[int, ...] | None = None
    """Source component of each target state component for ``"affine-diag"`` maps."""
    seconds: dict[str, float] = field(default_factory=dict)
    """Wall-clock seconds per phase."""

    def __post_init__(self) -> None:
        for name in (
            "transition_loss",
            "pretrain_loss",
            "mapping_total",
            "mapping_reconstruction",
            "mapping_model",
            "mapping_adversarial",
            "discriminator_loss",
            "discriminator_accuracy_before",
            "discriminator_accuracy",
        ):
            object.__setattr__(self, name, _frozen_array(getattr(self, name)))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict."""
        return history_to_dict(self)


@runtime_checkable
class TripletMapping(Protocol):
    """Anything that turns source triplets into synthetic target triplets."""

    def to_target(self, source: Triplets) -> Triplets:
        """One synthetic target triplet per source triplet."""
        ...


class StructuredMapping:
    """A dynamics-consistent inter-task mapping on normalized triplets, with the interface of
    :class:`~frugalrl.transfer.Mapping` (``to_target``, ``to_source``, ``encode``, ``decode``)."""

    def __init__(self, maps: InterTaskMaps, *, torch_threads: int = 1) -> None:
        if not isinstance(maps, InterTaskMaps):
            raise ParameterError(f"maps must be InterTaskMaps, got {type(maps).__name__}")
        self.maps = maps.eval()
        self.torch_threads = int(torch_threads)

    @property
    def source_dims(self) -> TripletDims:
        """Dimensions of the source triplets."""
        return self.maps.source

    @property
    def target_dims(self) -> TripletDims:
        """Dimensions of the target triplets."""
        return self.maps.target

    def to_target(self, source: Triplets) -> Triplets:
        """``M(z_S)``: one synthetic target triplet per source triplet."""
        self._check("source", source, self.source_dims)
        d = self.target_dims
        return Triplets.from_stacked(self.encode(source.stacked()), d.obs_dim, d.act_dim)

    def to_source(self, target: Triplets) -> Triplets:
        """``M⁻¹(z_T)``: target triplets to source triplets."""
        self._check("target", target, self.target_dims)
        d = self.source_dims
        return Triplets.from_stacked(self.decode(target.stacked()), d.obs_dim, d.act_dim)

    def map_states(self, obs: FloatArray) -> FloatArray:
        """``χ_S`` on source states (n, d_sS) → (n, d_sT)."""
        return self._run(self.maps.state, "obs", obs, self.source_dims.obs_dim)

    def encode(self, z_source: FloatArray) -> FloatArray:
        """``M`` on stacked source rows."""
        return self._run(self.maps.encode, "z_source", z_source, self.source_dims.stacked_dim)

    def decode(self, z_target: FloatArray) -> FloatArray:
        """``M⁻¹`` on stacked target rows."""
        return self._run(self.maps.decode, "z_target", z_target, self.target_dims.stacked_dim)

    def _check(self, what: str, triplets: object, dims: TripletDims) -> None:
        if not isinstance(triplets, Triplets):
            raise ParameterError(f"{what} must be Triplets, got {type(triplets).__name__}")
        dims.check(triplets, f"{what} triplets")

    def _run(
        self, fn: Callable[[torch.Tensor], torch.Tensor], name: str, z: Any, cols: int
    ) -> FloatArray:
        z = as_float_array(name, z, ndim=2)
        if z.shape[1] != cols:
            raise ShapeError(f"{name} must have {cols} columns, got {z.shape[1]}")
        x = to_tensor(z)
        with torch_threads(self.torch_threads), torch.inference_mode():
            parts = [fn(x[i : i + _BATCH]) for i in range(0, max(z.shape[0], 1), _BATCH)]
        out = to_numpy(torch.cat(parts)) if parts else np.empty((0, cols))
        if not np.all(np.isfinite(out)):
            raise NonFiniteError(
                "the mapping produced NaN or infinite values: training diverged or the inputs "
                "are far outside the normalized range"
            )
        return out

    def __repr__(self) -> str:
        s, t = self.source_dims, self.target_dims
        return (
            f"StructuredMapping(state={type(self.maps.state).__name__}, source=(obs {s.obs_dim}, "
            f"act {s.act_dim}), target=(obs {t.obs_dim}, act {t.act_dim}))"
        )


# --------------------------------------------------------------------------------------------
# fitting


def _check_model(model: object, dims: TripletDims) -> TransitionModel:
    if not isinstance(model, TransitionModel):
        raise ParameterError(
            f"transition_model must be a TransitionModel, got {type(model).__name__}"
        )
    if model.dims != dims:
        raise ShapeError(
            f"the transition model is for obs_dim={model.obs_dim}, act_dim={model.act_dim}, but "
            f"the target triplets have obs_dim={dims.obs_dim}, act_dim={dims.act_dim}"
        )
    return model


def _assignment(x: FloatArray, y: FloatArray) -> tuple[int, ...]:
    """Source component for each target component by largest |correlation| (one-to-one where
    the dimensions allow, Hungarian algorithm; the rest take their best component)."""
    xs = (x - x.mean(0)) / np.maximum(x.std(0), 1e-12)
    ys = (y - y.mean(0)) / np.maximum(y.std(0), 1e-12)
    corr = np.abs(ys.T @ xs) / x.shape[0]  # (d_out, d_in)
    rows, cols = linear_sum_assignment(-corr)
    out = [int(np.argmax(corr[j])) for j in range(y.shape[1])]
    for r, c in zip(rows, cols, strict=True):
        out[int(r)] = int(c)
    return tuple(out)


def _fit_map_to_pairs(m: _Map, x: FloatArray, y: FloatArray, steps: int) -> None:
    """Least squares for the affine part; Adam (full batch) on the residual of MLP maps."""
    m.set_least_squares(x, y)
    if not isinstance(m, _AffineMLP) or steps == 0:
        return
    xt, yt = to_tensor(x), to_tensor(y)
    opt = adam(list(m.parameters()), 0.01)
    for _ in range(steps):
        opt.zero_grad(set_to_none=True)
        loss = ((m(xt) - yt) ** 2).mean()
        loss.backward()
        opt.step()


@dataclass(frozen=True)
class _Pairs:
    states: tuple[FloatArray, FloatArray]  # (source states, matched target states)
    actions: tuple[FloatArray, FloatArray]
    cost: float


def _gw_pairs(
    source: Triplets, target: Triplets, cfg: GWConfig, rng: np.random.Generator
) -> _Pairs:
    fs = gw_features(source.obs, source.acts, source.next_obs, cfg.features)
    ft = gw_features(target.obs, target.acts, target.next_obs, cfg.features)
    align = gw_coupling(fs, ft, cfg, rng=rng)
    rows, proj = barycentric_targets(align, target.stacked())
    d = TripletDims.of(target)
    s_hat, a_hat, s2_hat = np.split(proj, [d.obs_dim, d.obs_dim + d.act_dim], axis=1)
    states = (
        np.vstack([source.obs[rows], source.next_obs[rows]]),
        np.vstack([s_hat, s2_hat]),
    )
    xa = source.acts[rows]
    if xa.shape[1] == a_hat.shape[1]:
        a_hat = _moment_matched(xa, a_hat, source.acts, target.acts)
    return _Pairs(states, (xa, a_hat), align.cost)


def _moment_matched(
    xa: FloatArray, a_hat: FloatArray, source_acts: FloatArray, target_acts: FloatArray
) -> FloatArray:
    """Action targets with the sign of the GW correspondence (per component) but the scale and
    offset of the two action marginals: barycentric averages of weakly coupled actions shrink
    towards the mean, so least squares on them would shrink the action map."""
    mu_s, sd_s = source_acts.mean(0), np.maximum(source_acts.std(0), 1e-12)
    mu_t, sd_t = target_acts.mean(0), target_acts.std(0)
    xc, yc = xa - xa.mean(0), a_hat - a_hat.mean(0)
    sign = np.where(np.sum(xc * yc, axis=0) < 0, -1.0, 1.0)
    out: FloatArray = (xa - mu_s) / sd_s * sd_t * sign + mu_t
    return out


def _build_maps(
    cfg: StructuredMappingConfig,
    src: TripletDims,
    tgt: TripletDims,
    pairs: _Pairs | None,
    generator: torch.Generator,
) -> tuple[InterTaskMaps, tuple[int, ...] | None]:
    index = cfg.state_assignment
    if index is not None and len(index) != tgt.obs_dim:
        raise ShapeError(
            f"state_assignment has {len(index)} entries; the target state has {tgt.obs_dim}"
        )
    if index is not None and any(k >= src.obs_dim for k in index):
        raise ShapeError(f"state_assignment entries must be < the source obs_dim {src.obs_dim}")
    if cfg.state_map == "affine-diag" and index is None and pairs is not None:
        index = _assignment(*pairs.states)
    a_index: tuple[int, ...] | None = None
    if cfg.action_map == "affine-diag":
        a_index = _assignment(*pairs.actions) if pairs is not None else None
    h = cfg.mlp_hidden

    def make(kind: MapClass, d_in: int, d_out: int, idx: tuple[int, ...] | None) -> _Map:
        return _make_map(kind, d_in, d_out, index=idx, hidden=h, generator=generator)

    s_idx = index if index is not None else tuple(j % src.obs_dim for j in range(tgt.obs_dim))
    a_idx = a_index if a_index is not None else tuple(j % src.act_dim for j in range(tgt.act_dim))
    state = make(cfg.state_map, src.obs_dim, tgt.obs_dim, s_idx)
    action = make(cfg.action_map, src.act_dim, tgt.act_dim, a_idx)
    state_inv = make(cfg.state_map, tgt.obs_dim, src.obs_dim, _inverse_index(s_idx, src.obs_dim))
    action_inv = make(cfg.action_map, tgt.act_dim, src.act_dim, _inverse_index(a_idx, src.act_dim))
    if pairs is not None:
        (xs, ys), (xa, ya) = pairs.states, pairs.actions
        steps = cfg.gw_fit_steps
        _fit_map_to_pairs(state, xs, ys, steps)
        _fit_map_to_pairs(state_inv, ys, xs, steps)
        _fit_map_to_pairs(action, xa, ya, steps)
        _fit_map_to_pairs(action_inv, ya, xa, steps)
    maps = InterTaskMaps(src, tgt, state, action, state_inv, action_inv)
    return maps, (index if cfg.state_map == "affine-diag" else None)


def _signed_permutations(d: int) -> list[FloatArray]:
    """All d × d signed permutation matrices (the symmetries of a box), or only the identity
    when d > 4 (4! · 2⁴ = 384 candidates at most)."""
    if d > 4:
        return [np.eye(d)]
    out = []
    for perm in itertools.permutations(range(d)):
        for signs in itertools.product((1.0, -1.0), repeat=d):
            q = np.zeros((d, d))
            q[np.arange(d), perm] = signs
            out.append(q)
    return out


def _orient_pairs(
    pairs: _Pairs,
    source: Triplets,
    model: TransitionModel,
    support: _Support | None,
    state_class: MapClass,
) -> tuple[_Pairs, float]:
    """Choose the symmetry of the GW correspondence that keeps the dynamics.

    GW recovers a correspondence only up to the isometries of the data, and box-like data (random
    exploration, uniform boxes) have many: reflections and axis swaps. For every signed
    permutation ``Q`` of the target state axes (about the matched states' mean) and every sign
    flip of the action axes, the matched targets are transformed, an affine (or diagonal) map is
    fitted to them by least squares, and scored by the relative model-consistency residual
    ``Σ w ‖T̂_T(χ(s), χ_A(a)) − χ(s')‖² / Σ w ‖χ(s') − χ(s)‖²`` (4.31) on up to 2000 source rows,
    ``w`` the support weights when configured (1 otherwise). Returns the best transformed pairs
    and their score.
    """
    (xs, ys), (xa, ya) = pairs.states, pairs.actions
    mu_s, mu_a = ys.mean(0), ya.mean(0)
    rows = slice(0, min(len(source), 2000))
    s, a, s2 = (to_tensor(x[rows]) for x in (source.obs, source.acts, source.next_obs))
    gen = make_generator(0)
    best: tuple[float, _Pairs] | None = None
    for q in _signed_permutations(ys.shape[1]):
        ys_q = (ys - mu_s) @ q.T + mu_s
        if state_class == "affine-diag":
            st: _Map = _DiagAffine(xs.shape[1], ys.shape[1], _assignment(xs, ys_q))
        else:
            st = _Affine(xs.shape[1], ys.shape[1], gen)
        st.set_least_squares(xs, ys_q)
        with torch.no_grad():
            ms, ms2 = st(s), st(s2)
        for signs in itertools.product((1.0, -1.0), repeat=ya.shape[1]):
            ya_q = (ya - mu_a) * np.asarray(signs) + mu_a
            act = _Affine(xa.shape[1], ya.shape[1], gen)
            act.set_least_squares(xa, ya_q)
            with torch.no_grad():
                ma = act(a)
                resid = ((model(ms, ma) - ms2) ** 2).sum(1)
                change = ((ms2 - ms) ** 2).sum(1)
                if support is not None:
                    w = knn_support_weights(
                        torch.cat([ms, ma], 1), support.reference, support.k, support.bandwidth
                    )
                    value = float((w * resid).sum() / ((w * change).sum() + 1e-12))
                else:
                    value = float(resid.sum() / (change.sum() + 1e-12))
            if math.isfinite(value) and (best is None or value < best[0]):
                best = (value, _Pairs((xs, ys_q), (xa, ya_q), pairs.cost))
    assert best is not None
    return best[1], best[0]


@dataclass(frozen=True, eq=False)
class StructuredResult:
    """Output of :func:`fit_structured`."""

    mapping: StructuredMapping
    """The learned mapping (``to_target`` as :class:`~frugalrl.transfer.Mapping`)."""
    transition_model: TransitionModel
    """``T̂_T`` used in the model-consistency term."""
    history: StructuredHistory
    """Loss and accuracy records."""
    seed: int
    """The seed the run was started with."""


class _Laps:
    """Wall-clock seconds per phase of :func:`fit_structured` (the keys of
    :attr:`StructuredHistory.seconds`), accumulated by :meth:`lap`."""

    def __init__(self) -> None:
        """All phases at zero; the clock starts now."""
        self.seconds = {
            "transition": 0.0,
            "gw": 0.0,
            "pretrain": 0.0,
            "mapping": 0.0,
            "discriminator": 0.0,
        }
        self.clock = time.perf_counter()

    def lap(self, phase: str) -> None:
        """Charge the time since the previous lap (or the start) to ``phase``."""
        now = time.perf_counter()
        self.seconds[phase] += now - self.clock
        self.clock = now


def _structured_model(
    target: Triplets,
    cfg: StructuredMappingConfig,
    transition_model: TransitionModel | None,
    seed: int,
) -> tuple[TransitionModel, FloatArray]:
    """``T̂_T`` and its per-epoch loss: trained on ``target`` when ``transition_model`` is None,
    else the given model, checked against the target's dims, in eval mode (empty history)."""
    if transition_model is None:
        t_cfg = replace(cfg.transition, torch_threads=cfg.torch_threads)
        return fit_transition_model(target, t_cfg, seed=seed)
    return _check_model(transition_model, TripletDims.of(target)).eval(), np.empty(0)


def _make_support(cfg: StructuredMappingConfig, target: Triplets) -> _Support | None:
    """The target ``(s, a)`` reference of the support weights (``support_weighting="knn"``)."""
    if cfg.support_weighting != "knn":
        return None
    ref = to_tensor(np.hstack([target.obs, target.acts]))
    return _Support(ref, cfg.support_k, _support_bandwidth(ref, cfg.support_k, cfg.support_scale))


def _initial_pairs(
    cfg: StructuredMappingConfig,
    source: Triplets,
    target: Triplets,
    model: TransitionModel,
    support: _Support | None,
    seed: int,
) -> tuple[_Pairs | None, float | None]:
    """The GW correspondence of ``init="gw"`` (oriented when ``cfg.orient``) and the
    orientation score; (None, None) for a random initialisation."""
    pairs, orient_score = None, None
    if cfg.init == "gw":
        pairs = _gw_pairs(source, target, cfg.gw, np.random.default_rng(seed))
        if cfg.orient:
            pairs, orient_score = _orient_pairs(pairs, source, model, support, cfg.state_map)
    return pairs, orient_score


def _pretrained_discriminator(
    cfg: StructuredMappingConfig,
    real: torch.Tensor,
    tgt_dims: TripletDims,
    seed: int,
    g_d: torch.Generator,
) -> tuple[nn.Module | None, FloatArray]:
    """``D̂_T`` on ``φ`` features pre-trained on ``real`` against :func:`_negatives`, and its
    per-epoch loss; (None, empty) when ``lambda_d`` is 0."""
    if not cfg.lambda_d > 0:
        return None, np.empty(0)
    parts = _feature_parts(tgt_dims, cfg.discriminator_input)
    disc = BranchedMLP(parts, 1, cfg.network, generator=make_generator(seed))
    g_neg = make_generator(seed ^ 1)
    pre_opt = adam(list(disc.parameters()), cfg.discriminator_pretrain.lr)
    pre_hist = _train_discriminator(
        disc,
        real,
        lambda: _negatives(real, tgt_dims.obs_dim, g_neg),
        cfg.discriminator_pretrain,
        g_d,
        pre_opt,
    )
    return disc, pre_hist


@dataclass(frozen=True, eq=False)
class _AdversarialRecords:
    """Per-iteration records of the alternating map / discriminator training."""

    mapping: FloatArray
    """(iterations, epochs, 4) total and three terms of the structured (4.34) per epoch."""
    discriminator_loss: FloatArray
    """(iterations, epochs) ``−(4.32)`` per epoch (no epochs without a discriminator)."""
    accuracy_before: FloatArray
    """(iterations,) balanced accuracy before each discriminator step (NaN without one)."""
    accuracy_after: FloatArray
    """(iterations,) the same after the step."""


def _alternate(
    cfg: StructuredMappingConfig,
    maps: InterTaskMaps,
    model: TransitionModel,
    disc: nn.Module | None,
    z_s: torch.Tensor,
    real: torch.Tensor,
    support: _Support | None,
    g_map: torch.Generator,
    g_d: torch.Generator,
    lap: Callable[[str], None],
) -> _AdversarialRecords:
    """Algorithm 3's loop on the structured maps: per iteration, the map epochs with ``T̂_T``
    and ``D̂_T`` frozen, then (with a discriminator) its epochs on ``real`` vs ``φ(M(z_S))``."""
    map_opt = adam(list(maps.parameters()), cfg.mapping.lr)
    d_opt = adam(list(disc.parameters()), cfg.discriminator_adversarial.lr) if disc else None
    n_it = cfg.adversarial_iterations
    m_hist = np.zeros((n_it, cfg.mapping.epochs, 4))
    d_hist = np.zeros((n_it, cfg.discriminator_adversarial.epochs if disc else 0))
    acc_b, acc_a = np.full(n_it, np.nan), np.full(n_it, np.nan)
    model_fn: Callable[[torch.Tensor, torch.Tensor], torch.Tensor] = model
    tgt_dims, kind = maps.target, cfg.discriminator_input

    def loss(idx: torch.Tensor) -> AutoencoderLoss:
        return structured_loss(maps, model_fn, disc, z_s[idx], cfg, support=support)

    frozen_modules = [model] + ([disc] if disc is not None else [])
    for it in range(n_it):
        maps.train()
        with frozen(*frozen_modules):
            m_hist[it] = run_epochs(
                map_opt,
                z_s.shape[0],
                cfg.mapping.batch_size,
                cfg.mapping.epochs,
                loss,
                g_map,
                what="inter-task mapping",
                n_terms=4,
            )
        lap("mapping")
        if disc is not None and d_opt is not None:
            with torch.no_grad():
                fake = discriminator_features(maps.encode(z_s), tgt_dims, kind)
            acc_b[it] = _accuracy(disc, real, fake)
            d_hist[it] = _train_discriminator(
                disc, real, _constant(fake), cfg.discriminator_adversarial, g_d, d_opt
            )
            acc_a[it] = _accuracy(disc, real, fake)
        lap("discriminator")
    return _AdversarialRecords(m_hist, d_hist, acc_b, acc_a)


def fit_structured(
    source: Triplets,
    target: Triplets,
    config: StructuredMappingConfig | None = None,
    *,
    seed: int,
    transition_model: TransitionModel | None = None,
) -> StructuredResult:
    """Learn ``χ_S``, ``χ_A`` (and inverses) from normalized source to normalized target
    triplets on the structured (4.34), alternating with the discriminator (Algorithm 3's loop).

    ``transition_model``: a pre-trained ``T̂_T`` (e.g. the ``T_L`` of an experiment); trained on
    ``target`` otherwise. Same seed, same data → the same maps on the same machine.
    """
    cfg = config if config is not None else StructuredMappingConfig()
    if not isinstance(cfg, StructuredMappingConfig):
        raise ParameterError(f"config must be a StructuredMappingConfig, got {type(cfg).__name__}")
    source = _check_triplets("source", source)
    target = _check_triplets("target", target)
    seed = check_seed(seed)
    src_dims, tgt_dims = TripletDims.of(source), TripletDims.of(target)
    s_model, s_gw, s_init, s_disc, s_map, s_adv = child_seeds(seed, 6)
    laps = _Laps()

    with torch_threads(cfg.torch_threads):
        model, t_hist = _structured_model(target, cfg, transition_model, s_model)
        laps.lap("transition")
        support = _make_support(cfg, target)
        pairs, orient_score = _initial_pairs(cfg, source, target, model, support, s_gw)
        laps.lap("gw")
        maps, assignment = _build_maps(cfg, src_dims, tgt_dims, pairs, make_generator(s_init))
        z_s, z_t = to_tensor(source.stacked()), to_tensor(target.stacked())
        real = discriminator_features(z_t, tgt_dims, cfg.discriminator_input)
        g_d = make_generator(s_adv)
        disc, pre_hist = _pretrained_discriminator(cfg, real, tgt_dims, s_disc, g_d)
        laps.lap("pretrain")
        records = _alternate(
            cfg, maps, model, disc, z_s, real, support, make_generator(s_map), g_d, laps.lap
        )

    m_hist = records.mapping
    history = StructuredHistory(
        transition_loss=t_hist,
        pretrain_loss=pre_hist,
        mapping_total=m_hist[..., 0],
        mapping_reconstruction=m_hist[..., 1],
        mapping_model=m_hist[..., 2],
        mapping_adversarial=m_hist[..., 3],
        discriminator_loss=records.discriminator_loss,
        discriminator_accuracy_before=records.accuracy_before,
        discriminator_accuracy=records.accuracy_after,
        gw_cost=pairs.cost if pairs is not None else None,
        orientation_score=orient_score,
        state_assignment=assignment,
        seconds=laps.seconds,
    )
    return StructuredResult(
        StructuredMapping(maps, torch_threads=cfg.torch_threads), model, history, seed
    )


# --------------------------------------------------------------------------------------------
# the selector


@dataclass(frozen=True, eq=False)
class FittedMapping:
    """Output of :func:`fit_mapping`: the mapping and what its fit recorded."""

    kind: str
    """Which kind was fitted."""
    mapping: TripletMapping
    """:class:`~frugalrl.transfer.Mapping` (``"thesis"``) or :class:`StructuredMapping`."""
    history: Any
    """:class:`~frugalrl.transfer.GAANHistory` or :class:`StructuredHistory`."""
    transition_model: TransitionModel
    """``T̂_T`` used by the fit (``"gw"`` fits none: the one given, or trained on ``D_T``)."""
    seed: int
    """Integer seed drawn from the ``rng`` for the fit."""

    def to_target(self, source: Triplets) -> Triplets:
        """``M(z_S)`` of the fitted mapping."""
        return self.mapping.to_target(source)

    @property
    def seconds(self) -> float:
        """Total wall-clock seconds of the fit."""
        secs = getattr(self.history, "seconds", {}) or {}
        return float(sum(secs.values()))


def fit_mapping(
    kind: MappingKind,
    source: Triplets,
    target: Triplets,
    config: MappingConfig | None = None,
    rng: np.random.Generator | None = None,
    *,
    transition_model: TransitionModel | None = None,
) -> FittedMapping:
    """Fit an inter-task mapping of one kind from normalized source to normalized target
    triplets.

    ``"thesis"``: Algorithm 3 (:func:`~frugalrl.transfer.fit_gaan`, unchanged, with
    ``config.gaan``); ``"affine-diag"``, ``"affine"``, ``"mlp"``: :func:`fit_structured` with
    that state-map class; ``"gw"``: the Gromov–Wasserstein correspondence alone, maps of class
    ``config.structured.state_map`` fitted to it, no adversarial training. ``rng`` (required)
    draws the integer seed of the fit.
    """
    cfg = config if config is not None else MappingConfig()
    if not isinstance(cfg, MappingConfig):
        raise ParameterError(f"config must be a MappingConfig, got {type(cfg).__name__}")
    if kind not in get_args(MappingKind):
        raise ParameterError(
            f"unknown mapping kind {kind!r}; choose one of {list(get_args(MappingKind))}"
        )
    if not isinstance(rng, np.random.Generator):
        raise ParameterError("rng must be a numpy Generator, e.g. np.random.default_rng(0)")
    seed = int(rng.integers(0, 2**31 - 1))
    source = _check_triplets("source", source)
    target = _check_triplets("target", target)
    if kind == "thesis":
        res = fit_gaan(source, target, cfg.gaan, seed=seed, transition_model=transition_model)
        return FittedMapping(kind, res.mapping, res.history, res.transition_model, seed)
    if kind == "gw":
        scfg = replace(cfg.structured, init="gw", adversarial_iterations=0, lambda_d=0.0)
    else:
        scfg = replace(cfg.structured, state_map=kind)
    sres = fit_structured(source, target, scfg, seed=seed, transition_model=transition_model)
    return FittedMapping(kind, sres.mapping, sres.history, sres.transition_model, seed)
