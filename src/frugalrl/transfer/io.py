"""Saving and loading transfer models (SPEC §6, §10): mappings and transition models.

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

import hashlib
import io
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
import torch

from frugalrl._io import (
    MAX_WEIGHTS_BYTES,
    atomic_write_bytes,
    atomic_write_json,
    read_bounded,
    to_jsonable,
)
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

FORMAT_VERSION = 2
"""Version of the on-disk layout written by this module (2: ``meta.json`` carries the SHA-256
of its own content, ``meta_sha256``)."""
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
META_DIGEST = "meta_sha256"
"""Field of ``meta.json`` holding the SHA-256 of the canonical JSON of its other fields."""
META_MAX_BYTES = 16 * 2**20
"""Size limit of a ``meta.json`` (a real one is a few KiB)."""
WEIGHTS_MAX_BYTES = MAX_WEIGHTS_BYTES
"""Size limit of a ``weights.pt``."""
MAX_ONEHOT_ACTIONS = 4096
"""Largest number of discrete actions a loaded bundle may one-hot encode."""

PathLike = str | os.PathLike[str]
_M = TypeVar("_M", bound=torch.nn.Module)


def _canonical_json(value: Any) -> bytes:
    """The canonical JSON text of ``value``: sorted keys, no spaces, UTF-8, NaN/inf refused."""
    return json.dumps(
        value, sort_keys=True, separators=(",", ":"), ensure_ascii=False, allow_nan=False
    ).encode("utf-8")


def _meta_digest(meta: dict[str, Any]) -> str:
    """SHA-256 of the canonical JSON of ``meta`` without its :data:`META_DIGEST` field."""
    return hashlib.sha256(
        _canonical_json({k: v for k, v in meta.items() if k != META_DIGEST})
    ).hexdigest()


def _refuse_constant(name: str) -> Any:
    """``json.loads`` hook: NaN and Infinity are not JSON, and frugalrl never writes them."""
    raise ValueError(f"{name} is not a valid JSON value")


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
    # The digest is taken over the metadata as the loader will parse it back.
    meta = json.loads(json.dumps(meta, allow_nan=False))
    meta[META_DIGEST] = _meta_digest(meta)
    atomic_write_bytes(directory / WEIGHTS_FILE, data)
    atomic_write_json(directory / META_FILE, meta)
    return directory


def _read_meta(directory: Path, fmt: str) -> dict[str, Any]:
    """The checked ``meta.json`` of a bundle of format ``fmt``: bounded read, valid JSON, the
    right format and version, and a content checksum that matches."""
    meta_path = directory / META_FILE
    if not meta_path.exists():
        raise DataFormatError(
            f"{directory} is not a saved {fmt} (no {META_FILE}); save one with "
            f"{_SAVERS.get(fmt, 'frugalrl')}"
        )
    raw = read_bounded(meta_path, max_bytes=META_MAX_BYTES, what="bundle metadata")
    try:
        meta = json.loads(raw.decode("utf-8"), parse_constant=_refuse_constant)
    except (UnicodeDecodeError, ValueError, RecursionError) as exc:
        reason = str(exc).splitlines()[0] if str(exc) else "it is nested too deeply"
        raise DataFormatError(f"{meta_path} is unreadable or not valid JSON: {reason}") from None
    if not isinstance(meta, dict) or meta.get("format") != fmt:
        found = meta.get("format") if isinstance(meta, dict) else None
        raise DataFormatError(f"{directory} holds format {found!r}, expected {fmt!r}")
    version = meta.get("version")
    if version == 1:
        raise DataFormatError(
            f"{directory} was saved by an older frugalrl (format version 1, whose {META_FILE} "
            f"is not covered by a checksum, so it cannot be verified); this frugalrl reads "
            f"version {FORMAT_VERSION}: fit the model again and save it with this frugalrl"
        )
    if version != FORMAT_VERSION:
        raise DataFormatError(
            f"{directory} has format version {version!r}; this frugalrl reads version "
            f"{FORMAT_VERSION}. Re-save it with a matching frugalrl version"
        )
    try:
        expected = _meta_digest(meta)
    except (ValueError, TypeError, RecursionError):
        expected = None  # e.g. a number too large for a float (1e999 parses as inf)
    if expected is None or meta.get(META_DIGEST) != expected:
        raise DataFormatError(
            f"{meta_path} was altered or damaged after it was saved (its content does not match "
            f"its {META_DIGEST} checksum); save the model again"
        )
    if meta.get("weights_file") != WEIGHTS_FILE:
        raise DataFormatError(f"{meta_path} names weights file {meta.get('weights_file')!r}")
    return meta


def _read_state(weights_path: Path, expected_sha256: object) -> dict[str, torch.Tensor]:
    """The state_dict in ``weights_path``: bounded read, matching checksum, tensors only, no
    more values than the file's size can hold (no expanded or overlapping views), finite."""
    data = read_bounded(weights_path, max_bytes=WEIGHTS_MAX_BYTES, what="weights file")
    if hashlib.sha256(data).hexdigest() != expected_sha256:
        raise DataFormatError(
            f"{weights_path} is corrupt or truncated (its checksum differs from {META_FILE}); "
            "save the model again"
        )
    try:
        state = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for bad archives
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DataFormatError(
            f"{weights_path} is not a readable torch checkpoint: {first}"
        ) from None
    if not isinstance(state, dict) or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in state.items()
    ):
        raise DataFormatError(f"{weights_path} does not hold a state_dict of tensors")
    if sum(v.numel() for v in state.values()) > len(data):
        raise DataFormatError(
            f"{weights_path} holds tensors with more values than its {len(data)} bytes can "
            "store (expanded or overlapping views): it was not written by frugalrl"
        )
    bad = [
        k for k, v in state.items() if v.is_floating_point() and not bool(torch.isfinite(v).all())
    ]
    if bad:
        raise DataFormatError(
            f"{weights_path} holds NaN or infinite weights ({', '.join(sorted(bad)[:3])}); "
            "the model diverged or the file was altered: retrain and save it again"
        )
    return state


