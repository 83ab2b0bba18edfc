"""Saving and loading transfer models (SPEC §6, §10): mappings and transition models.

The bundle format and its checks are :mod:`frugalrl.models.bundles`, shared with the
target-model bundles of :mod:`frugalrl.models` (:func:`save_predictor` /
:func:`load_predictor`, re-exported here for existing scripts).

Each model is a directory with two files:

- ``weights.pt``: the ``state_dict``, written by ``torch.save`` to memory and then atomically
  (:func:`frugalrl._io.atomic_write_bytes`), read back with ``torch.load(weights_only=True)``
  (no pickle code execution);
- ``meta.json``: format name, format version, dimensions, network shape / config, torch version,
  the SHA-256 of ``weights.pt`` and (``meta_sha256``) the SHA-256 of its own content: the
  canonical JSON (sorted keys, no spaces) of every other field. It is written last, so a save
  interrupted between the two files is caught on load by the checksum instead of loading a
  mismatched pair, and an edited or damaged ``meta.json`` (a normalizer scaled by 10, a flipped
  ``predict_delta``) is refused instead of silently changing the predictions.

Both files are read with a size limit (:func:`frugalrl._io.read_bounded`: a symlink to
``/dev/zero``, a FIFO or a folder is refused before a byte is read), and every value is checked
on load: dimensions and widths are positive integers and the network they describe is no larger
than the tensors ``weights.pt`` holds (checked on torch's ``meta`` device, before anything is
allocated), weights and normalizers are finite with positive scales and the right lengths, flags
are booleans, and a bundle's model class matches its core.

Every problem on load (missing or unreadable files, a different format or version, a truncated or
corrupt weights file, an altered ``meta.json``, dimensions other than the caller expects) raises
:class:`~frugalrl.errors.DataFormatError` naming the file and what to do. Bundles of format
version 1 (written before ``meta.json`` was checksummed) are refused with that explanation: their
metadata cannot be verified, so the model has to be saved again.
"""

from __future__ import annotations

from pathlib import Path

from frugalrl.errors import DataFormatError, FrugalError, ParameterError
from frugalrl.models.bundles import (
    FORMAT_VERSION,
    MAPPING_FORMAT,
    META_FILE,
    TRANSITION_FORMAT,
    PathLike,
    _build_fitting,
    _dims,
    _expect,
    _load,
    _load_state,
    _model_dims,
    _save,
)
from frugalrl.models.config import NetworkConfig
from frugalrl.models.networks import (
    TransitionModel,
    TripletDims,
)
from frugalrl.models.target_models import load_predictor, save_predictor
from frugalrl.transfer.config import GAANConfig
from frugalrl.transfer.mapping import Mapping
from frugalrl.transfer.models import TripletAutoencoder

__all__ = [
    "FORMAT_VERSION",
    "load_mapping",
    "load_predictor",
    "load_transition_model",
    "save_mapping",
    "save_predictor",
    "save_transition_model",
]


def save_mapping(path: PathLike, mapping: Mapping) -> Path:
    """Save a :class:`Mapping` (encoder, decoder, dims, config) to the directory ``path``."""
    if not isinstance(mapping, Mapping):
        raise ParameterError(f"mapping must be a Mapping, got {type(mapping).__name__}")
    meta = {
        "format": MAPPING_FORMAT,
        "source_dims": mapping.source_dims.to_dict(),
        "target_dims": mapping.target_dims.to_dict(),
        "config": mapping.config.to_dict(),
    }
    return _save(path, mapping.autoencoder.state_dict(), meta)


def load_mapping(
    path: PathLike,
    *,
    source_dims: TripletDims | None = None,
    target_dims: TripletDims | None = None,
) -> Mapping:
    """Load a mapping saved by :func:`save_mapping`; pass the dims you expect to have them
    checked (a mismatch raises :class:`DataFormatError`)."""
    directory = Path(path)
    meta, state = _load(directory, MAPPING_FORMAT)
    src, tgt = _dims(meta, "source_dims", directory), _dims(meta, "target_dims", directory)
    _expect("source", src, source_dims, directory)
    _expect("target", tgt, target_dims, directory)
    try:
        config = GAANConfig.from_dict(meta.get("config", {}))
    except FrugalError as exc:
        raise DataFormatError(f"{directory / META_FILE} has an invalid config: {exc}") from None
    autoencoder = _build_fitting(
        lambda: TripletAutoencoder(src, tgt, network=config.network), state, directory, "mapping"
    )
    _load_state(autoencoder, state, directory)
    return Mapping(autoencoder, config)


def save_transition_model(path: PathLike, model: TransitionModel) -> Path:
    """Save a :class:`TransitionModel` (weights, dims, network, ``predict_delta``) to ``path``."""
    if not isinstance(model, TransitionModel):
        raise ParameterError(f"model must be a TransitionModel, got {type(model).__name__}")
    meta = {
        "format": TRANSITION_FORMAT,
        "dims": model.dims.to_dict(),
        "network": model.network.to_dict(),
        "predict_delta": model.predict_delta,
    }
    return _save(path, model.state_dict(), meta)


def load_transition_model(
    path: PathLike, *, obs_dim: int | None = None, act_dim: int | None = None
) -> TransitionModel:
    """Load a model saved by :func:`save_transition_model` (in eval mode); a given ``obs_dim`` /
    ``act_dim`` other than the saved one raises :class:`DataFormatError`."""
    directory = Path(path)
    meta, state = _load(directory, TRANSITION_FORMAT)
    dims = _model_dims(meta, directory, obs_dim, act_dim)
    try:
        network = NetworkConfig.from_dict(meta.get("network", {}))
    except FrugalError as exc:
        raise DataFormatError(f"{directory / META_FILE} has an invalid network: {exc}") from None
    predict_delta = meta.get("predict_delta")
    if not isinstance(predict_delta, bool):
        raise DataFormatError(f"{directory / META_FILE} has no boolean 'predict_delta'")
    model = _build_fitting(
        lambda: TransitionModel(
            dims.obs_dim, dims.act_dim, network=network, predict_delta=predict_delta
        ),
        state,
        directory,
        "transition model",
    )
    _load_state(model, state, directory)
    return model.eval()
