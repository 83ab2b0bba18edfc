"""Datasets on disk as ``.npz`` files that load without pickle (SPEC §2, §10).

One file holds one dataset (:class:`Triplets`, :class:`Transitions` or :class:`Trajectories`), the
normalizer it was (or is to be) normalized with, and JSON metadata. Layout (all plain arrays):

======================  ==========================================================================
key                     content
======================  ==========================================================================
``format``              ``"frugalrl.dataset"``: marks the file as ours
``format_version``      int, :data:`FORMAT_VERSION`
``kind``                ``"triplets"``, ``"transitions"`` or ``"trajectories"``
``obs``, ``acts``,      the arrays of the dataset (trajectories: all episodes concatenated)
``next_obs``
``rews``, ``terminated``, ``truncated``      transitions and trajectories only
``episode_lengths``     trajectories only: (n_episodes,) int64
``normalizer_json``     JSON of :meth:`to_dict` of the normalizer, ``""`` if none
``metadata_json``       JSON object of user metadata
``frugalrl_version``    version of frugalrl that wrote the file
======================  ==========================================================================

Files are written through :func:`frugalrl._io.atomic_save_npz` (temporary file + rename, so an
interrupted save leaves no partial file). Any unreadable file — not an npz, truncated, corrupt,
pickled, of another format version, or lacking a key — raises :class:`DataFormatError`.
"""

from __future__ import annotations

import itertools
import json
import os
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from frugalrl._io import atomic_save_npz, npy_claim
from frugalrl.data._checks import MAX_JSON_DEPTH, json_depth_exceeds
from frugalrl.data.normalize import Normalizer, TripletNormalizer, normalizer_from_dict
from frugalrl.data.types import Trajectories, Transitions, Triplets
from frugalrl.errors import DataFormatError, FrugalError, ParameterError

__all__ = ["FORMAT_VERSION", "LoadedDataset", "load_npz", "save_npz"]

#: Version of the file layout written by :func:`save_npz`; :func:`load_npz` reads only this one.
FORMAT_VERSION = 1
_FORMAT_TAG = "frugalrl.dataset"
_KINDS = {Triplets: "triplets", Transitions: "transitions", Trajectories: "trajectories"}
_TRANSITION_KEYS = ("obs", "acts", "rews", "next_obs", "terminated", "truncated")

Dataset = Triplets | Transitions | Trajectories


@dataclass(frozen=True, eq=False)
class LoadedDataset:
    """What :func:`load_npz` returns."""

    data: Dataset
    """The dataset, of the kind it was saved as."""
    normalizer: Normalizer | TripletNormalizer | None
    """The normalizer saved with the data, or None."""
    metadata: dict[str, Any]
    """The user metadata saved with the data (``{}`` if none)."""

    @property
    def kind(self) -> str:
        """``"triplets"``, ``"transitions"`` or ``"trajectories"``."""
        return _KINDS[type(self.data)]


def _version() -> str:
    from frugalrl import __version__

    return __version__


def _arrays_of(data: Dataset) -> dict[str, Any]:
    if isinstance(data, Triplets):
        return {"obs": data.obs, "acts": data.acts, "next_obs": data.next_obs}
    if isinstance(data, Transitions):
        return {k: getattr(data, k) for k in _TRANSITION_KEYS}
    lengths = data.lengths
    if len(data) == 0:
        arrays: dict[str, Any] = {
            "obs": np.zeros((0, 0)),
            "acts": np.zeros((0, 0)),
            "rews": np.zeros(0),
            "next_obs": np.zeros((0, 0)),
            "terminated": np.zeros(0, dtype=bool),
            "truncated": np.zeros(0, dtype=bool),
        }
    else:
        flat = data.flatten()
        arrays = {k: getattr(flat, k) for k in _TRANSITION_KEYS}
    arrays["episode_lengths"] = lengths
    return arrays