def _load(path: PathLike, fmt: str) -> tuple[dict[str, Any], dict[str, torch.Tensor]]:
    """The checked metadata and state_dict of the bundle directory ``path``."""
    directory = Path(path)
    meta = _read_meta(directory, fmt)
    return meta, _read_state(directory / WEIGHTS_FILE, meta.get("weights_sha256"))


def _build_fitting(
    build: Callable[[], _M], state: dict[str, torch.Tensor], where: Path, what: str
) -> _M:
    """``build()``, once the network it describes is known (from a build on torch's ``meta``
    device, which allocates nothing) to be no larger than the tensors of ``state``: a
    ``meta.json`` claiming huge dimensions or widths cannot make loading allocate memory."""
    try:
        with torch.device("meta"):
            probe = build()
        need = sum(t.numel() for t in probe.state_dict().values())
    except (FrugalError, RuntimeError, ValueError, TypeError, OverflowError) as exc:
        raise DataFormatError(
            f"{where / META_FILE} describes an invalid {what}: {' '.join(str(exc).split())}"
        ) from None
    have = sum(t.numel() for t in state.values())
    if need > have:
        raise DataFormatError(
            f"{where / META_FILE} describes a {what} of {need} values but {where / WEIGHTS_FILE} "
            f"holds {have}: the files do not belong together, or {META_FILE} was altered"
        )
    return build()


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
        tensors = reader.prefixed(prefix)
        model = _build_fitting(
            lambda: TransitionModel(
                dims.obs_dim, dims.act_dim, network=network, predict_delta=delta
            ),
            tensors,
            where,
            "network",
        )
        _load_state(model, tensors, where)
        return model.eval()
    if kind == "residual":
        linear = _core_from(desc.get("linear"), prefix + "linear.", reader)
        net = _core_from(desc.get("net"), prefix + "net.", reader)
        scale = reader.take(prefix + "scale").double().numpy()
        if not isinstance(linear, LinearPredictor) or not isinstance(net, TransitionModel):
            raise DataFormatError(f"{where / META_FILE}: malformed residual model")
        if scale.shape != (linear.obs_dim,):
            raise DataFormatError(f"{where}: the residual scale has shape {scale.shape}")
        if np.any(scale < 0):
            raise DataFormatError(f"{where / WEIGHTS_FILE}: the residual scale must be >= 0")
        if net.dims != TripletDims(linear.obs_dim, linear.act_dim):
            raise DataFormatError(
                f"{where / META_FILE}: the residual network's dims differ from its linear part's"
            )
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


