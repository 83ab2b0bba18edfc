"""Saving and loading transfer models (SPEC §6, §10): mappings and transition models.

The bundle format and its checks are :mod:`frugalrl.models.bundles`, shared with the
target-model bundles of :mod:`frugalrl.models` (:func:`save_predictor` /
:func:`load_predictor`, re-exported here for existing scripts).

Each model is a directory of ``weights.pt`` and a checksummed ``meta.json``, read with size
limits and value checks; :mod:`frugalrl.models.bundles` describes the format, its checks and the
:class:`~frugalrl.errors.DataFormatError` every problem on load raises.
"""

from __future__ import annotations

from pathlib import Path

from frugalrl.errors import DataFormatError, FrugalError, ParameterError
from frugalrl.models.bundles import (
    FORMAT_VERSION,
    MAPPING_FORMAT,
    META_FILE,
    STRUCTURED_MAPPING_FORMAT,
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
from frugalrl.transfer.structured import (
    InterTaskMaps,
    StructuredMapping,
    map_from_spec,
    map_spec,
)

__all__ = [
    "FORMAT_VERSION",
    "load_mapping",
    "load_predictor",
    "load_structured_mapping",
    "load_transition_model",
    "save_mapping",
    "save_predictor",
    "save_structured_mapping",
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


_MAP_NAMES = ("state", "action", "state_inverse", "action_inverse")


def save_structured_mapping(path: PathLike, mapping: StructuredMapping) -> Path:
    """Save a :class:`~frugalrl.transfer.structured.StructuredMapping` (the structured or GW
    mapping of ``frugalrl transfer --method structured|gw``: ``χ_S``, ``χ_A`` and their
    inverses, with their architecture and the two domains' dims) to the directory ``path``,
    checksummed like every frugalrl bundle."""
    if not isinstance(mapping, StructuredMapping):
        raise ParameterError(f"mapping must be a StructuredMapping, got {type(mapping).__name__}")
    maps = mapping.maps
    meta = {
        "format": STRUCTURED_MAPPING_FORMAT,
        "source_dims": maps.source.to_dict(),
        "target_dims": maps.target.to_dict(),
        "maps": {name: map_spec(getattr(maps, name)) for name in _MAP_NAMES},
    }
    return _save(path, maps.state_dict(), meta)


def load_structured_mapping(
    path: PathLike,
    *,
    source_dims: TripletDims | None = None,
    target_dims: TripletDims | None = None,
) -> StructuredMapping:
    """Load a mapping saved by :func:`save_structured_mapping` (weights only, never pickled
    objects); pass the dims you expect to have them checked.

    Raises:
        DataFormatError: not such a bundle, a checksum or architecture that does not match, or
            other dims than expected.
    """
    directory = Path(path)
    meta, state = _load(directory, STRUCTURED_MAPPING_FORMAT)
    src, tgt = _dims(meta, "source_dims", directory), _dims(meta, "target_dims", directory)
    _expect("source", src, source_dims, directory)
    _expect("target", tgt, target_dims, directory)
    specs = meta.get("maps")
    if not isinstance(specs, dict) or set(specs) != set(_MAP_NAMES):
        raise DataFormatError(f"{directory / META_FILE} has no valid 'maps' table")

    def build() -> InterTaskMaps:
        parts = [map_from_spec(specs[name]) for name in _MAP_NAMES]
        return InterTaskMaps(src, tgt, *parts)

    maps = _build_fitting(build, state, directory, "structured mapping")
    _load_state(maps, state, directory)
    return StructuredMapping(maps)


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
