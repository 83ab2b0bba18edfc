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

from frugalrl._io import atomic_save_npz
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
    try:
        meta_json = json.dumps(meta, allow_nan=False, sort_keys=True)
    except (TypeError, ValueError) as exc:
        raise ParameterError(
            f"metadata must be JSON-serializable (str/number/bool/None/list/dict): {exc}"
        ) from None
    norm_json = "" if normalizer is None else json.dumps(normalizer.to_dict(), allow_nan=False)
    atomic_save_npz(
        path,
        format=np.array(_FORMAT_TAG),
        format_version=np.array(FORMAT_VERSION, dtype=np.int64),
        kind=np.array(_KINDS[type(data)]),
        normalizer_json=np.array(norm_json),
        metadata_json=np.array(meta_json),
        frugalrl_version=np.array(_version()),
        **_arrays_of(data),
    )


def _read_all(path: Path) -> dict[str, np.ndarray[Any, Any]]:
    """Every array of the npz at ``path``, or :class:`DataFormatError`."""
    if not path.is_file():
        raise DataFormatError(f"{path}: no such file")
    with open(path, "rb") as fh:
        magic = fh.read(6)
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
            loaded = np.load(fh, allow_pickle=False)
            if not isinstance(loaded, np.lib.npyio.NpzFile):
                raise DataFormatError(f"{path} is not a frugalrl .npz dataset")
            with loaded as npz:
                return {k: npz[k] for k in npz.files}
    except DataFormatError:
        raise
    except ValueError as exc:
        if "pickle" in str(exc).lower():
            raise DataFormatError(
                f"{path} holds pickled (object) arrays; frugalrl files never do, refusing to load"
            ) from None
        raise DataFormatError(f"{path} is not a readable .npz file: {exc}") from None
    except (OSError, EOFError, zipfile.BadZipFile, zlib.error, KeyError) as exc:
        raise DataFormatError(
            f"{path} is corrupt or truncated ({type(exc).__name__}: {exc}); re-create the file"
        ) from None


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

    try:
        metadata = json.loads(_text(arrays, "metadata_json", p))
        norm_text = _text(arrays, "normalizer_json", p)
        norm_dict = json.loads(norm_text) if norm_text else None
    except json.JSONDecodeError as exc:
        raise DataFormatError(f"{p}: metadata or normalizer is not valid JSON: {exc}") from None
    if not isinstance(metadata, dict):
        raise DataFormatError(f"{p}: metadata must be a JSON object")
    normalizer = None if norm_dict is None else normalizer_from_dict(norm_dict)

    try:
        data = _build(file_kind, arrays, p)
    except DataFormatError:
        raise
    except FrugalError as exc:
        raise DataFormatError(f"{p} holds invalid {file_kind}: {exc}") from exc
    return LoadedDataset(data=data, normalizer=normalizer, metadata=metadata)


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
        return Trajectories(())
    flat = Transitions(**cols)
    if int(lengths.sum()) != len(flat):
        raise DataFormatError(
            f"{p}: episode lengths sum to {int(lengths.sum())} but there are {len(flat)} steps"
        )
    bounds = np.concatenate([[0], np.cumsum(lengths)])
    return Trajectories(tuple(flat[int(a) : int(b)] for a, b in itertools.pairwise(bounds)))
