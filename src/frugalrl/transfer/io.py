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

import numpy as np
import torch

from frugalrl._io import atomic_write_bytes, atomic_write_json, to_jsonable
from frugalrl.errors import DataFormatError, FrugalError, NonFiniteError, ParameterError
from frugalrl.transfer.config import GAANConfig, NetworkConfig
from frugalrl.transfer.mapping import Mapping
from frugalrl.transfer.models import TransitionModel, TripletAutoencoder, TripletDims

__all__ = [
    "FORMAT_VERSION",
    "load_mapping",
    "load_predictor",
    "load_transition_model",
    "save_mapping",
    "save_predictor",
    "save_transition_model",
]

FORMAT_VERSION = 1
"""Version of the on-disk layout written by this module."""
MAPPING_FORMAT = "frugalrl.transfer.mapping"
TRANSITION_FORMAT = "frugalrl.transfer.transition_model"
PREDICTOR_FORMAT = "frugalrl.transfer.predictor"
_SAVERS = {
    MAPPING_FORMAT: "save_mapping",
    TRANSITION_FORMAT: "save_transition_model",
    PREDICTOR_FORMAT: "save_predictor",
}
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
            f"{_SAVERS.get(fmt, 'frugalrl')}"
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
    bad = [
        k for k, v in state.items() if v.is_floating_point() and not bool(torch.isfinite(v).all())
    ]
    if bad:
        raise DataFormatError(
            f"{weights_path} holds NaN or infinite weights ({', '.join(sorted(bad)[:3])}); "
            "the model diverged or the file was altered: retrain and save it again"
        )
    return meta, state


def _int_field(value: object, name: str, where: Path) -> int:
    """A positive integer from JSON: 2.7, "2", true or 0 are refused, never rounded."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise DataFormatError(
            f"{where / META_FILE}: {name} must be a positive integer, got {value!r}; the file "
            "is damaged or was not written by frugalrl"
        )
    return value


def _dims(meta: dict[str, Any], key: str, where: Path) -> TripletDims:
    try:
        raw = meta[key]
        return TripletDims(
            _int_field(raw["obs_dim"], f"{key}.obs_dim", where),
            _int_field(raw["act_dim"], f"{key}.act_dim", where),
        )
    except DataFormatError:
        raise
    except (KeyError, TypeError, ValueError, FrugalError) as exc:
        raise DataFormatError(f"{where / META_FILE} has no valid {key!r}: {exc}") from None


def _load_state(module: torch.nn.Module, state: dict[str, torch.Tensor], where: Path) -> None:
    try:
        module.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        raise DataFormatError(
            f"the weights in {where / WEIGHTS_FILE} do not fit the network described in "
            f"{META_FILE}: {' '.join(str(exc).split())}"
        ) from None


def _expect(kind: str, got: TripletDims, want: TripletDims | None, where: Path) -> None:
    if want is not None and got != want:
        raise DataFormatError(
            f"{where} holds a model for {kind} obs_dim={got.obs_dim}, act_dim={got.act_dim}, "
            f"but obs_dim={want.obs_dim}, act_dim={want.act_dim} was expected; load the model "
            "trained for these domains"
        )


def _model_dims(
    meta: dict[str, Any], directory: Path, obs_dim: int | None, act_dim: int | None
) -> TripletDims:
    """The saved ``dims`` of a one-domain model, checked against any given ``obs_dim`` /
    ``act_dim``."""
    dims = _dims(meta, "dims", directory)
    want = TripletDims(
        dims.obs_dim if obs_dim is None else obs_dim, dims.act_dim if act_dim is None else act_dim
    )
    _expect("state/action", dims, want, directory)
    return dims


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
    dims = _model_dims(meta, directory, obs_dim, act_dim)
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


# --------------------------------------------------------------------------------------------
# target-model bundles (frugalrl.transfer.target_models)


def _core_state(core: Any, prefix: str, state: dict[str, torch.Tensor]) -> dict[str, Any]:
    """Add ``core``'s tensors to ``state`` under ``prefix``; return its JSON description."""
    from frugalrl.transfer.predictors import LinearPredictor, PersistencePredictor
    from frugalrl.transfer.target_models import EnsembleCore, ResidualCore

    if isinstance(core, PersistencePredictor):
        return {"type": "persistence"}
    if isinstance(core, LinearPredictor):
        state[prefix + "weights"] = torch.from_numpy(core.weights.copy())
        return {"type": "linear", "obs_dim": core.obs_dim, "act_dim": core.act_dim}
    if isinstance(core, TransitionModel):
        for k, v in core.state_dict().items():
            state[prefix + k] = v.detach().cpu()
        return {
            "type": "mlp",
            "dims": core.dims.to_dict(),
            "network": core.network.to_dict(),
            "predict_delta": core.predict_delta,
        }
    if isinstance(core, ResidualCore):
        state[prefix + "scale"] = torch.from_numpy(np.asarray(core.scale, dtype=np.float64).copy())
        return {
            "type": "residual",
            "linear": _core_state(core.linear, prefix + "linear.", state),
            "net": _core_state(core.net, prefix + "net.", state),
        }
    if isinstance(core, EnsembleCore):
        return {
            "type": "ensemble",
            "members": [
                _core_state(m, f"{prefix}members.{i}.", state) for i, m in enumerate(core.members)
            ],
        }
    raise ParameterError(
        f"cannot save a model core of type {type(core).__name__}; fit it with fit_predictor"
    )


