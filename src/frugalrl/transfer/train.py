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
from dataclasses import dataclass, field, fields, replace
from typing import Any, NamedTuple

import numpy as np
import torch
from torch.nn import functional
from tqdm.auto import tqdm

from frugalrl._validation import FloatArray
from frugalrl.data.types import Triplets
from frugalrl.errors import ConfigError, EmptyDataError, NonFiniteError, ParameterError, ShapeError
from frugalrl.models._torch import (
    adam,
    check_seed,
    child_seeds,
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
from frugalrl.models.training import (
    _check_config,
    _check_triplets,
    _reduce,
    fit_transition_model,
    pool,
    transition_loss,
)
from frugalrl.transfer._fast import FastGAAN, flush_denormals, unpad
from frugalrl.transfer.config import GAANConfig
from frugalrl.transfer.diagnostics import (
    TrueStep,
    coverage_from_width,
    state_width,
    true_step_error,
)
from frugalrl.transfer.mapping import Mapping
from frugalrl.transfer.models import (
    Discriminator,
    TripletAutoencoder,
)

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


def _frozen_array(x: Any, empty: tuple[int, ...]) -> FloatArray:
    arr = np.array(x, dtype=np.float64)
    if arr.size == 0:
        arr = arr.reshape(empty)
    arr.setflags(write=False)
    return arr


_HISTORY_ARRAYS: dict[str, tuple[int, ...]] = {  # field → its shape when empty
    "transition_loss": (0,),
    "pretrain_loss": (0,),
    "autoencoder_total": (0, 0),
    "autoencoder_reconstruction": (0, 0),
    "autoencoder_model": (0, 0),
    "autoencoder_adversarial": (0, 0),
    "discriminator_loss": (0, 0),
    "discriminator_accuracy_before": (0,),
    "discriminator_accuracy": (0,),
    "discriminator_class_accuracy": (0, 2, 2),
    "objective_before": (0, 4),
    "objective_after": (0, 4),
    "validation_objective": (0, 4),
    "validation_accuracy_before": (0,),
    "validation_accuracy": (0,),
    "mapped_coverage": (0,),
    "mapped_state_range": (0, 2, 0),
    "mapped_true_step_error": (0,),
}

DIAGNOSTIC_ROWS = 1000
"""At most this many source rows (a fixed seeded subsample) feed the per-iteration mapping
diagnostics of :class:`GAANHistory`."""


def history_to_dict(history: Any) -> dict[str, Any]:
    """A training history's fields as JSON-able values: arrays and tuples as lists, dicts copied
    (NaN stays a float, unlike :func:`frugalrl._io.to_jsonable`)."""
    out: dict[str, Any] = {}
    for name, value in history.__dict__.items():
        if isinstance(value, np.ndarray):
            out[name] = value.tolist()
        elif isinstance(value, dict):
            out[name] = dict(value)
        elif isinstance(value, tuple):
            out[name] = list(value)
        else:
            out[name] = value
    return out


@dataclass(frozen=True, eq=False)
class GAANHistory:
    """Loss and accuracy records of one :func:`fit_gaan` run; ``iterations`` below is the
    number of adversarial iterations actually run.

    The adversarial game stays visible per iteration: the discriminator's accuracy right after
    the autoencoder step (the encoder's turn: low means ``D̂_T`` is fooled) and after its own
    step (``D̂_T``'s turn), and each term of (4.34) before and after the discriminator's step.
    """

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
    autoencoder step, on rows freshly mapped by the new encoder that ``D̂_T`` has not seen
    (low: the encoder fools the discriminator)."""
    discriminator_accuracy: FloatArray
    """(iterations,) the same after the discriminator step (on the rows it was trained on)."""
    seconds: dict[str, float] = field(default_factory=dict)
    """Wall-clock seconds per phase: transition, pretrain, autoencoder, discriminator, mapping,
    diagnostics (the per-iteration mapping diagnostics, with any ``true_step`` calls)."""
    cpu_seconds: dict[str, float] = field(default_factory=dict)
    """Process CPU seconds per phase (the same keys): on a shared machine the wall clock also
    counts time other processes held the core."""
    discriminator_class_accuracy: FloatArray = field(default_factory=lambda: np.empty((0, 2, 2)))
    """(iterations, 2, 2): ``[before, after]`` × ``[real, fake]`` accuracy of ``D̂_T`` (the two
    halves of the balanced accuracies above)."""
    objective_before: FloatArray = field(default_factory=lambda: np.empty((0, 4)))
    """(iterations, 4): (4.34) ``[total, λ_R J_R, λ_T J_T, λ_D J_D]`` on all training source rows
    after the autoencoder step, against ``D̂_T`` before its step."""
    objective_after: FloatArray = field(default_factory=lambda: np.empty((0, 4)))
    """(iterations, 4): the same against ``D̂_T`` after its step (only ``λ_D J_D`` changes)."""
    validation_objective: FloatArray = field(default_factory=lambda: np.empty((0, 4)))
    """(iterations, 4): ``objective_after`` on the held-out source rows, the convergence
    criterion (empty without :attr:`GAANConfig.validation_fraction`)."""
    validation_accuracy_before: FloatArray = field(default_factory=lambda: np.empty(0))
    """(iterations,): balanced accuracy before the discriminator step on held-out target rows vs
    mapped held-out source rows (empty without a validation split)."""
    validation_accuracy: FloatArray = field(default_factory=lambda: np.empty(0))
    """(iterations,): the same after the discriminator step (data it has never seen)."""
    mapped_coverage: FloatArray = field(default_factory=lambda: np.empty(0))
    """(iterations,): :func:`~frugalrl.transfer.diagnostics.mapping_coverage` of the rows
    ``M(D_S)`` mapped right after the autoencoder step against the target training states:
    ``mean_j (q99_j − q1_j)(mapped s) / (q99_j − q1_j)(target s)``; ≈ 0 when the mapping
    collapses the source onto a point, ≈ 1 when it spans the target's spread. On a fixed
    subsample of at most :data:`DIAGNOSTIC_ROWS` training source rows (empty in histories saved
    before it existed)."""
    mapped_state_range: FloatArray = field(default_factory=lambda: np.empty((0, 2, 0)))
    """(iterations, 2, d_s): per target state column ``[min, max]`` of the same mapped states."""
    mapped_true_step_error: FloatArray = field(default_factory=lambda: np.empty(0))
    """(iterations,): median over the same rows of ``‖ŝ' − true_step(ŝ, â)‖₂`` with
    ``[ŝ, â, ŝ'] = M(z_S)``, normalized target units: how far the mapped next states lie from
    the target's true dynamics (empty unless :func:`fit_gaan` was given ``true_step``)."""
    best_iteration: int = -1
    """0-based iteration whose networks were returned: the last one without a validation split,
    else the one with the lowest validation (4.34); -1 if no iteration ran."""
    converged: bool = False
    """True if the validation criterion stopped the loop before ``adversarial_iterations``."""

    def __post_init__(self) -> None:
        for name, empty in _HISTORY_ARRAYS.items():
            object.__setattr__(self, name, _frozen_array(getattr(self, name), empty))
        for name in ("seconds", "cpu_seconds"):
            value = {str(k): float(v) for k, v in getattr(self, name).items()}
            object.__setattr__(self, name, value)

    @property
    def iterations(self) -> int:
        """Adversarial iterations run."""
        return int(self.discriminator_accuracy.shape[0])

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict of lists (inverse: :meth:`from_dict`)."""
        return history_to_dict(self)

    @classmethod
    def from_dict(cls, data: Any) -> GAANHistory:
        """A history from :meth:`to_dict`'s output; unknown keys raise :class:`ConfigError`."""
        if not isinstance(data, dict):
            raise ConfigError(f"a GAAN history must be a mapping, got {type(data).__name__}")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"unknown GAAN history field(s) {unknown}; known: {sorted(known)}")
        try:
            return cls(**data)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"invalid GAAN history: {exc}") from None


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