def _action_width(encoding: Any, act_dim: int, where: Path) -> int:
    """Columns of the model's action input: the env's ``act_dim`` for the identity encoding,
    else the width of the discrete encoding (whose env actions are one index column)."""
    from frugalrl.transfer.actions import encoded_action_dim

    if encoding.scheme == "identity":
        return act_dim
    n = encoding.n_actions
    if act_dim != 1 or n > MAX_ONEHOT_ACTIONS:
        raise DataFormatError(
            f"{where / META_FILE}: a discrete action encoding needs one index column and at most "
            f"{MAX_ONEHOT_ACTIONS} actions, got act_dim={act_dim}, n_actions={n}"
        )
    try:
        return encoded_action_dim(n, scheme=encoding.scheme)
    except FrugalError as exc:
        raise DataFormatError(f"{where / META_FILE}: invalid action encoding: {exc}") from None


def _member_kind(core: Any) -> str:
    """The :data:`~frugalrl.transfer.PREDICTOR_KINDS` name of one (non-ensemble) core."""
    from frugalrl.transfer.predictors import LinearPredictor, PersistencePredictor
    from frugalrl.transfer.target_models import ResidualCore

    if isinstance(core, PersistencePredictor):
        return "persistence"
    if isinstance(core, LinearPredictor):
        return "linear"
    if isinstance(core, TransitionModel):
        return "mlp_delta" if core.predict_delta else "mlp"
    if isinstance(core, ResidualCore):
        return "linear_residual" if core.net.predict_delta else "residual of an s' network"
    return type(core).__name__


def _input_widths(core: Any) -> tuple[int, int] | None:
    """``(state, action)`` input widths of one core; None for persistence (no inputs)."""
    from frugalrl.transfer.predictors import LinearPredictor
    from frugalrl.transfer.target_models import ResidualCore

    if isinstance(core, LinearPredictor):
        return core.obs_dim, core.act_dim
    if isinstance(core, TransitionModel):
        return core.dims.obs_dim, core.dims.act_dim
    if isinstance(core, ResidualCore):
        return core.linear.obs_dim, core.linear.act_dim
    return None


def _check_core(spec: Any, core: Any, widths: tuple[int, int], where: Path) -> None:
    """The loaded core is what the bundle's spec says: its class (``predict_delta`` included),
    ensemble size, network shape and input widths."""
    from frugalrl.transfer.target_models import EnsembleCore, ResidualCore

    members = core.members if isinstance(core, EnsembleCore) else (core,)
    if isinstance(core, EnsembleCore) != (spec.ensemble_size > 1) or len(members) != (
        spec.ensemble_size
    ):
        raise DataFormatError(
            f"{where / META_FILE}: the spec is {spec.label!r} but the saved core has "
            f"{len(members)} member(s)"
        )
    for member in members:
        kind = _member_kind(member)
        if kind != spec.kind:
            raise DataFormatError(
                f"{where / META_FILE}: the spec is {spec.kind!r} but the saved core is a "
                f"{kind!r} model (is predict_delta altered?)"
            )
        net = member.net if isinstance(member, ResidualCore) else member
        if isinstance(net, TransitionModel) and net.network != spec.transition.network:
            raise DataFormatError(
                f"{where / META_FILE}: the saved network differs from the spec's network"
            )
        got = _input_widths(member)
        if got is not None and got != widths:
            raise DataFormatError(
                f"{where / META_FILE}: the core takes {got[0]} state and {got[1]} action "
                f"column(s), the bundle gives {widths[0]} and {widths[1]}"
            )