def save_npz(
    path: str | os.PathLike[str],
    data: Dataset,
    *,
    normalizer: Normalizer | TripletNormalizer | None = None,
    metadata: dict[str, Any] | None = None,
) -> None:
    """Write ``data`` (with an optional normalizer and JSON-able metadata) to ``path`` atomically.

    The file is written at exactly ``path``: unlike ``np.savez``, no ``.npz`` suffix is appended.
    """
    if type(data) not in _KINDS:
        raise ParameterError(
            f"save_npz saves Triplets, Transitions or Trajectories, got {type(data).__name__}"
        )
    if normalizer is not None and not hasattr(normalizer, "to_dict"):
        raise ParameterError(
            f"normalizer must be a frugalrl normalizer, got {type(normalizer).__name__}"
        )
    meta = {} if metadata is None else metadata
    if not isinstance(meta, dict):
        raise ParameterError(f"metadata must be a dict, got {type(meta).__name__}")
    if json_depth_exceeds(meta):
        raise ParameterError(
            f"metadata is nested deeper than {MAX_JSON_DEPTH} levels (or refers to itself); "
            "flatten it"
        )
    try:
        meta_json = json.dumps(meta, allow_nan=False, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            f"metadata must be JSON-serializable (str/number/bool/None/list/dict): {exc}"
        ) from None
    if normalizer is not None:
        problem = _normalizer_mismatch(normalizer, data)
        if problem is not None:
            raise ParameterError(f"{problem}; save the normalizer fitted on this data")
    norm_json = "" if normalizer is None else json.dumps(normalizer.to_dict(), allow_nan=False)
    target = Path(path)
    if target.is_dir():
        raise ParameterError(f"{target} is a folder; save_npz needs a file path such as data.npz")
    try:
        _write(target, data, norm_json, meta_json)
    except OSError as exc:
        raise DataFormatError(
            f"cannot write {target} ({exc.strerror or _one_line(exc)}); choose a writable path"
        ) from None


def _write(target: Path, data: Dataset, norm_json: str, meta_json: str) -> None:
    atomic_save_npz(
        target,
        format=np.array(_FORMAT_TAG),
        format_version=np.array(FORMAT_VERSION, dtype=np.int64),
        kind=np.array(_KINDS[type(data)]),
        normalizer_json=np.array(norm_json),
        metadata_json=np.array(meta_json),
        frugalrl_version=np.array(_version()),
        **_arrays_of(data),
    )


def _check_path_is_file(path: Path) -> None:
    if path.is_dir():
        inside = sorted(p.name for p in path.glob("*.npz"))[:5]
        hint = f" (it holds {', '.join(inside)})" if inside else ""
        raise DataFormatError(
            f"{path} is a folder, not a dataset file; pass the .npz file inside it{hint}"
        )
    if not path.exists():
        raise DataFormatError(f"{path}: no such file")
    if not path.is_file():
        raise DataFormatError(f"{path} is not a regular file (a device, pipe or socket)")


#: Deflate cannot compress by more than ~1032:1, so a member claiming more is corrupt.
_MAX_DEFLATE_RATIO = 1100


def _check_member_sizes(path: Path, fh: Any) -> None:
    """Refuse members whose .npy header claims more data than the member holds (a corrupt or
    hostile header such as 10¹² rows would otherwise be allocated before it is read)."""
    with zipfile.ZipFile(fh) as zf:
        for info in zf.infolist():
            if info.compress_type != zipfile.ZIP_STORED and info.file_size > (
                _MAX_DEFLATE_RATIO * info.compress_size + 4096
            ):
                raise DataFormatError(
                    f"{path}: member {info.filename} claims {info.file_size} bytes from "
                    f"{info.compress_size} compressed; the file is corrupt, re-create it"
                )
            with zf.open(info) as member:
                if member.read(6) != b"\x93NUMPY":
                    continue  # not an array: reported when it is read
                member.seek(0)
                claim = npy_claim(member)
                if claim is None:
                    raise DataFormatError(
                        f"{path}: member {info.filename} uses a .npy format version other than "
                        "1.0 and 2.0, which frugalrl datasets never do"
                    )
                shape, dtype, claimed = claim
                available = info.file_size - member.tell()
                if claimed > available:
                    raise DataFormatError(
                        f"{path}: member {info.filename} claims shape {tuple(shape)} of {dtype} "
                        f"({claimed} bytes) but holds {max(available, 0)}; the file is corrupt"
                    )