class _StateReader:
    """Takes tensors out of a loaded state_dict by prefix and remembers which were used."""

    def __init__(self, state: dict[str, torch.Tensor], where: Path) -> None:
        self.state = state
        self.where = where
        self.used: set[str] = set()

    def take(self, key: str) -> torch.Tensor:
        if key not in self.state:
            raise DataFormatError(f"{self.where / WEIGHTS_FILE} lacks the tensor {key!r}")
        self.used.add(key)
        return self.state[key]

    def prefixed(self, prefix: str) -> dict[str, torch.Tensor]:
        out = {k[len(prefix) :]: v for k, v in self.state.items() if k.startswith(prefix)}
        self.used.update(prefix + k for k in out)
        return out


def _core_from(desc: Any, prefix: str, reader: _StateReader) -> Any:
    from frugalrl.transfer.predictors import LinearPredictor, PersistencePredictor
    from frugalrl.transfer.target_models import EnsembleCore, ResidualCore

    where = reader.where
    if not isinstance(desc, dict):
        raise DataFormatError(f"{where / META_FILE}: a model core description must be a dict")
    kind = desc.get("type")
    if kind == "persistence":
        return PersistencePredictor()
    if kind == "linear":
        obs_dim = _int_field(desc.get("obs_dim"), "obs_dim", where)
        act_dim = _int_field(desc.get("act_dim"), "act_dim", where)
        w = reader.take(prefix + "weights").double().numpy()
        try:
            return LinearPredictor(np.asarray(w, dtype=np.float64), obs_dim, act_dim)
        except FrugalError as exc:
            raise DataFormatError(f"{where}: invalid linear weights: {exc}") from None
    if kind == "mlp":
        dims = _dims(desc, "dims", where)
        try:
            network = NetworkConfig.from_dict(desc.get("network", {}))
        except FrugalError as exc:
            raise DataFormatError(f"{where / META_FILE} has an invalid network: {exc}") from None
        delta = desc.get("predict_delta")
        if not isinstance(delta, bool):
            raise DataFormatError(f"{where / META_FILE} has no boolean 'predict_delta'")
        model = TransitionModel(dims.obs_dim, dims.act_dim, network=network, predict_delta=delta)
        _load_state(model, reader.prefixed(prefix), where)
        return model.eval()
    if kind == "residual":
        linear = _core_from(desc.get("linear"), prefix + "linear.", reader)
        net = _core_from(desc.get("net"), prefix + "net.", reader)
        scale = reader.take(prefix + "scale").double().numpy()
        if not isinstance(linear, LinearPredictor) or not isinstance(net, TransitionModel):
            raise DataFormatError(f"{where / META_FILE}: malformed residual model")
        if scale.shape != (linear.obs_dim,):
            raise DataFormatError(f"{where}: the residual scale has shape {scale.shape}")
        return ResidualCore(linear, net, np.asarray(scale, dtype=np.float64))
    if kind == "ensemble":
        members = desc.get("members")
        if not isinstance(members, list) or len(members) < 2:
            raise DataFormatError(f"{where / META_FILE}: an ensemble needs >= 2 members")
        return EnsembleCore(
            tuple(_core_from(m, f"{prefix}members.{i}.", reader) for i, m in enumerate(members))
        )
    raise DataFormatError(f"{where / META_FILE}: unknown model core type {kind!r}")


