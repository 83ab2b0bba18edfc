"""The test oracle of Algorithm 3 (thesis §4.3.1): :func:`fit_gaan` as it was before the fast
training loop of :mod:`frugalrl.transfer._fast`, kept as it was (its epoch loop is the
library's :func:`~frugalrl.models._torch.run_epochs`, which it used to copy) so the two can be
compared side by side (``tests/transfer/test_transfer_fast.py``, ``benchmarks/bench_transfer.py
--baseline``); it lives under ``tests/`` because it is an oracle, not library code. Every
minibatch is an autograd forward and backward pass through the four ``nn.Module`` s with
``torch.optim.Adam``; the fast loop computes the same quantities with hand-written passes. Use
:func:`frugalrl.transfer.fit_gaan`.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import torch
from torch.nn import functional
from tqdm.auto import tqdm

from frugalrl._validation import FloatArray
from frugalrl.data.types import Triplets
from frugalrl.errors import ParameterError, ShapeError
from frugalrl.models._torch import (
    adam,
    check_seed,
    child_seeds,
    frozen,
    make_generator,
    run_epochs,
    to_tensor,
    torch_threads,
)
from frugalrl.models.config import TrainSettings
from frugalrl.models.networks import (
    TransitionModel,
    TripletDims,
)
from frugalrl.models.training import _check_config, _check_triplets, fit_transition_model
from frugalrl.transfer.config import GAANConfig
from frugalrl.transfer.mapping import Mapping
from frugalrl.transfer.models import Discriminator, TripletAutoencoder
from frugalrl.transfer.train import (
    AutoencoderLoss,
    GAANHistory,
    GAANResult,
    autoencoder_loss,
    discriminator_accuracy,
    pretrain_discriminator,
)

__all__ = ["fit_gaan_reference"]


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


def fit_gaan_reference(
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
    cpu_seconds = dict(seconds)  # the only change to the original: CPU seconds per phase
    clock, cpu_clock = time.perf_counter(), time.process_time()

    def lap(phase: str) -> None:
        nonlocal clock, cpu_clock
        now, cpu_now = time.perf_counter(), time.process_time()
        seconds[phase] += now - clock
        cpu_seconds[phase] += cpu_now - cpu_clock
        clock, cpu_clock = now, cpu_now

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
        cpu_seconds=cpu_seconds,
    )
    return GAANResult(
        mapping=Mapping(autoencoder.eval(), cfg),
        transition_model=model,
        discriminator=disc.eval(),
        history=history,
        seed=seed,
    )
