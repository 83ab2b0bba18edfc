"""Training of learned transition models (thesis §4.3, (4.30); SPEC §6).

:func:`fit_transition_model` trains a :class:`~frugalrl.models.TransitionModel` ``T̂_T`` on
normalized triplets with Adam by the loss (4.30) (:func:`transition_loss`); :func:`pool` joins the
target triplets with synthetic ones (of a mapping, :mod:`frugalrl.transfer`) for training a model
on the pool. Seeds fix everything: the network's initial weights and the minibatch order.
"""

from __future__ import annotations

import torch

from frugalrl._validation import FloatArray
from frugalrl.data.types import Triplets
from frugalrl.errors import EmptyDataError, ParameterError
from frugalrl.models._torch import (
    adam,
    check_seed,
    child_seeds,
    make_generator,
    run_epochs,
    to_tensor,
    torch_threads,
)
from frugalrl.models.config import Reduction, TransitionModelConfig
from frugalrl.models.networks import TransitionModel, TripletDims

__all__ = [
    "fit_transition_model",
    "pool",
    "transition_loss",
]


# --------------------------------------------------------------------------------------------
# losses


def _reduce(x: torch.Tensor, reduction: Reduction) -> torch.Tensor:
    """Per-row combination of columns (sum = the printed norm, mean = per column), then the
    mean over rows."""
    per_row = x.sum(dim=1) if reduction == "sum" else x.mean(dim=1)
    return per_row.mean()


def transition_loss(
    model: TransitionModel, obs: torch.Tensor, acts: torch.Tensor, next_obs: torch.Tensor
) -> torch.Tensor:
    """(4.30): ``mean_i ‖T̂_T(s_i, a_i) − s'_i‖²₂``."""
    return _reduce((model(obs, acts) - next_obs) ** 2, "sum")


# --------------------------------------------------------------------------------------------
# training


def _check_triplets(name: str, triplets: object) -> Triplets:
    if not isinstance(triplets, Triplets):
        raise ParameterError(
            f"{name} must be frugalrl.data.Triplets, got {type(triplets).__name__}"
        )
    if len(triplets) == 0:
        raise EmptyDataError(f"the {name} triplet dataset is empty; at least one row is needed")
    return triplets


def _check_config(config: object, cls: type) -> None:
    if not isinstance(config, cls):
        raise ParameterError(f"config must be a {cls.__name__}, got {type(config).__name__}")


def fit_transition_model(
    triplets: Triplets,
    config: TransitionModelConfig | None = None,
    *,
    seed: int,
    init: TransitionModel | None = None,
) -> tuple[TransitionModel, FloatArray]:
    """Train ``T̂_T`` on normalized triplets by (4.30) (Algorithm 3, line 6).

    ``init`` (fine-tuning): start from a copy of this network (its dims, shape and
    ``predict_delta`` must match the data and ``config``) instead of a fresh initialization; the
    given model is not changed. Returns the model (in eval mode) and its per-epoch mean loss
    ``(epochs,)``.
    """
    cfg = config if config is not None else TransitionModelConfig()
    _check_config(cfg, TransitionModelConfig)
    triplets = _check_triplets("triplets", triplets)
    init_seed, shuffle_seed = child_seeds(check_seed(seed), 2)
    dev = cfg.device
    with torch_threads(cfg.torch_threads):
        if init is not None:
            model = _copy_for_finetuning(init, triplets, cfg).to(dev)
        else:
            model = TransitionModel(
                triplets.obs_dim,
                triplets.act_dim,
                network=cfg.network,
                predict_delta=cfg.predict_delta,
                generator=make_generator(init_seed),
            ).to(dev)
        obs, acts = to_tensor(triplets.obs, dev), to_tensor(triplets.acts, dev)
        next_obs = to_tensor(triplets.next_obs, dev)
        optimizer = adam(list(model.parameters()), cfg.train.lr)

        def loss(idx: torch.Tensor) -> tuple[torch.Tensor]:
            return (transition_loss(model, obs[idx], acts[idx], next_obs[idx]),)

        history = run_epochs(
            optimizer,
            len(triplets),
            cfg.train.batch_size,
            cfg.train.epochs,
            loss,
            make_generator(shuffle_seed, dev),
            what="transition model",
            device=dev,
        )[:, 0]
    return model.eval(), history


def _copy_for_finetuning(
    init: object, triplets: Triplets, cfg: TransitionModelConfig
) -> TransitionModel:
    """A trainable copy of ``init`` after checking it fits the data and the config."""
    import copy

    if not isinstance(init, TransitionModel):
        raise ParameterError(f"init must be a TransitionModel, got {type(init).__name__}")
    if init.dims != TripletDims.of(triplets):
        raise ParameterError(
            f"init is a network for obs_dim={init.dims.obs_dim}, act_dim={init.dims.act_dim}; "
            f"the data have {triplets.obs_dim} and {triplets.act_dim}"
        )
    if init.predict_delta != cfg.predict_delta:
        raise ParameterError(
            f"init has predict_delta={init.predict_delta} but the config "
            f"predict_delta={cfg.predict_delta}"
        )
    model = copy.deepcopy(init)
    for p in model.parameters():
        p.requires_grad_(True)
    return model.train()


def pool(target: Triplets, *synthetic: Triplets) -> Triplets:
    """Target triplets followed by synthetic ones (e.g. ``M(D_S)`` of each source), for training
    the target transition model ``T_L^S`` of §4.3.2."""
    parts = [_check_triplets("target", target)]
    dims = TripletDims.of(target)
    for i, syn in enumerate(synthetic):
        if not isinstance(syn, Triplets):
            raise ParameterError(f"synthetic set {i} is a {type(syn).__name__}, not Triplets")
        dims.check(syn, f"synthetic set {i}")
        parts.append(syn)
    return Triplets.concatenate(parts)