def _split(
    triplets: Triplets, fraction: float, rng: np.random.Generator
) -> tuple[Triplets, Triplets]:
    """(training, held-out) rows: a seeded random ``fraction`` held out, at least one each."""
    n = len(triplets)
    if n < 2:
        raise EmptyDataError(
            f"validation_fraction={fraction} needs at least 2 rows in every dataset, got {n}; "
            "set validation_fraction=0 to run the fixed adversarial_iterations"
        )
    n_val = min(max(round(fraction * n), 1), n - 1)
    perm = rng.permutation(n)
    return triplets[np.sort(perm[n_val:])], triplets[np.sort(perm[:n_val])]


def _epoch_means(record: torch.Tensor, sizes: torch.Tensor, what: str) -> FloatArray:
    """(epochs, batches, terms) per-batch values → (epochs, terms) means weighted by batch size;
    :class:`NonFiniteError` at the first epoch with a NaN or infinite value."""
    values = record.cpu().double().mul(sizes.double()[None, :, None]).sum(1) / float(sizes.sum())
    out: FloatArray = values.numpy()
    bad = np.flatnonzero(~np.all(np.isfinite(out), axis=1))
    if bad.size:
        e = int(bad[0])
        raise NonFiniteError(
            f"{what} training diverged (loss {out[e, 0]} in epoch {e + 1}); lower its "
            "learning rate or check that the triplets are normalized"
        )
    return out