def _check_normalizer(normalizer: Any, widths: tuple[int, int], where: Path) -> None:
    """Each part of the normalizer has the model's width and a finite center and finite,
    positive scales (checked through ``inverse_transform``, whatever the normalizer kind)."""
    for part, norm, width in (
        ("obs", normalizer.obs, widths[0]),
        ("acts", normalizer.acts, widths[1]),
    ):
        if norm.dim != width:
            raise DataFormatError(
                f"{where / META_FILE}: the {part} normalizer is for {norm.dim} column(s), the "
                f"model for {width}"
            )
        with np.errstate(all="ignore"):
            center = norm.inverse_transform(np.zeros((1, width)))
            scale = norm.inverse_transform(np.ones((1, width))) - center
            ok = bool(np.all(np.isfinite(center)) and np.all(np.isfinite(scale)))
            ok = ok and bool(np.all(scale > 0))
        if not ok:
            raise DataFormatError(
                f"{where / META_FILE}: the {part} normalizer has a non-finite center or a "
                "non-finite or non-positive scale"
            )


def load_predictor(
    path: PathLike, *, obs_dim: int | None = None, act_dim: int | None = None
) -> Any:
    """Load a bundle written by :func:`save_predictor` as a :class:`~frugalrl.transfer.
    TargetModel` (predicting in the env's units with its own normalizer). Anything wrong —
    missing, oversized or non-regular files, a checksum mismatch of either file, non-integer
    dims (``2.7``), NaN weights, a malformed normalizer (non-finite, scale <= 0, wrong length),
    a core other than the spec's class, dims other than the given ``obs_dim`` / ``act_dim`` —
    raises :class:`DataFormatError`."""
    from frugalrl.data.normalize import TripletNormalizer
    from frugalrl.transfer.target_models import ActionEncoding, PredictorSpec, TargetModel

    directory = Path(path)
    meta, state = _load(directory, PREDICTOR_FORMAT)
    dims = _model_dims(meta, directory, obs_dim, act_dim)
    try:
        spec = PredictorSpec.from_dict(meta.get("spec"))
        encoding = ActionEncoding.from_dict(meta.get("action_encoding"))
        raw_norm = meta.get("normalizer")
        with np.errstate(all="ignore"):  # huge bounds overflow in the finiteness check's sum
            normalizer = None if raw_norm is None else TripletNormalizer.from_dict(raw_norm)
    except FrugalError as exc:
        raise DataFormatError(f"{directory / META_FILE} is invalid: {exc}") from None
    for key, want in (("label", spec.label), ("prediction_target", spec.prediction_target)):
        if meta.get(key) != want:
            raise DataFormatError(
                f"{directory / META_FILE}: {key} is {meta.get(key)!r} but its spec says {want!r}"
            )
    widths = (dims.obs_dim, _action_width(encoding, dims.act_dim, directory))
    if normalizer is not None:
        _check_normalizer(normalizer, widths, directory)
    reader = _StateReader(state, directory)
    core = _core_from(meta.get("core"), "core.", reader)
    unused = sorted(set(state) - reader.used)
    if unused:
        raise DataFormatError(
            f"{directory / WEIGHTS_FILE} holds tensors the model does not use ({unused[:3]})"
        )
    _check_core(spec, core, widths, directory)
    info = meta.get("info", {})
    if not isinstance(info, dict):
        raise DataFormatError(f"{directory / META_FILE}: info must be a dict")
    try:
        return TargetModel(spec, core, dims.obs_dim, dims.act_dim, normalizer, encoding, info)
    except FrugalError as exc:
        raise DataFormatError(f"{directory} holds an inconsistent model: {exc}") from None
