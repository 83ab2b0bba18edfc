"""Hyperparameters of GAAN instance transfer (thesis §4.3, Algorithm 3, Table 4.2; SPEC §6).

:class:`GAANConfig`: the whole of Algorithm 3 (discriminator ``D̂_T`` (4.32), autoencoder
``M, M⁻¹`` (4.34), loss weights λ, adversarial iterations), a frozen dataclass validated on
construction with a docstring per field. The settings it nests — :class:`TrainSettings`,
:class:`NetworkConfig`, :class:`TransitionModelConfig` — live in :mod:`frugalrl.models.config`
(the learned dynamics models) and are re-exported here.

Every default is the thesis's (Table 4.2), with Adam as in :mod:`frugalrl.models.config`. Change
a value with :func:`dataclasses.replace`; ``to_dict``/``from_dict`` refuse unknown fields.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Literal

from frugalrl._io import to_jsonable
from frugalrl.config import (
    Count,
    HoldOutFraction,
    Iterations,
    NonNegativeFloat,
    TorchDevice,
    check_fields,
)
from frugalrl.errors import ConfigError
from frugalrl.models.config import (
    Activation,
    NetworkConfig,
    OutputActivation,
    Reduction,
    TrainSettings,
    TransitionModelConfig,
    _from_dict,
)

__all__ = [
    "Activation",
    "GAANConfig",
    "NegativeScheme",
    "NetworkConfig",
    "OutputActivation",
    "Reduction",
    "TrainSettings",
    "TransitionModelConfig",
]

NegativeScheme = Literal["box_and_shuffled", "box", "shuffled", "encoder"]


@dataclass(frozen=True)
class GAANConfig:
    """Everything Algorithm 3 needs, with Table 4.2's values as defaults."""

    transition: TransitionModelConfig = TransitionModelConfig()
    """Target transition model ``T̂_T`` (4.30), trained on ``D_T`` in line 6 of Algorithm 3.
    Inside :func:`~frugalrl.transfer.fit_gaan` its ``torch_threads``/``device`` are replaced by
    this config's."""
    discriminator_pretrain: TrainSettings = TrainSettings(lr=0.00256, batch_size=237, epochs=23)
    """Pre-training of ``D̂_T`` on target data (line 7); Table 4.2: lr 0.00256, batch 237,
    23 epochs."""
    discriminator_adversarial: TrainSettings = TrainSettings(lr=0.00256, batch_size=176, epochs=18)
    """Training of ``D̂_T`` on ``D_T`` vs ``M(D_S)`` in each iteration (line 12); Table 4.2:
    lr 0.00256, batch 176, 18 epochs."""
    autoencoder: TrainSettings = TrainSettings(lr=0.00256, batch_size=237, epochs=68)
    """Training of ``M, M⁻¹`` on (4.34) in each iteration (line 9); Table 4.2: lr 0.00256,
    batch 237, 68 epochs."""
    adversarial_iterations: Iterations = 20
    """Passes of the loop of lines 8-13 (Table 4.2: 20; the thesis says "until convergence")."""
    lambda_d: NonNegativeFloat = 5.31979
    """Weight λ_D of the adversarial term ``−log D̂_T(M(z_S))`` (4.33) in (4.34)."""
    lambda_t: NonNegativeFloat = 1.14826
    """Weight λ_T of the model-consistency term ``‖T̂_T(ŝ, â) − ŝ'‖²`` (4.31) in (4.34)."""
    lambda_r: NonNegativeFloat = 12.62707
    """Weight λ_R of the L1 reconstruction term ``‖z_S − M⁻¹(M(z_S))‖₁`` (4.29) in (4.34)."""
    network: NetworkConfig = NetworkConfig()
    """Shape of the discriminator, encoder and decoder (three branches ``s, a, s'`` → 384 → 64)."""
    loss_reduction: Reduction = "sum"
    """How (4.29) and (4.31) combine the columns of one triplet: ``"sum"`` is the printed norms
    (L1 norm, squared L2 norm); ``"mean"`` divides by the number of columns, as PyTorch's
    ``L1Loss``/``MSELoss`` do by default. The thesis does not say which the λ were tuned with;
    both are means over the rows of a minibatch."""
    pretrain_negatives: NegativeScheme = "box_and_shuffled"
    """What ``D̂_T`` is shown as "fake" in pre-training (line 7 uses only ``D_T``, and a
    discriminator shown only real rows learns to say "real" everywhere). Drawn afresh every epoch,
    as many as there are target rows:

    - ``"box_and_shuffled"`` (default): half uniform in the bounding box of the target triplets
      (teaches the support of the data), half real triplets whose ``s'`` rows are permuted
      (teaches that ``s'`` must follow ``(s, a)``). Both come from ``D_T`` alone, as line 7 says,
      and both are properties a valid mapped triplet must have.
    - ``"box"`` / ``"shuffled"``: one of the two halves only.
    - ``"encoder"``: the untrained encoder's mapping ``M₀(D_S)`` of the source rows, i.e. (4.32)
      taken literally at the start of training (uses ``D_S``, unlike line 7).
    """
    validation_fraction: HoldOutFraction = 0.0
    """Algorithm 3 loops "while not converged"; Table 4.2 fixes 20 iterations. With a fraction
    in (0, 1), that share of the source and of the target rows (a seeded random split) is held
    out: ``T̂_T``, ``D̂_T`` and the mapping train on the rest, and after every iteration (4.34) is
    evaluated on the held-out source rows against the just-updated ``D̂_T`` (the value of the
    game for unseen data). The loop stops when that value has not improved on its best by more
    than :attr:`convergence_tolerance` (relative) for :attr:`convergence_patience` iterations,
    and the networks of the best iteration are returned; ``adversarial_iterations`` is then the
    maximum. 0 (default): no split, the fixed iterations of Table 4.2."""
    convergence_patience: Count = 3
    """Iterations without improvement of the validation (4.34) before stopping (only with
    ``validation_fraction > 0``)."""
    convergence_tolerance: NonNegativeFloat = 0.01
    """Relative improvement of the validation (4.34) over its best that counts as progress
    (only with ``validation_fraction > 0``)."""
    torch_threads: Count = 1
    """Torch intra-op threads during :func:`~frugalrl.transfer.fit_gaan` and mapping inference
    (restored afterwards); see :attr:`TransitionModelConfig.torch_threads`."""
    device: TorchDevice = "cpu"
    """Torch device of all four networks."""

    def __post_init__(self) -> None:
        if not isinstance(self.transition, TransitionModelConfig):
            raise ConfigError("transition must be a TransitionModelConfig")
        if not isinstance(self.network, NetworkConfig):
            raise ConfigError("network must be a NetworkConfig")
        for name in ("discriminator_pretrain", "discriminator_adversarial", "autoencoder"):
            if not isinstance(getattr(self, name), TrainSettings):
                raise ConfigError(f"{name} must be a TrainSettings")
        check_fields(self)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able nested dict (tuples become lists)."""
        out: dict[str, Any] = to_jsonable(asdict(self))
        return out

    @classmethod
    def from_dict(cls, data: Any) -> GAANConfig:
        """Inverse of :meth:`to_dict`; missing fields take defaults, unknown ones raise
        :class:`ConfigError`."""
        return _from_dict(cls, data)