class _PhaseClock:
    """Wall-clock and process-CPU seconds per training phase of :func:`fit_gaan`, accumulated
    by :meth:`lap` (the keys of :attr:`GAANHistory.seconds`)."""

    def __init__(self) -> None:
        """All phases at zero; the clocks start now."""
        self.seconds = {
            "transition": 0.0,
            "pretrain": 0.0,
            "autoencoder": 0.0,
            "discriminator": 0.0,
            "mapping": 0.0,
            "diagnostics": 0.0,
        }
        self.cpu_seconds = dict(self.seconds)
        self.clock, self.cpu_clock = time.perf_counter(), time.process_time()

    def lap(self, phase: str) -> None:
        """Charge the time since the previous lap (or the start) to ``phase``."""
        now, cpu_now = time.perf_counter(), time.process_time()
        self.seconds[phase] += now - self.clock
        self.cpu_seconds[phase] += cpu_now - self.cpu_clock
        self.clock, self.cpu_clock = now, cpu_now


def _checked_inputs(
    source: Triplets,
    target: Triplets,
    config: GAANConfig | None,
    seed: int,
    true_step: TrueStep | None,
) -> tuple[GAANConfig, Triplets, Triplets, int]:
    """The validated (config, source, target, seed) of :func:`fit_gaan` (the default config for
    None); checks in this order: config, source, target, seed, ``true_step`` (None or
    callable)."""
    cfg = config if config is not None else GAANConfig()
    _check_config(cfg, GAANConfig)
    source = _check_triplets("source", source)
    target = _check_triplets("target", target)
    seed = check_seed(seed)
    if true_step is not None and not callable(true_step):
        raise ParameterError(
            f"true_step must be a callable (obs, acts) -> next obs, got {type(true_step).__name__}"
        )
    return cfg, source, target, seed


def _held_out(
    source: Triplets, target: Triplets, cfg: GAANConfig, seed: int
) -> tuple[Triplets, Triplets, Triplets | None, Triplets | None]:
    """(training source, training target, held-out source, held-out target): the validation
    split of ``cfg.validation_fraction`` (source first, one generator seeded by ``seed``), or
    the data unchanged and no held-out sets when it is 0."""
    if not cfg.validation_fraction > 0:
        return source, target, None, None
    split_rng = np.random.default_rng(seed)
    source, source_val = _split(source, cfg.validation_fraction, split_rng)
    target, target_val = _split(target, cfg.validation_fraction, split_rng)
    return source, target, source_val, target_val


def _target_model(
    target: Triplets,
    cfg: GAANConfig,
    transition_model: TransitionModel | None,
    seed: int,
) -> tuple[TransitionModel, FloatArray]:
    """``T̂_T`` and its per-epoch training loss (line 6): trained on ``target`` when
    ``transition_model`` is None, else the given model checked against the target's dims, moved
    to the device and put in eval mode (with an empty history)."""
    if transition_model is None:
        t_cfg = replace(cfg.transition, torch_threads=cfg.torch_threads, device=cfg.device)
        return fit_transition_model(target, t_cfg, seed=seed)
    if not isinstance(transition_model, TransitionModel):
        raise ParameterError(
            f"transition_model must be a TransitionModel, got {type(transition_model).__name__}"
        )
    tgt_dims = TripletDims.of(target)
    if transition_model.dims != tgt_dims:
        raise ShapeError(
            f"the transition model is for obs_dim={transition_model.obs_dim}, "
            f"act_dim={transition_model.act_dim}, but the target triplets have "
            f"obs_dim={tgt_dims.obs_dim}, act_dim={tgt_dims.act_dim}"
        )
    return transition_model.to(cfg.device).eval(), np.empty(0)


