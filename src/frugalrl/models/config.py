"""Hyperparameters of learned dynamics models (thesis §4.3, Table 4.2; SPEC §6).

Frozen dataclasses with a docstring per field, each field's rule stated by its annotated type
(:mod:`frugalrl.config`) and checked on construction (:func:`frugalrl.config.check_fields`):

- :class:`TrainSettings`: learning rate, batch size and epochs of one model's Adam training.
- :class:`NetworkConfig`: the shared branched-MLP shape of Fig. 4.2.
- :class:`TransitionModelConfig`: the target transition model ``T̂_T`` of (4.30).

The GAAN settings that build on them (:class:`frugalrl.transfer.GAANConfig`) live in
:mod:`frugalrl.transfer.config`.

Every default is the thesis's (Table 4.2); the optimizer is Adam throughout (the thesis states
learning rates but not the optimizer; Adam with PyTorch's default β = (0.9, 0.999), ε = 1e-8 is
what such rates are usually tuned for). Change a value with :func:`dataclasses.replace`.
``to_dict``/``from_dict`` give a JSON-able form; ``from_dict`` reads it with
:func:`frugalrl.config.validate` and refuses unknown fields.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Literal, TypeVar

from frugalrl._io import to_jsonable
from frugalrl.config import (
    Count,
    Epochs,
    LearningRate,
    TorchDevice,
    Width,
    check_fields,
    check_file_types,
    validate,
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
        check_fields(self)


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
        for name in ("branch_hidden", "trunk_hidden"):
            widths = getattr(self, name)
            if isinstance(widths, list):
                object.__setattr__(self, name, tuple(widths))
        check_fields(self)
        if not self.branch_hidden:
            raise ParameterError("branch_hidden needs at least one layer")

    def to_dict(self) -> dict[str, Any]:
        """JSON-able dict (tuples become lists)."""
        out: dict[str, Any] = to_jsonable(asdict(self))
        return out

    @classmethod
    def from_dict(cls, data: Any) -> NetworkConfig:
        """Inverse of :meth:`to_dict`; unknown fields raise :class:`ConfigError`."""
        return _from_dict(cls, data)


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
        check_fields(self)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able nested dict (tuples become lists)."""
        out: dict[str, Any] = to_jsonable(asdict(self))
        return out

    @classmethod
    def from_dict(cls, data: Any) -> TransitionModelConfig:
        """Inverse of :meth:`to_dict`; missing fields take defaults, unknown ones raise
        :class:`ConfigError`."""
        return _from_dict(cls, data)


C = TypeVar("C")


def _from_dict(cls: type[C], data: Any) -> C:
    """The config ``cls`` read back from its :meth:`to_dict` form (a saved ``meta.json``), by
    :func:`frugalrl.config.validate`: missing fields take their defaults, nested dicts build
    the nested configs, lists become tuples, and sizes are not bounded (``allow_large``: a saved
    config loads whatever its sizes). Values are checked as typed values first
    (:func:`frugalrl.config.check_file_types`): ``"3"`` for an integer or ``1`` for true/false
    is refused, not converted.

    A ``device`` this machine does not have (a model trained on a GPU) reads back as ``"cpu"``.

    Raises:
        ConfigError: ``data`` is not a mapping, has an unknown field, or a value of the wrong
            type or outside its range; the one-line message names the field.
    """
    if isinstance(data, dict):
        check_file_types(cls, data)
        data = _on_this_machine(data)
    return validate(cls, data, allow_large=True)


def _on_this_machine(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` with every ``device`` this machine does not have read back as ``"cpu"``: a saved
    config's device is where it was trained, and loading (weights mapped to the CPU) needs none
    of it, so a model trained on a GPU loads on a CPU-only machine. A value that is not a torch
    device at all is left for the validation to refuse."""
    from frugalrl.config import _check_device

    out: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            value = _on_this_machine(value)
        elif key == "device" and isinstance(value, str):
            try:
                _check_device(value)
            except ValueError as exc:
                if "is not available" in str(exc):
                    value = "cpu"
        out[key] = value
    return out
