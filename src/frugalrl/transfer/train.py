"""Training of GAAN instance transfer: Algorithm 3 of the thesis (§4.3.1, eqs. 4.29-4.34).

Given many normalized source triplets ``D_S`` and few normalized target triplets ``D_T``:

1. :func:`fit_transition_model` — ``T̂_T`` on ``D_T`` by (4.30), ``E‖T̂_T(s, a) − s'‖²₂``;
2. :func:`pretrain_discriminator` — ``D̂_T`` on ``D_T`` by (4.32), against negatives built from
   ``D_T`` alone (see :attr:`GAANConfig.pretrain_negatives`);
3. for each adversarial iteration: train the autoencoder on (4.34) with ``T̂_T`` and ``D̂_T``
   frozen (:func:`autoencoder_loss`); map ``D̂_T ← M(D_S)``; train ``D̂_T`` on ``D_T`` vs ``D̂_T``
   by (4.32).

:func:`fit_gaan` runs it all and returns a :class:`GAANResult` whose ``mapping`` is the product;
:func:`fit_multi_source` learns one mapping per source against a shared ``T̂_T``; :func:`pool`
joins target and synthetic triplets for the downstream transition model.

Conventions. Every loss is a mean over the rows of a minibatch. The discriminator loss is
``−(4.32)`` = mean BCE on real rows + mean BCE on fake rows, each class weighted by the inverse of
its size, so the 200 real rows are not swamped by 5000 mapped ones (the two expectations of
(4.32) are separate). Adam optimizers persist across iterations (one for the autoencoder, one for
adversarial discriminator training). Minibatches come from ``torch.randperm`` with generators
seeded from ``seed``: the same seed gives the same networks, bit for bit, on the same machine and
thread count.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np
import torch
from torch.nn import functional
from tqdm.auto import tqdm

from frugalrl._validation import FloatArray
from frugalrl.data.types import Triplets
from frugalrl.errors import EmptyDataError, ParameterError, ShapeError
from frugalrl.transfer._torch import (
    adam,
    check_seed,
    child_seeds,
    frozen,
    make_generator,
    run_epochs,
    to_tensor,
    torch_threads,
)
from frugalrl.transfer.config import GAANConfig, Reduction, TrainSettings, TransitionModelConfig
from frugalrl.transfer.mapping import Mapping
from frugalrl.transfer.models import Discriminator, TransitionModel, TripletAutoencoder, TripletDims

__all__ = [
    "AutoencoderLoss",
    "GAANHistory",
    "GAANResult",
    "autoencoder_loss",
    "discriminator_accuracy",
    "discriminator_loss",
    "fit_gaan",
    "fit_multi_source",
    "fit_transition_model",
    "make_negatives",
    "pool",
    "pretrain_discriminator",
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


class AutoencoderLoss(NamedTuple):
    """The objective (4.34) on one batch and its three weighted terms (scalar tensors)."""

    total: torch.Tensor
    """``λ_R J_R + λ_T J_T + λ_D J_D``, the quantity minimized."""
    reconstruction: torch.Tensor
    """``λ_R · mean ‖z_S − M⁻¹(M(z_S))‖₁`` (4.29)."""
    model: torch.Tensor
    """``λ_T · mean ‖T̂_T(ŝ_T, â_T) − ŝ'_T‖²₂`` with ``[ŝ_T, â_T, ŝ'_T] = M(z_S)`` (4.31)."""
    adversarial: torch.Tensor
    """``λ_D · mean −log D̂_T(M(z_S))`` (4.33)."""


def autoencoder_loss(
    autoencoder: TripletAutoencoder,
    transition_model: TransitionModel,
    discriminator: Discriminator,
    z_source: torch.Tensor,
    config: GAANConfig | None = None,
) -> AutoencoderLoss:
    """(4.34) on a batch of stacked source triplets ``z_source`` (B, 2 d_s + d_a).

    Gradients reach the encoder through all three terms and the decoder through (4.29) only.
    To train with ``T̂_T`` and ``D̂_T`` held fixed, optimize only the autoencoder's parameters
    (:func:`fit_gaan` also turns their ``requires_grad`` off, to save the work).
    """
    cfg = config if config is not None else GAANConfig()
    target = autoencoder.target
    if transition_model.dims != target:
        raise ShapeError(
            f"transition model dims {transition_model.dims} differ from the "
            f"autoencoder's target dims {target}"
        )
    if discriminator.dims != target:
        raise ShapeError(
            f"discriminator dims {discriminator.dims} differ from the "
            f"autoencoder's target dims {target}"
        )
    z_target, z_rec = autoencoder(z_source)
    s_hat, a_hat, s_next_hat = torch.split(z_target, list(target.parts), dim=1)
    j_r = _reduce((z_source - z_rec).abs(), cfg.loss_reduction)
    j_t = _reduce((transition_model(s_hat, a_hat) - s_next_hat) ** 2, cfg.loss_reduction)
    j_d = functional.softplus(-discriminator(z_target)).mean()  # −log σ(logit), stably
    rec, mod, adv = cfg.lambda_r * j_r, cfg.lambda_t * j_t, cfg.lambda_d * j_d
    return AutoencoderLoss(rec + mod + adv, rec, mod, adv)


def discriminator_loss(
    discriminator: Discriminator, real: torch.Tensor, fake: torch.Tensor
) -> torch.Tensor:
    """``−(4.32)``: ``−mean log D̂_T(z_T) − mean log(1 − D̂_T(ẑ_T))`` over real and fake rows."""
    ones = torch.ones(real.shape[0], device=real.device)
    zeros = torch.zeros(fake.shape[0], device=fake.device)
    return functional.binary_cross_entropy_with_logits(
        discriminator(real), ones
    ) + functional.binary_cross_entropy_with_logits(discriminator(fake), zeros)


def discriminator_accuracy(
    discriminator: Discriminator, real: torch.Tensor, fake: torch.Tensor
) -> tuple[float, float, float]:
    """(balanced accuracy, accuracy on real rows, accuracy on fake rows) at threshold 1/2."""
    with torch.no_grad():
        real_acc = float((discriminator(real) > 0).float().mean())
        fake_acc = float((discriminator(fake) <= 0).float().mean())
    return 0.5 * (real_acc + fake_acc), real_acc, fake_acc


# --------------------------------------------------------------------------------------------
# negatives for discriminator pre-training


def make_negatives(
    z_target: torch.Tensor,
    dims: TripletDims,
    scheme: str,
    generator: torch.Generator,
    n: int | None = None,
) -> torch.Tensor:
    """``n`` (default: as many as real rows) fake stacked triplets built from real target rows.

    ``"box"``: uniform in the per-column bounding box of ``z_target``; ``"shuffled"``: the
    ``(s, a)`` of one random real row with the ``s'`` of another; ``"box_and_shuffled"``: half
    each. (The ``"encoder"`` scheme needs the source data and is built by :func:`fit_gaan`.)
    """
    rows = z_target.shape[0]
    k = rows if n is None else n
    device = z_target.device

    def box(m: int) -> torch.Tensor:
        lo, hi = z_target.min(dim=0).values, z_target.max(dim=0).values
        u = torch.rand(m, z_target.shape[1], generator=generator, device=device)
        return lo + (hi - lo) * u

    def shuffled(m: int) -> torch.Tensor:
        cut = dims.obs_dim + dims.act_dim
        i = torch.randint(rows, (m,), generator=generator, device=device)
        j = torch.randint(rows, (m,), generator=generator, device=device)
        return torch.cat([z_target[i, :cut], z_target[j, cut:]], dim=1)

    if scheme == "box":
        return box(k)
    if scheme == "shuffled":
        return shuffled(k)
    if scheme == "box_and_shuffled":
        return torch.cat([box(k - k // 2), shuffled(k // 2)], dim=0)
    raise ParameterError(
        f"make_negatives builds 'box', 'shuffled' or 'box_and_shuffled' negatives, not {scheme!r}"
    )


def _constant(x: torch.Tensor) -> Callable[[], torch.Tensor]:
    def get() -> torch.Tensor:
        return x

    return get


def _fit_discriminator(
    discriminator: Discriminator,
    real: torch.Tensor,
    make_fake: Callable[[], torch.Tensor],
    settings: TrainSettings,
    generator: torch.Generator,
    optimizer: torch.optim.Optimizer,
) -> FloatArray:
    """Class-balanced minibatch training of ``D̂_T`` on ``−(4.32)``; fakes redrawn each epoch."""
    device = real.device
    batch: dict[str, torch.Tensor] = {}

    def draw() -> None:
        fake = make_fake()
        n_r, n_f = real.shape[0], fake.shape[0]
        total = n_r + n_f
        batch["x"] = torch.cat([real, fake], dim=0)
        batch["y"] = torch.cat([torch.ones(n_r, device=device), torch.zeros(n_f, device=device)])
        # Weights N/n_class make the minibatch mean an unbiased estimate of −(4.32).
        batch["w"] = torch.cat(
            [
                torch.full((n_r,), total / n_r, device=device),
                torch.full((n_f,), total / n_f, device=device),
            ]
        )

    draw()
    n = batch["x"].shape[0]

    def loss(idx: torch.Tensor) -> tuple[torch.Tensor]:
        logits = discriminator(batch["x"][idx])
        bce = functional.binary_cross_entropy_with_logits(logits, batch["y"][idx], reduction="none")
        return ((batch["w"][idx] * bce).mean(),)

    started = False

    def on_epoch() -> None:  # the first epoch uses the draw above (it fixed n)
        nonlocal started
        if started:
            draw()
        started = True

    return run_epochs(
        optimizer,
        n,
        settings.batch_size,
        settings.epochs,
        loss,
        generator,
        what="discriminator",
        device=device,
        on_epoch=on_epoch,
    )[:, 0]


# --------------------------------------------------------------------------------------------
# public training steps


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
) -> tuple[TransitionModel, FloatArray]:
    """Train ``T̂_T`` on normalized triplets by (4.30) (Algorithm 3, line 6).

    Returns the model (in eval mode) and its per-epoch mean loss ``(epochs,)``.
    """
    cfg = config if config is not None else TransitionModelConfig()
    _check_config(cfg, TransitionModelConfig)
    triplets = _check_triplets("triplets", triplets)
    init_seed, shuffle_seed = child_seeds(check_seed(seed), 2)
    dev = cfg.device
    with torch_threads(cfg.torch_threads):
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


def pretrain_discriminator(
    target: Triplets,
    config: GAANConfig | None = None,
    *,
    seed: int,
    negatives: Triplets | None = None,
) -> tuple[Discriminator, FloatArray]:
    """Pre-train ``D̂_T`` on the target triplets by (4.32) (Algorithm 3, line 7).

    The fakes are :func:`make_negatives` of ``target`` by ``config.pretrain_negatives``, redrawn
    every epoch, or the fixed ``negatives`` if given (needed for the ``"encoder"`` scheme, which
    :func:`fit_gaan` builds from the untrained encoder). Returns the discriminator and its
    per-epoch loss ``−(4.32)`` ``(epochs,)``.
    """
    cfg = config if config is not None else GAANConfig()
    _check_config(cfg, GAANConfig)
    target = _check_triplets("target", target)
    dims = TripletDims.of(target)
    init_seed, draw_seed, shuffle_seed = child_seeds(check_seed(seed), 3)
    dev = cfg.device
    with torch_threads(cfg.torch_threads):
        z_real = to_tensor(target.stacked(), dev)
        if negatives is not None:
            negatives = _check_triplets("negatives", negatives)
            dims.check(negatives, "negatives")
            fixed = to_tensor(negatives.stacked(), dev)

            def make_fake() -> torch.Tensor:
                return fixed
        elif cfg.pretrain_negatives == "encoder":
            raise ParameterError(
                "pretrain_negatives='encoder' needs the mapped source triplets: pass "
                "negatives=M0(D_S), or use fit_gaan, which builds them"
            )
        else:
            g_draw = make_generator(draw_seed, dev)

            def make_fake() -> torch.Tensor:
                return make_negatives(z_real, dims, cfg.pretrain_negatives, g_draw)

        disc = Discriminator(dims, network=cfg.network, generator=make_generator(init_seed)).to(dev)
        optimizer = adam(list(disc.parameters()), cfg.discriminator_pretrain.lr)
        history = _fit_discriminator(
            disc,
            z_real,
            make_fake,
            cfg.discriminator_pretrain,
            make_generator(shuffle_seed, dev),
            optimizer,
        )
    return disc.eval(), history


# --------------------------------------------------------------------------------------------
# Algorithm 3


def _frozen_array(x: Any) -> FloatArray:
    arr = np.array(x, dtype=np.float64)
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class GAANHistory:
    """Loss and accuracy records of one :func:`fit_gaan` run."""

    transition_loss: FloatArray
    """(epochs,) (4.30) per epoch of ``T̂_T`` training; empty if the model was given."""
    pretrain_loss: FloatArray
    """(epochs,) ``−(4.32)`` per epoch of discriminator pre-training."""
    autoencoder_total: FloatArray
    """(iterations, epochs) (4.34) per autoencoder epoch, mean over source rows."""
    autoencoder_reconstruction: FloatArray
    """(iterations, epochs) ``λ_R J_R`` (4.29) part of ``autoencoder_total``."""
    autoencoder_model: FloatArray
    """(iterations, epochs) ``λ_T J_T`` (4.31) part of ``autoencoder_total``."""
    autoencoder_adversarial: FloatArray
    """(iterations, epochs) ``λ_D J_D`` (4.33) part of ``autoencoder_total``."""
    discriminator_loss: FloatArray
    """(iterations, epochs) ``−(4.32)`` per epoch of adversarial discriminator training."""
    discriminator_accuracy_before: FloatArray
    """(iterations,) balanced accuracy of ``D̂_T`` on ``D_T`` vs ``M(D_S)`` right after the
    autoencoder step (low: the encoder fools the discriminator)."""
    discriminator_accuracy: FloatArray
    """(iterations,) the same after the discriminator step."""
    seconds: dict[str, float] = field(default_factory=dict)
    """Wall-clock seconds per phase: transition, pretrain, autoencoder, discriminator, mapping."""

    def __post_init__(self) -> None:
        for f in (
            "transition_loss",
            "pretrain_loss",
            "autoencoder_total",
            "autoencoder_reconstruction",
            "autoencoder_model",
            "autoencoder_adversarial",
            "discriminator_loss",
            "discriminator_accuracy_before",
            "discriminator_accuracy",
        ):
            object.__setattr__(self, f, _frozen_array(getattr(self, f)))

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict of lists."""
        out: dict[str, Any] = {}
        for name, value in self.__dict__.items():
            out[name] = value.tolist() if isinstance(value, np.ndarray) else dict(value)
        return out