def _pretrain_against(
    autoencoder: TripletAutoencoder,
    z_s: torch.Tensor,
    target: Triplets,
    cfg: GAANConfig,
    seed: int,
) -> tuple[Discriminator, FloatArray]:
    """``D̂_T`` pre-trained on ``target`` (line 7) and its per-epoch loss; with
    ``pretrain_negatives="encoder"`` the negatives are the untrained encoder's ``M(D_S)``."""
    negatives = None
    if cfg.pretrain_negatives == "encoder":
        tgt_dims = TripletDims.of(target)
        with torch.no_grad():
            negatives = Triplets.from_stacked(
                autoencoder.encoder(z_s).double().cpu().numpy(),
                tgt_dims.obs_dim,
                tgt_dims.act_dim,
            )
    return pretrain_discriminator(target, cfg, seed=seed, negatives=negatives)


def _optional_tensor(triplets: Triplets | None, device: str) -> torch.Tensor | None:
    """Stacked ``triplets`` as a tensor on ``device``; None stays None."""
    return None if triplets is None else to_tensor(triplets.stacked(), device)


def fit_gaan(
    source: Triplets,
    target: Triplets,
    config: GAANConfig | None = None,
    *,
    seed: int,
    transition_model: TransitionModel | None = None,
    progress: bool = False,
    true_step: TrueStep | None = None,
) -> GAANResult:
    """Learn an inter-task mapping from normalized source triplets to normalized target
    triplets by Algorithm 3.

    ``transition_model``: a pre-trained ``T̂_T`` for the target (e.g. shared between sources);
    without one it is trained on ``target`` first (line 6). It is used frozen and not modified.
    ``progress``: show a tqdm bar over the adversarial iterations.
    ``true_step``: the target's true dynamics in normalized units, ``(obs, acts) → next obs``
    (numpy arrays), for the ``mapped_true_step_error`` diagnostic; without it that record stays
    empty.

    Diagnostics. Once per adversarial iteration, on a fixed subsample of at most
    :data:`DIAGNOSTIC_ROWS` training source rows (drawn once by a numpy generator of its own,
    seeded from ``seed``), the history records ``mapped_coverage``, ``mapped_state_range`` and,
    given ``true_step``, ``mapped_true_step_error`` of the freshly mapped rows. They draw from no
    generator the training uses and read the mapped rows only: the networks and every other
    record are the same with or without them.

    The adversarial loop (lines 8-13) runs on fused copies of the networks with hand-written
    backward passes (:mod:`frugalrl.transfer._fast`), the same arithmetic as autograd on the
    modules up to float32 rounding; the minibatch order is the same as the reference's
    (the test oracle `tests/transfer/reference_gaan.py`), so the two agree to rounding noise.
    """
    cfg, source, target, seed = _checked_inputs(source, target, config, seed, true_step)
    src_dims, tgt_dims = TripletDims.of(source), TripletDims.of(target)
    s_model, s_disc, s_ae, s_ae_batches, s_disc_batches, s_split = child_seeds(seed, 6)
    source, target, source_val, target_val = _held_out(source, target, cfg, s_split)
    dev = cfg.device
    clock = _PhaseClock()

    with torch_threads(cfg.torch_threads):
        model, t_hist = _target_model(target, cfg, transition_model, s_model)
        clock.lap("transition")
        autoencoder = TripletAutoencoder(
            src_dims, tgt_dims, network=cfg.network, generator=make_generator(s_ae)
        ).to(dev)
        z_s = to_tensor(source.stacked(), dev)
        z_t = to_tensor(target.stacked(), dev)
        disc, pre_hist = _pretrain_against(autoencoder, z_s, target, cfg, s_disc)
        clock.lap("pretrain")
        diagnose = _Diagnostics.build(source, target, seed, dev, true_step)
        with torch.no_grad(), flush_denormals():
            loop = _adversarial_loop(
                cfg,
                autoencoder,
                model,
                disc,
                z_s,
                z_t,
                _optional_tensor(source_val, dev),
                _optional_tensor(target_val, dev),
                make_generator(s_ae_batches, dev),
                make_generator(s_disc_batches, dev),
                clock.lap,
                progress,
                diagnose,
            )

    history = GAANHistory(
        t_hist, pre_hist, seconds=clock.seconds, cpu_seconds=clock.cpu_seconds, **loop
    )
    return GAANResult(Mapping(autoencoder.eval(), cfg), model, disc.eval(), history, seed)


