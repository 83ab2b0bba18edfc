"""Saving and loading transfer models (SPEC §6, §10): mappings and transition models.

Each model is a directory with two files:

- ``weights.pt``: the ``state_dict``, written by ``torch.save`` to memory and then atomically
  (:func:`frugalrl._io.atomic_write_bytes`), read back with ``torch.load(weights_only=True)``
  (no pickle code execution);
- ``meta.json``: format name, format version, dimensions, network shape / config, torch version
  and the SHA-256 of ``weights.pt``. It is written last, so a save interrupted between the two
  files is caught on load by the checksum instead of loading a mismatched pair.

Every problem on load (missing or unreadable files, a different format or version, a truncated or
corrupt weights file, dimensions other than the caller expects) raises
:class:`~frugalrl.errors.DataFormatError` naming the file and what to do.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
from pathlib import Path
from typing import Any

import torch

from frugalrl._io import atomic_write_bytes, atomic_write_json
from frugalrl.errors import DataFormatError, FrugalError, ParameterError
from frugalrl.transfer.config import GAANConfig, NetworkConfig
from frugalrl.transfer.mapping import Mapping
from frugalrl.transfer.models import TransitionModel, TripletAutoencoder, TripletDims

__all__ = [
    "FORMAT_VERSION",
    "load_mapping",
    "load_transition_model",
    "save_mapping",
    "save_transition_model",
]

FORMAT_VERSION = 1
"""Version of the on-disk layout written by this module."""
MAPPING_FORMAT = "frugalrl.transfer.mapping"
TRANSITION_FORMAT = "frugalrl.transfer.transition_model"
WEIGHTS_FILE = "weights.pt"
META_FILE = "meta.json"

PathLike = str | os.PathLike[str]


def _save(path: PathLike, state_dict: dict[str, torch.Tensor], meta: dict[str, Any]) -> Path:
    directory = Path(path)
    if directory.exists() and not directory.is_dir():
        raise ParameterError(f"{directory} exists and is not a directory; choose another path")
    buf = io.BytesIO()
    torch.save({k: v.detach().cpu() for k, v in state_dict.items()}, buf)
    data = buf.getvalue()
    meta = {
        **meta,
        "version": FORMAT_VERSION,
        "torch_version": torch.__version__,
        "weights_file": WEIGHTS_FILE,
        "weights_sha256": hashlib.sha256(data).hexdigest(),
    }
    atomic_write_bytes(directory / WEIGHTS_FILE, data)
    atomic_write_json(directory / META_FILE, meta)
    return directory


def _load(path: PathLike, fmt: str) -> tuple[dict[str, Any], dict[str, torch.Tensor]]:
    directory = Path(path)
    meta_path = directory / META_FILE
    if not meta_path.is_file():
        raise DataFormatError(
            f"{directory} is not a saved {fmt} (no {META_FILE}); save one with "
            f"{'save_mapping' if fmt == MAPPING_FORMAT else 'save_transition_model'}"
        )
    try:
        meta = json.loads(meta_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DataFormatError(f"{meta_path} is unreadable or not valid JSON: {exc}") from None
    if not isinstance(meta, dict) or meta.get("format") != fmt:
        found = meta.get("format") if isinstance(meta, dict) else None
        raise DataFormatError(f"{directory} holds format {found!r}, expected {fmt!r}")
    version = meta.get("version")
    if version != FORMAT_VERSION:
        raise DataFormatError(
            f"{directory} has format version {version!r}; this frugalrl reads version "
            f"{FORMAT_VERSION}. Re-save it with a matching frugalrl version"
        )
    weights_path = directory / WEIGHTS_FILE
    try:
        data = weights_path.read_bytes()
    except OSError as exc:
        raise DataFormatError(f"cannot read {weights_path}: {exc}") from None
    if hashlib.sha256(data).hexdigest() != meta.get("weights_sha256"):
        raise DataFormatError(
            f"{weights_path} is corrupt or truncated (its checksum differs from {META_FILE}); "
            "save the model again"
        )
    try:
        state = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for bad archives
        raise DataFormatError(f"{weights_path} is not a readable torch checkpoint: {exc}") from None
    if not isinstance(state, dict) or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items()
    ):
        raise DataFormatError(f"{weights_path} does not hold a state_dict of tensors")
    return meta, state


def _dims(meta: dict[str, Any], key: str, where: Path) -> TripletDims:
    try:
        raw = meta[key]
        return TripletDims(int(raw["obs_dim"]), int(raw["act_dim"]))
    except (KeyError, TypeError, ValueError, FrugalError) as exc:
        raise DataFormatError(f"{where / META_FILE} has no valid {key!r}: {exc}") from None


def _load_state(module: torch.nn.Module, state: dict[str, torch.Tensor], where: Path) -> None:
    try:
        module.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise DataFormatError(
            f"the weights in {where / WEIGHTS_FILE} do not fit the network described in "
            f"{META_FILE}: {exc}"
        ) from None


def _expect(kind: str, got: TripletDims, want: TripletDims | None, where: Path) -> None:
    if want is not None and got != want:
        raise DataFormatError(
            f"{where} holds a model for {kind} obs_dim={got.obs_dim}, act_dim={got.act_dim}, "
            f"but obs_dim={want.obs_dim}, act_dim={want.act_dim} was expected; load the model "
            "trained for these domains"
        )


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
    autoencoder = TripletAutoencoder(src, tgt, network=config.network)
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
    dims = _dims(meta, "dims", directory)
    want = TripletDims(
        dims.obs_dim if obs_dim is None else obs_dim, dims.act_dim if act_dim is None else act_dim
    )
    _expect("state/action", dims, want, directory)
    try:
        network = NetworkConfig.from_dict(meta.get("network", {}))
    except FrugalError as exc:
        raise DataFormatError(f"{directory / META_FILE} has an invalid network: {exc}") from None
    predict_delta = meta.get("predict_delta")
    if not isinstance(predict_delta, bool):
        raise DataFormatError(f"{directory / META_FILE} has no boolean 'predict_delta'")
    model = TransitionModel(
        dims.obs_dim, dims.act_dim, network=network, predict_delta=predict_delta
    )
    _load_state(model, state, directory)
    return model.eval()