@dataclass(frozen=True, eq=False)
class GAANResult:
    """Output of :func:`fit_gaan`."""

    mapping: Mapping
    """The learned inter-task mapping ``M`` / ``M⁻¹`` (the product)."""
    transition_model: TransitionModel
    """``T̂_T`` used in (4.31)."""
    discriminator: Discriminator
    """``D̂_T`` after the last adversarial iteration."""
    history: GAANHistory
    """Per-iteration loss and accuracy records."""
    seed: int
    """The seed the run was started with."""


def fit_gaan(
    source: Triplets,
    target: Triplets,
    config: GAANConfig | None = None,
    *,
    seed: int,
    transition_model: TransitionModel | None = None,
    progress: bool = False,
) -> GAANResult:
    """Learn an inter-task mapping from normalized source triplets to normalized target
    triplets by Algorithm 3.

    ``transition_model``: a pre-trained ``T̂_T`` for the target (e.g. shared between sources);
    without one it is trained on ``target`` first (line 6). It is used frozen and not modified.
    ``progress``: show a tqdm bar over the adversarial iterations.
    """
    cfg = config if config is not None else GAANConfig()
    _check_config(cfg, GAANConfig)
    source = _check_triplets("source", source)
    target = _check_triplets("target", target)
    seed = check_seed(seed)
    src_dims, tgt_dims = TripletDims.of(source), TripletDims.of(target)
    s_model, s_disc, s_ae, s_ae_batches, s_disc_batches = child_seeds(seed, 5)
    dev = cfg.device
    seconds = {
        "transition": 0.0,
        "pretrain": 0.0,
        "autoencoder": 0.0,
        "discriminator": 0.0,
        "mapping": 0.0,
    }
    clock = time.perf_counter()

    def lap(phase: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        seconds[phase] += now - clock
        clock = now

    with torch_threads(cfg.torch_threads):
        if transition_model is None:
            t_cfg = replace(cfg.transition, torch_threads=cfg.torch_threads, device=dev)
            model, t_hist = fit_transition_model(target, t_cfg, seed=s_model)
        else:
            if not isinstance(transition_model, TransitionModel):
                raise ParameterError(
                    "transition_model must be a TransitionModel, got "
                    f"{type(transition_model).__name__}"
                )
            if transition_model.dims != tgt_dims:
                raise ShapeError(
                    f"the transition model is for obs_dim={transition_model.obs_dim}, "
                    f"act_dim={transition_model.act_dim}, but the target triplets have "
                    f"obs_dim={tgt_dims.obs_dim}, act_dim={tgt_dims.act_dim}"
                )
            model, t_hist = transition_model.to(dev).eval(), np.empty(0)
        lap("transition")

        autoencoder = TripletAutoencoder(
            src_dims, tgt_dims, network=cfg.network, generator=make_generator(s_ae)
        ).to(dev)
        z_s = to_tensor(source.stacked(), dev)
        z_t = to_tensor(target.stacked(), dev)
        negatives = None
        if cfg.pretrain_negatives == "encoder":
            with torch.no_grad():
                negatives = Triplets.from_stacked(
                    autoencoder.encoder(z_s).double().cpu().numpy(),
                    tgt_dims.obs_dim,
                    tgt_dims.act_dim,
                )
        disc, pre_hist = pretrain_discriminator(target, cfg, seed=s_disc, negatives=negatives)
        disc.train()
        lap("pretrain")

        ae_opt = adam(list(autoencoder.parameters()), cfg.autoencoder.lr)
        d_opt = adam(list(disc.parameters()), cfg.discriminator_adversarial.lr)
        g_ae = make_generator(s_ae_batches, dev)
        g_d = make_generator(s_disc_batches, dev)
        n_it = cfg.adversarial_iterations
        ae_hist = np.empty((n_it, cfg.autoencoder.epochs, 4))
        d_hist = np.empty((n_it, cfg.discriminator_adversarial.epochs))
        acc_before, acc_after = np.empty(n_it), np.empty(n_it)

        def ae_loss(idx: torch.Tensor) -> AutoencoderLoss:
            return autoencoder_loss(autoencoder, model, disc, z_s[idx], cfg)

        bar = tqdm(range(n_it), desc="GAAN", unit="it", disable=not progress)
        for it in bar:
            with frozen(model, disc):  # line 9: (4.34) with T̂_T and D̂_T fixed
                autoencoder.train()
                ae_hist[it] = run_epochs(
                    ae_opt,
                    len(source),
                    cfg.autoencoder.batch_size,
                    cfg.autoencoder.epochs,
                    ae_loss,
                    g_ae,
                    what="autoencoder",
                    device=dev,
                    n_terms=4,
                )
            lap("autoencoder")
            autoencoder.eval()
            with torch.no_grad():  # lines 10-11: D̂_T ← M(D_S)
                mapped = autoencoder.encoder(z_s)
            lap("mapping")
            acc_before[it] = discriminator_accuracy(disc, z_t, mapped)[0]
            d_hist[it] = _fit_discriminator(  # line 12
                disc, z_t, _constant(mapped), cfg.discriminator_adversarial, g_d, d_opt
            )
            acc_after[it] = discriminator_accuracy(disc, z_t, mapped)[0]
            lap("discriminator")
            if progress and cfg.autoencoder.epochs:
                bar.set_postfix(ae=f"{ae_hist[it, -1, 0]:.4g}", acc=f"{acc_after[it]:.2f}")
        bar.close()

    history = GAANHistory(
        transition_loss=t_hist,
        pretrain_loss=pre_hist,
        autoencoder_total=ae_hist[..., 0],
        autoencoder_reconstruction=ae_hist[..., 1],
        autoencoder_model=ae_hist[..., 2],
        autoencoder_adversarial=ae_hist[..., 3],
        discriminator_loss=d_hist,
        discriminator_accuracy_before=acc_before,
        discriminator_accuracy=acc_after,
        seconds=seconds,
    )
    return GAANResult(
        mapping=Mapping(autoencoder.eval(), cfg),
        transition_model=model,
        discriminator=disc.eval(),
        history=history,
        seed=seed,
    )


def fit_multi_source(
    sources: Sequence[Triplets],
    target: Triplets,
    config: GAANConfig | None = None,
    *,
    seed: int,
    transition_model: TransitionModel | None = None,
    progress: bool = False,
) -> list[GAANResult]:
    """Multi-source transfer (§4.3.2.1, ``T_multi``): one mapping per source, all against the
    same target transition model (trained once on ``target`` unless given)."""
    cfg = config if config is not None else GAANConfig()
    _check_config(cfg, GAANConfig)
    if isinstance(sources, Triplets) or not isinstance(sources, Sequence):
        raise ParameterError("sources must be a sequence of Triplets, one per source domain")
    if len(sources) == 0:
        raise EmptyDataError("no source datasets given; pass at least one")
    target = _check_triplets("target", target)
    seeds = child_seeds(check_seed(seed), len(sources) + 1)
    if transition_model is None:
        t_cfg = replace(cfg.transition, torch_threads=cfg.torch_threads, device=cfg.device)
        transition_model, _ = fit_transition_model(target, t_cfg, seed=seeds[0])
    return [
        fit_gaan(src, target, cfg, seed=s, transition_model=transition_model, progress=progress)
        for src, s in zip(sources, seeds[1:], strict=True)
    ]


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