class _Diagnostics:
    """The per-iteration mapping diagnostics of :class:`GAANHistory` on a fixed subsample of the
    training source rows (at most :data:`DIAGNOSTIC_ROWS`)."""

    def __init__(
        self,
        rows: torch.Tensor,
        reference_width: FloatArray,
        dims: TripletDims,
        true_step: TrueStep | None,
    ) -> None:
        self.rows = rows
        self.reference_width = reference_width
        self.dims = dims
        self.true_step = true_step

    @classmethod
    def build(
        cls,
        source: Triplets,
        target: Triplets,
        seed: int,
        device: str,
        true_step: TrueStep | None,
    ) -> _Diagnostics:
        """The subsample is drawn by a numpy generator of its own, seeded from ``seed`` through a
        ``SeedSequence`` spawn key that :func:`child_seeds` never uses (no training generator is
        touched); all rows when there are at most :data:`DIAGNOSTIC_ROWS`."""
        n = len(source)
        if n > DIAGNOSTIC_ROWS:
            rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(17,)))
            idx = np.sort(rng.choice(n, size=DIAGNOSTIC_ROWS, replace=False))
        else:
            idx = np.arange(n)
        rows = torch.as_tensor(idx, dtype=torch.long, device=device)
        return cls(rows, state_width(target.obs), TripletDims.of(target), true_step)

    def record(
        self, mapped: torch.Tensor, parts: tuple[int, ...], rec: dict[str, list[Any]]
    ) -> None:
        """Append this iteration's diagnostics of ``mapped`` (padded target layout) to ``rec``."""
        z = unpad(mapped.index_select(1, self.rows), parts).double().cpu().numpy()
        d, a = self.dims.obs_dim, self.dims.act_dim
        obs, acts, nxt = z[:, :d], z[:, d : d + a], z[:, d + a :]
        rec["mapped_coverage"].append(coverage_from_width(obs, self.reference_width))
        rec["mapped_state_range"].append([obs.min(axis=0), obs.max(axis=0)])
        if self.true_step is not None:
            rec["mapped_true_step_error"].append(true_step_error(obs, acts, nxt, self.true_step))


@dataclass(frozen=True, eq=False)
class _Batching:
    """Minibatch layout of one training phase of the adversarial loop."""

    rows: int
    """Rows shuffled by one ``torch.randperm`` per epoch."""
    settings: TrainSettings
    """Batch size and epochs of the phase."""
    sizes: torch.Tensor
    """(batches,) the size of each minibatch of an epoch (the last may be smaller)."""
    device: torch.device
    """Device of the shuffles and of the per-batch records."""

    @classmethod
    def of(cls, rows: int, settings: TrainSettings, device: torch.device) -> _Batching:
        """The layout of ``rows`` rows in minibatches of ``settings.batch_size``."""
        sizes = torch.tensor([len(b) for b in torch.split(torch.arange(rows), settings.batch_size)])
        return cls(rows, settings, sizes, device)