def _read_all(path: Path) -> dict[str, np.ndarray[Any, Any]]:
    """Every array of the npz at ``path``, or :class:`DataFormatError`."""
    _check_path_is_file(path)
    try:
        with open(path, "rb") as fh:
            magic = fh.read(6)
    except OSError as exc:
        raise DataFormatError(f"{path} cannot be read ({exc.strerror or exc})") from None
    if magic == b"\x93NUMPY":
        raise DataFormatError(f"{path} is a single .npy array, not a frugalrl .npz dataset")
    if not magic.startswith(b"PK"):
        raise DataFormatError(
            f"{path} is not an .npz file (no zip signature); it is empty, truncated at the start, "
            "or another kind of file"
        )
    try:
        # Our own file handle: np.load leaks its handle when the zip directory is unreadable.
        with open(path, "rb") as fh:
            _check_member_sizes(path, fh)
            fh.seek(0)
            loaded = np.load(fh, allow_pickle=False)
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                raise DataFormatError(f"{path} is not a frugalrl .npz dataset")
            with loaded as npz:
                arrays = {k: npz[k] for k in npz.files}
    except DataFormatError:
        raise
    except MemoryError:
        raise DataFormatError(
            f"{path} holds arrays too large to load into memory; load it on a larger machine"
        ) from None
    except ValueError as exc:
        if "pickle" in str(exc).lower():
            raise DataFormatError(
                f"{path} holds pickled (object) arrays; frugalrl files never do, refusing to load"
            ) from None
        raise DataFormatError(f"{path} is not a readable .npz file: {_one_line(exc)}") from None
    except (
        OSError,
        EOFError,
        zipfile.BadZipFile,
        zlib.error,
        KeyError,
        TypeError,
        NotImplementedError,  # zipfile: unsupported compression or flags
        RuntimeError,  # zipfile: "encrypted, password required"
    ) as exc:
        raise DataFormatError(
            f"{path} is corrupt or truncated ({type(exc).__name__}: {_one_line(exc)}); "
            "re-create the file"
        ) from None
    for key, value in arrays.items():
        if not isinstance(value, np.ndarray):
            raise DataFormatError(f"{path}: member {key!r} is not a numpy array")
    return arrays


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text[:300] or type(exc).__name__


def _get(arrays: dict[str, np.ndarray[Any, Any]], key: str, path: Path) -> np.ndarray[Any, Any]:
    if key not in arrays:
        raise DataFormatError(f"{path} lacks the key {key!r}; it was not written by save_npz")
    return arrays[key]


def _text(arrays: dict[str, np.ndarray[Any, Any]], key: str, path: Path) -> str:
    value = _get(arrays, key, path)
    if value.ndim != 0 or value.dtype.kind != "U":
        raise DataFormatError(
            f"{path}: {key!r} must be a text scalar, got {value.dtype} {value.shape}"
        )
    return str(value[()])


def load_npz(path: str | os.PathLike[str], *, kind: str | None = None) -> LoadedDataset:
    """Read a file written by :func:`save_npz`.

    ``kind`` (``"triplets"``, ``"transitions"``, ``"trajectories"``), if given, is the kind the
    caller expects; a file of another kind raises :class:`DataFormatError`.
    """
    if kind is not None and kind not in _KINDS.values():
        raise ParameterError(f"kind must be one of {sorted(_KINDS.values())} or None, got {kind!r}")
    p = Path(path)
    arrays = _read_all(p)
    if "format" not in arrays or _text(arrays, "format", p) != _FORMAT_TAG:
        raise DataFormatError(f"{p} is an .npz file but not a frugalrl dataset (no 'format' tag)")
    version_arr = _get(arrays, "format_version", p)
    if version_arr.ndim != 0 or version_arr.dtype.kind not in "iu":
        raise DataFormatError(f"{p}: 'format_version' must be an integer scalar")
    version = int(version_arr)
    if version != FORMAT_VERSION:
        raise DataFormatError(
            f"{p} has dataset format version {version}, this frugalrl reads version "
            f"{FORMAT_VERSION}; load it with the frugalrl version that wrote it "
            f"({_text(arrays, 'frugalrl_version', p) if 'frugalrl_version' in arrays else '?'})"
        )
    file_kind = _text(arrays, "kind", p)
    if file_kind not in _KINDS.values():
        raise DataFormatError(f"{p} holds an unknown dataset kind {file_kind!r}")
    if kind is not None and file_kind != kind:
        raise DataFormatError(f"{p} holds {file_kind}, expected {kind}")

    metadata = _json(arrays, "metadata_json", p)
    if not isinstance(metadata, dict):
        raise DataFormatError(f"{p}: metadata must be a JSON object")
    norm_dict = _json(arrays, "normalizer_json", p) if _text(arrays, "normalizer_json", p) else None
    try:
        normalizer = None if norm_dict is None else normalizer_from_dict(norm_dict)
    except DataFormatError as exc:
        raise DataFormatError(f"{p}: {exc}") from None

    try:
        data = _build(file_kind, arrays, p)
    except DataFormatError:
        raise
    except FrugalError as exc:
        raise DataFormatError(f"{p} holds invalid {file_kind}: {exc}") from exc
    if normalizer is not None:
        problem = _normalizer_mismatch(normalizer, data)
        if problem is not None:
            raise DataFormatError(f"{p}: {problem}; the file is inconsistent, re-create it")
    return LoadedDataset(data=data, normalizer=normalizer, metadata=metadata)