def save_predictor(path: PathLike, model: Any) -> Path:
    """Save a :class:`~frugalrl.transfer.TargetModel` as one self-contained bundle directory:
    ``weights.pt`` (every tensor, one state_dict) and ``meta.json`` (format and version, model
    class and hyperparameters, dims, normalizer, action encoding, prediction target, the
    SHA-256 of the weights). NaN or infinite weights are refused."""
    from frugalrl.transfer.target_models import TargetModel

    if not isinstance(model, TargetModel):
        raise ParameterError(
            f"model must be a TargetModel (from fit_predictor), got {type(model).__name__}"
        )
    state: dict[str, torch.Tensor] = {}
    core = _core_state(model.core, "core.", state)
    if any(v.is_floating_point() and not bool(torch.isfinite(v).all()) for v in state.values()):
        raise NonFiniteError("the model has NaN or infinite weights; retrain it before saving")
    meta = {
        "format": PREDICTOR_FORMAT,
        "spec": model.spec.to_dict(),
        "label": model.spec.label,
        "prediction_target": model.prediction_target,
        "dims": {"obs_dim": model.obs_dim, "act_dim": model.act_dim},
        "normalizer": None if model.normalizer is None else model.normalizer.to_dict(),
        "action_encoding": model.action_encoding.to_dict(),
        "core": core,
        "info": to_jsonable(dict(model.info)),
    }
    return _save(path, state, meta)


def load_predictor(
    path: PathLike, *, obs_dim: int | None = None, act_dim: int | None = None
) -> Any:
    """Load a bundle written by :func:`save_predictor` as a :class:`~frugalrl.transfer.
    TargetModel` (predicting in the env's units with its own normalizer). Anything wrong —
    missing files, a checksum mismatch, non-integer dims (``2.7``), NaN weights, a malformed
    normalizer, dims other than the given ``obs_dim`` / ``act_dim`` — raises
    :class:`DataFormatError`."""
    from frugalrl.data.normalize import TripletNormalizer
    from frugalrl.transfer.target_models import ActionEncoding, PredictorSpec, TargetModel

    directory = Path(path)
    meta, state = _load(directory, PREDICTOR_FORMAT)
    dims = _model_dims(meta, directory, obs_dim, act_dim)
    try:
        spec = PredictorSpec.from_dict(meta.get("spec"))
        encoding = ActionEncoding.from_dict(meta.get("action_encoding"))
        raw_norm = meta.get("normalizer")
        normalizer = None if raw_norm is None else TripletNormalizer.from_dict(raw_norm)
    except FrugalError as exc:
        raise DataFormatError(f"{directory / META_FILE} is invalid: {exc}") from None
    reader = _StateReader(state, directory)
    core = _core_from(meta.get("core"), "core.", reader)
    unused = sorted(set(state) - reader.used)
    if unused:
        raise DataFormatError(
            f"{directory / WEIGHTS_FILE} holds tensors the model does not use ({unused[:3]})"
        )
    info = meta.get("info", {})
    try:
        return TargetModel(
            spec,
            core,
            dims.obs_dim,
            dims.act_dim,
            normalizer,
            encoding,
            info if isinstance(info, dict) else {},
        )
    except FrugalError as exc:
        raise DataFormatError(f"{directory} holds an inconsistent model: {exc}") from None