def _autoencoder_epochs(fast: FastGAAN, batching: _Batching, g_ae: torch.Generator) -> FloatArray:
    """Line 9: the epochs of (4.34) with ``T̂_T`` and ``D̂_T`` fixed, every epoch's shuffle
    drawn first as the reference does; (epochs, 4) size-weighted means of the four terms."""
    dev = batching.device
    epochs, batch_size = batching.settings.epochs, batching.settings.batch_size
    perms = [torch.randperm(batching.rows, generator=g_ae, device=dev) for _ in range(epochs)]
    ae_rec = torch.empty(epochs, len(batching.sizes), 4, device=dev)
    for e, perm in enumerate(perms):
        for b, idx in enumerate(torch.split(perm, batch_size)):
            fast.autoencoder_step(idx, ae_rec[e, b])
    return _epoch_means(ae_rec, batching.sizes, "autoencoder")


def _discriminator_epochs(
    fast: FastGAAN, mapped: torch.Tensor, batching: _Batching, g_d: torch.Generator
) -> FloatArray:
    """Line 12: the epochs of ``D̂_T`` on ``D_T`` vs ``mapped`` (a shuffle drawn per epoch);
    (epochs,) size-weighted mean losses."""
    dev = batching.device
    epochs, batch_size = batching.settings.epochs, batching.settings.batch_size
    x, y, w = fast.discriminator_data(mapped)
    d_rec = torch.empty(epochs, len(batching.sizes), 1, device=dev)
    for e in range(epochs):
        perm = torch.randperm(batching.rows, generator=g_d, device=dev)
        for b, idx in enumerate(torch.split(perm, batch_size)):
            fast.discriminator_step(x, y, w, idx, d_rec[e, b, 0])
    return _epoch_means(d_rec, batching.sizes, "discriminator")[:, 0]


def _record_iteration(
    rec: dict[str, list[Any]],
    ae_hist: FloatArray,
    d_hist: FloatArray,
    acc_before: tuple[float, float, float],
    acc_after: tuple[float, float, float],
    obj_before: FloatArray,
    obj_after: FloatArray,
) -> None:
    """Append one iteration's training records (losses, accuracies, objectives) to ``rec``."""
    for key, value in (
        ("autoencoder_total", ae_hist[:, 0]),
        ("autoencoder_reconstruction", ae_hist[:, 1]),
        ("autoencoder_model", ae_hist[:, 2]),
        ("autoencoder_adversarial", ae_hist[:, 3]),
        ("discriminator_loss", d_hist),
        ("discriminator_accuracy_before", acc_before[0]),
        ("discriminator_accuracy", acc_after[0]),
        ("discriminator_class_accuracy", [acc_before[1:], acc_after[1:]]),
        ("objective_before", obj_before),
        ("objective_after", obj_after),
    ):
        rec[key].append(value)


@dataclass(eq=False)
class _EarlyStop:
    """Best-iteration tracking and the convergence test on the held-out objective."""

    best_value: float = np.inf
    """Lowest held-out objective so far."""
    best_it: int = -1
    """Iteration of ``best_value`` (without validation: the last iteration run)."""
    since_best: int = 0
    """Iterations since the last relative improvement of at least the tolerance."""
    converged: bool = False
    """Whether the patience ran out before the last iteration."""
    best_state: list[torch.Tensor] = field(default_factory=list)
    """Snapshot of the fused networks at ``best_it`` (empty without validation)."""

    def update(self, it: int, val_obj: FloatArray, tolerance: float, fast: FastGAAN) -> None:
        """Count iterations without a relative improvement of ``tolerance`` and snapshot the
        networks at each new best held-out objective ``val_obj[0]``."""
        if val_obj[0] < self.best_value * (1 - tolerance) or self.best_it < 0:
            self.since_best = 0
        else:
            self.since_best += 1
        if val_obj[0] < self.best_value:
            self.best_value, self.best_it = float(val_obj[0]), it
            self.best_state = fast.snapshot()


def _record_validation(
    rec: dict[str, list[Any]],
    fast: FastGAAN,
    val3: torch.Tensor,
    val_t3: torch.Tensor,
    val_before: tuple[float, float, float],
) -> FloatArray:
    """Append the held-out objective and accuracies to ``rec``; returns the objective."""
    val_obj = fast.objective(val3)
    rec["validation_objective"].append(val_obj)
    rec["validation_accuracy_before"].append(val_before[0])
    rec["validation_accuracy"].append(fast.accuracy(val_t3, fast.map_source(val3))[0])
    return val_obj