def _json(arrays: dict[str, np.ndarray[Any, Any]], key: str, p: Path) -> Any:
    what = "metadata" if key == "metadata_json" else "normalizer"
    try:
        value = json.loads(_text(arrays, key, p))
    except json.JSONDecodeError as exc:
        raise DataFormatError(f"{p}: the {what} is not valid JSON: {exc}") from None
    except RecursionError:
        value = None
        deep = True
    else:
        deep = json_depth_exceeds(value)
    if deep:
        raise DataFormatError(
            f"{p}: the {what} JSON is nested deeper than {MAX_JSON_DEPTH} levels; the file is "
            "corrupt or hostile, refusing it"
        )
    return value


def _dims(data: Dataset) -> tuple[int, int] | None:
    """(obs_dim, act_dim) of a dataset, or None for zero episodes (no dimension known)."""
    if isinstance(data, Trajectories):
        return None if len(data) == 0 else (data.episodes[0].obs_dim, data.episodes[0].act_dim)
    return data.obs_dim, data.act_dim


def _normalizer_mismatch(norm: Normalizer | TripletNormalizer, data: Dataset) -> str | None:
    """Why ``norm`` does not fit ``data``, or None. A :class:`TripletNormalizer` must match the
    state and action widths; a single column normalizer is one for the states."""
    dims = _dims(data)
    if dims is None:
        return None
    obs_dim, act_dim = dims
    if isinstance(norm, TripletNormalizer):
        if (norm.obs.dim, norm.acts.dim) != (obs_dim, act_dim):
            return (
                f"the normalizer is for {norm.obs.dim} state and {norm.acts.dim} action column(s) "
                f"but the data has {obs_dim} and {act_dim}"
            )
        return None
    if norm.dim != obs_dim:
        return (
            f"the normalizer is for {norm.dim} column(s) but the data's states have {obs_dim}; "
            "a single normalizer is for the states, use a TripletNormalizer for states and actions"
        )
    return None


def _build(file_kind: str, arrays: dict[str, np.ndarray[Any, Any]], p: Path) -> Dataset:
    if file_kind == "triplets":
        return Triplets(*(_get(arrays, k, p) for k in ("obs", "acts", "next_obs")))
    cols = {k: _get(arrays, k, p) for k in _TRANSITION_KEYS}
    if file_kind == "transitions":
        return Transitions(**cols)
    lengths = _get(arrays, "episode_lengths", p)
    if lengths.ndim != 1 or lengths.dtype.kind not in "iu" or np.any(lengths < 0):
        raise DataFormatError(f"{p}: 'episode_lengths' must be a 1-D array of counts >= 0")
    if lengths.size == 0:
        steps = int(np.asarray(cols["rews"]).shape[0]) if np.ndim(cols["rews"]) else 0
        if steps:
            raise DataFormatError(
                f"{p}: 'episode_lengths' is empty but the file holds {steps} steps; the data would "
                "be dropped, so the file is refused (re-create it)"
            )
        return Trajectories(())
    flat = Transitions(**cols)
    if np.any(lengths > len(flat)):
        raise DataFormatError(
            f"{p}: an episode is longer than the {len(flat)} steps the file holds"
        )
    if int(lengths.sum()) != len(flat):
        raise DataFormatError(
            f"{p}: episode lengths sum to {int(lengths.sum())} but there are {len(flat)} steps"
        )
    bounds = np.concatenate([[0], np.cumsum(lengths)])
    return Trajectories(tuple(flat[int(a) : int(b)] for a, b in itertools.pairwise(bounds)))
