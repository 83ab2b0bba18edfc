"""The on-disk bundle format of frugalrl's learned models (SPEC §6, §10).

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

This module writes and reads plain descriptions only — a ``state_dict`` and a JSON ``meta``
dict (:func:`_save`, :func:`_load`) — and checks their fields; it knows no model class beyond
:class:`~frugalrl.models.networks.TripletDims`. The models are built from the descriptions by
their own modules: :func:`frugalrl.models.save_predictor` / :func:`frugalrl.models.load_predictor`
(target-model bundles, :mod:`frugalrl.models.target_models`) and the mapping and transition-model
IO of :mod:`frugalrl.transfer.io`. The ``format`` names (``"frugalrl.transfer.predictor"`` …)
are those of the files already saved and do not change.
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
)
from frugalrl.errors import DataFormatError, FrugalError, ParameterError
from frugalrl.models.actions import encoded_action_dim
from frugalrl.models.networks import TripletDims

__all__ = [
    "FORMAT_VERSION",
    "MAPPING_FORMAT",
    "META_FILE",
    "PREDICTOR_FORMAT",
    "TRANSITION_FORMAT",
    "WEIGHTS_FILE",
]

FORMAT_VERSION = 2
"""Version of the on-disk layout written by this module (2: ``meta.json`` carries the SHA-256
of its own content, ``meta_sha256``)."""
MAPPING_FORMAT = "frugalrl.transfer.mapping"
STRUCTURED_MAPPING_FORMAT = "frugalrl.transfer.structured_mapping"
TRANSITION_FORMAT = "frugalrl.transfer.transition_model"
PREDICTOR_FORMAT = "frugalrl.transfer.predictor"
_SAVERS = {
    MAPPING_FORMAT: "save_mapping",
    STRUCTURED_MAPPING_FORMAT: "save_structured_mapping",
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


def _action_width(encoding: Any, act_dim: int, where: Path) -> int:
    """Columns of the model's action input: the env's ``act_dim`` for the identity encoding,
    else the width of the discrete encoding (whose env actions are one index column)."""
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