def _adversarial_loop(
    cfg: GAANConfig,
    autoencoder: TripletAutoencoder,
    model: TransitionModel,
    disc: Discriminator,
    z_s: torch.Tensor,
    z_t: torch.Tensor,
    z_s_val: torch.Tensor | None,
    z_t_val: torch.Tensor | None,
    g_ae: torch.Generator,
    g_d: torch.Generator,
    lap: Callable[[str], None],
    progress: bool,
    diagnose: _Diagnostics | None = None,
) -> dict[str, Any]:
    """Lines 8-13 of Algorithm 3 on the fused networks; writes the trained parameters back into
    ``autoencoder`` and ``disc`` and returns the per-iteration records for :class:`GAANHistory`
    (with ``diagnose``, also the mapping diagnostics of each iteration's ``M(D_S)``)."""
    fast = FastGAAN(autoencoder, model, disc, cfg, z_s, z_t)
    ae_batching = _Batching.of(z_s.shape[0], cfg.autoencoder, z_s.device)
    d_batching = _Batching.of(
        z_s.shape[0] + z_t.shape[0], cfg.discriminator_adversarial, z_s.device
    )
    val3 = None if z_s_val is None else fast.enc.pad_input(z_s_val)
    val_t3 = None if z_t_val is None else fast.disc.pad_input(z_t_val)
    rec: dict[str, list[Any]] = {k: [] for k in _HISTORY_ARRAYS}
    stop = _EarlyStop()

    bar = tqdm(range(cfg.adversarial_iterations), desc="GAAN", unit="it", disable=not progress)
    for it in bar:
        ae_hist = _autoencoder_epochs(fast, ae_batching, g_ae)
        lap("autoencoder")
        mapped = fast.map_source()  # lines 10-11: D̂_T ← M(D_S)
        lap("mapping")
        if diagnose is not None:  # reads ``mapped`` only: training is unchanged
            diagnose.record(mapped, fast.tgt_parts, rec)
            lap("diagnostics")
        acc_before = fast.accuracy(fast.zt3, mapped)
        obj_before = fast.objective(fast.zs3)
        val_before = None
        if val3 is not None and val_t3 is not None:
            val_before = fast.accuracy(val_t3, fast.map_source(val3))
        d_hist = _discriminator_epochs(fast, mapped, d_batching, g_d)
        acc_after = fast.accuracy(fast.zt3, mapped)
        obj_after = fast.objective(fast.zs3)
        _record_iteration(rec, ae_hist, d_hist, acc_before, acc_after, obj_before, obj_after)
        if val3 is not None and val_t3 is not None and val_before is not None:
            val_obj = _record_validation(rec, fast, val3, val_t3, val_before)
            stop.update(it, val_obj, cfg.convergence_tolerance, fast)
        else:
            stop.best_it = it
        lap("discriminator")
        if progress and cfg.autoencoder.epochs:
            bar.set_postfix(ae=f"{ae_hist[-1, 0]:.4g}", acc=f"{acc_after[0]:.2f}")
        if val3 is not None and stop.since_best >= cfg.convergence_patience:
            stop.converged = it + 1 < cfg.adversarial_iterations
            break
    bar.close()
    if stop.best_state:
        fast.restore(stop.best_state)
    fast.store()
    out: dict[str, Any] = {
        k: v for k, v in rec.items() if k not in ("transition_loss", "pretrain_loss")
    }
    out["best_iteration"] = stop.best_it
    out["converged"] = stop.converged
    return out


def fit_multi_source(
    sources: Sequence[Triplets],
    target: Triplets,
    config: GAANConfig | None = None,
    *,
    seed: int,
    transition_model: TransitionModel | None = None,
    progress: bool = False,
    true_step: TrueStep | None = None,
) -> list[GAANResult]:
    """Multi-source transfer (§4.3.2.1, ``T_multi``): one mapping per source, all against the
    same target transition model (trained once on ``target`` unless given). ``true_step`` is
    passed to every :func:`fit_gaan` (the target's dynamics, for the diagnostics)."""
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
        fit_gaan(
            src,
            target,
            cfg,
            seed=s,
            transition_model=transition_model,
            progress=progress,
            true_step=true_step,
        )
        for src, s in zip(sources, seeds[1:], strict=True)
    ]
