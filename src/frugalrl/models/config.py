"""Hyperparameters of learned dynamics models (thesis §4.3, Table 4.2; SPEC §6).

Frozen dataclasses, validated on construction, with a docstring per field:

- :class:`TrainSettings`: learning rate, batch size and epochs of one model's Adam training.
- :class:`NetworkConfig`: the shared branched-MLP shape of Fig. 4.2.
- :class:`TransitionModelConfig`: the target transition model ``T̂_T`` of (4.30).

The GAAN settings that build on them (:class:`frugalrl.transfer.GAANConfig`) live in
:mod:`frugalrl.transfer.config`.

Every default is the thesis's (Table 4.2); the optimizer is Adam throughout (the thesis states
learning rates but not the optimizer; Adam with PyTorch's default β = (0.9, 0.999), ε = 1e-8 is
what such rates are usually tuned for). Change a value with :func:`dataclasses.replace`.
``to_dict``/``from_dict`` give a JSON-able form that refuses unknown fields.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields
from typing import Any, Literal, get_args

from frugalrl._io import to_jsonable
from frugalrl.config import (
    Count,
    Epochs,
    LearningRate,
    TorchDevice,
    Width,
)
from frugalrl.errors import ConfigError, ParameterError

__all__ = [
    "Activation",
    "NetworkConfig",
    "OutputActivation",
    "Reduction",
    "TrainSettings",
    "TransitionModelConfig",
]

Activation = Literal["relu", "tanh", "elu", "leaky_relu"]
OutputActivation = Literal["linear", "tanh"]
Reduction = Literal["sum", "mean"]


def _check_int(name: str, value: object, minimum: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ParameterError(f"{name} must be an integer >= {minimum}, got {value!r}")


def _check_real(name: str, value: object, *, strict: bool) -> None:
    ok = False
    if isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value):
        ok = value > 0 if strict else value >= 0
    if not ok:
        sign = ">" if strict else ">="
        raise ParameterError(f"{name} must be a finite number {sign} 0, got {value!r}")


def _check_choice(name: str, value: object, choices: Any) -> None:
    allowed = get_args(choices)
    if value not in allowed:
        raise ParameterError(f"{name} must be one of {list(allowed)}, got {value!r}")


@dataclass(frozen=True)
class TrainSettings:
    """Adam training of one model: learning rate, minibatch size, number of epochs."""

    lr: LearningRate
    """Adam learning rate, in (0, 10]."""
    batch_size: Count
    """Rows per minibatch; the last minibatch of an epoch may be smaller."""
    epochs: Epochs
    """Full passes over the (shuffled) training set; 0 leaves the model untrained."""

    def __post_init__(self) -> None:
        _check_real("lr", self.lr, strict=True)
        _check_int("batch_size", self.batch_size, 1)
        _check_int("epochs", self.epochs, 0)


@dataclass(frozen=True)
class NetworkConfig:
    """Shape of every network of Algorithm 3 (Fig. 4.2, SPEC §6).

    Each input part (``s``, ``a``, ``s'`` for triplet inputs; ``s``, ``a`` for the transition model)
    passes its own branch MLP, the branch outputs are concatenated (3 × 128 = 384 for triplets,
    2 × 128 = 256 for the transition model), then pass the trunk layers, then a linear output
    layer (followed by ``autoencoder_output`` for the encoder and decoder only).
    """

    branch_hidden: tuple[Width, ...] = (64, 128)
    """Widths of each part's branch layers (Fig. 4.2: 64 then 128)."""
    trunk_hidden: tuple[Width, ...] = (64,)
    """Widths of the layers after the concatenation, before the output layer (Fig. 4.2: 64)."""
    activation: Activation = "relu"
    """Hidden-layer nonlinearity. The thesis does not print it; ReLU is the common default for
    such MLPs and is cheap, which matters on a CPU (Algorithm 3 runs ~30 000 autoencoder steps)."""
    autoencoder_output: OutputActivation = "linear"
    """Output nonlinearity of the encoder ``M`` and decoder ``M⁻¹``. Default ``"linear"``: the
    triplets may be z-scored rather than min-max normalized, and with min-max normalization
    *from data* the extreme rows sit exactly at ±1, which a tanh reaches only at infinite
    pre-activation (the L1 reconstruction would keep pushing those weights). ``"tanh"`` keeps
    mapped triplets inside [-1, 1] when the data are min-max normalized from bounds."""

    def __post_init__(self) -> None:
        object.__setattr__(self, "branch_hidden", tuple(self.branch_hidden))
        object.__setattr__(self, "trunk_hidden", tuple(self.trunk_hidden))
        for name in ("branch_hidden", "trunk_hidden"):
            widths = getattr(self, name)
            for w in widths:
                _check_int(f"{name} width", w, 1)
        if not self.branch_hidden:
            raise ParameterError("branch_hidden needs at least one layer")
        _check_choice("activation", self.activation, Activation)
        _check_choice("autoencoder_output", self.autoencoder_output, OutputActivation)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict (tuples become lists)."""
        out: dict[str, Any] = to_jsonable(asdict(self))
        return out

    @classmethod
    def from_dict(cls, data: Any) -> NetworkConfig:
        """Inverse of :meth:`to_dict`; unknown fields raise :class:`ConfigError`."""
        out: NetworkConfig = _build(cls, data, "NetworkConfig")
        return out


@dataclass(frozen=True)
class TransitionModelConfig:
    """Training of the deterministic target transition model ``T̂_T: (s, a) → s'`` (4.30)."""

    train: TrainSettings = TrainSettings(lr=0.001, batch_size=100, epochs=100)
    """Adam settings; Table 4.2: lr 0.001, batch 100, 100 epochs."""
    network: NetworkConfig = NetworkConfig()
    """Branched MLP with the two branches ``s`` and ``a`` (2 × 128 = 256 → 64 → ``d_s``)."""
    predict_delta: bool = False
    """If True the network outputs the change ``s' − s`` and the model returns ``s + net(s, a)``
    (the usual choice in model-based RL); the loss is (4.30) on ``s'`` either way, which is the
    same as MSE on the change. Default False: (4.30) predicts ``s'`` directly."""
    torch_threads: Count = 1
    """Torch intra-op threads while training (restored afterwards). On a 2-core machine, torch
    with 2 threads trained these small MLPs 75-100× slower while another process was busy;
    one thread is the robust default for batches of a few hundred rows."""
    device: TorchDevice = "cpu"
    """Torch device the model is trained on (CPU is what the thesis-sized models need)."""

    def __post_init__(self) -> None:
        if not isinstance(self.train, TrainSettings):
            raise ConfigError("train must be a TrainSettings")
        if not isinstance(self.network, NetworkConfig):
            raise ConfigError("network must be a NetworkConfig")
        if not isinstance(self.predict_delta, bool):
            raise ParameterError(f"predict_delta must be a bool, got {self.predict_delta!r}")
        _check_int("torch_threads", self.torch_threads, 1)
        if not isinstance(self.device, str) or not self.device:
            raise ParameterError(f"device must be a torch device string, got {self.device!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-able nested dict (tuples become lists)."""
        out: dict[str, Any] = to_jsonable(asdict(self))
        return out

    @classmethod
    def from_dict(cls, data: Any) -> TransitionModelConfig:
        """Inverse of :meth:`to_dict`; missing fields take defaults, unknown ones raise
        :class:`ConfigError`."""
        out: TransitionModelConfig = _build(cls, data, "TransitionModelConfig")
        return out


_NESTED: dict[tuple[str, str], type] = {
    ("TransitionModelConfig", "train"): TrainSettings,
    ("TransitionModelConfig", "network"): NetworkConfig,
}
"""The config classes nested in a field, by (class name, field name), for :func:`_build`."""


def _build(
    cls: Any, data: Any, where: str, nested: dict[tuple[str, str], type] | None = None
) -> Any:
    """``cls(**data)`` with nested configs built from their dicts (``nested``: the classes of
    nested fields, default :data:`_NESTED`); unknown fields and invalid values raise
    :class:`ConfigError`."""
    table = _NESTED if nested is None else nested
    if not isinstance(data, dict):
        raise ConfigError(f"{where} must be a mapping of field names, got {type(data).__name__}")
    names = {f.name for f in fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ConfigError(f"unknown {where} field(s) {unknown}; known fields: {sorted(names)}")
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        sub = table.get((cls.__name__, key))
        if sub is not None:
            kwargs[key] = _build(sub, value, f"{where}.{key}", table)
        elif isinstance(value, list):
            kwargs[key] = tuple(value)
        else:
            kwargs[key] = value
    try:
        return cls(**kwargs)
    except ParameterError as exc:
        raise ConfigError(f"invalid {where}: {exc}") from None
    except TypeError as exc:  # e.g. an unorderable value type in a check
        raise ConfigError(f"invalid {where}: {exc}") from None
