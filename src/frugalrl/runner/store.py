"""Crash-safe storage of a run: a manifest and one atomically written file pair per finished unit.

Layout of ``--out DIR``::

    .frugalrl.lock        lock file: a run holds an exclusive flock on it while it runs
    manifest.json         experiment, config, config hash, preset, seeds, frugalrl version;
                          at the end of each session its timing (``sessions``, ``wall_seconds``
                          summed over them, ``unit_seconds``)
    units/<key>.npz       the unit's numpy arrays (written first)
    units/<key>.json      the unit's other values, seed, timing, sha256 digests of both files
                          (written last: the commit marker)

A unit counts as finished only when its JSON exists, both files load and both match the sha256
digests stored in its metadata at save time (``meta["sha256"]``: the npz file and the JSON result);
a unit killed mid-write leaves at most a temporary file, which is ignored, and a unit edited or
damaged on disk is recomputed with a :class:`UnitFileWarning`. A manifest of a version this
frugalrl does not know, or whose config no longer hashes to its stored ``config_hash`` (an edited
manifest), is refused.

Only one run at a time can use a folder: :meth:`RunStore.open` takes an exclusive ``flock`` on
``.frugalrl.lock`` (released by the kernel when the process ends, even on ``SIGKILL``), and a
second run into the same folder fails at once, ``--force`` or not. A folder that exists and is not
a frugalrl run (no manifest, other files) is refused unless ``force``. A run that fails before it
saved a unit removes what it created (:meth:`RunStore.close` with ``discard``), so the corrected
rerun is not refused.

:class:`FolderLock`, :func:`check_out_folder` and :func:`hold_out_folders` give the same lock and
refusal to the other commands that write a folder (``frugalrl irl``, ``frugalrl transfer``).
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import secrets
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from frugalrl._folders import (
    LOCK_NAME,
    FolderLock,
    check_out_folder,
    hold_out_folders,
)
from frugalrl._io import (
    atomic_save_npz,
    atomic_write_json,
    atomic_write_text,
    output_error,
    read_bounded,
    read_json,
    to_jsonable,
)
from frugalrl.errors import ConfigError, DataFormatError, FrugalError, OutputError

__all__ = [
    "LOCK_NAME",
    "MANIFEST_VERSION",
    "FolderLock",
    "RunStore",
    "UnitFileWarning",
    "check_out_folder",
    "config_dict_hash",
    "hold_out_folders",
    "is_run_folder",
]

MANIFEST_VERSION = 1
MAX_UNIT_NPZ_BYTES = 2**30
"""Largest unit array file read back on ``--resume``."""

# Files a run folder may hold before its manifest exists (a run killed right after starting).
_OWN_NAMES = {LOCK_NAME, "units"}
_UNIT_SUFFIXES = (".json", ".npz", ".tmp")


def _looks_like_manifest(doc: Any) -> bool:
    return isinstance(doc, dict) and "manifest_version" in doc and "experiment" in doc


def is_run_folder(path: str | os.PathLike[str]) -> bool:
    """Whether ``path`` is a folder that a frugalrl run may write into without ``--force``: it
    does not exist, is empty, holds a frugalrl ``manifest.json``, or only a lock file and an empty
    ``units/`` (a run killed as it started)."""
    root = Path(path)
    if not root.exists():
        return True
    if not root.is_dir():
        return False
    manifest = root / "manifest.json"
    if manifest.is_file():
        try:
            return _looks_like_manifest(read_json(manifest, what="manifest"))
        except DataFormatError:
            return True  # ours but corrupt: open() reports it with the fix
    try:
        names = {p.name for p in root.iterdir()}
        units = root / "units"
        units_empty = not units.is_dir() or not any(units.iterdir())
    except OSError:
        return False
    return names <= _OWN_NAMES and units_empty


class UnitFileWarning(UserWarning):
    """A stored unit file was corrupt, or edited after it was saved, and will be recomputed."""


def config_dict_hash(config: Mapping[str, Any]) -> str:
    """The ``config_hash`` of a stored config (the JSON form of
    :func:`~frugalrl.experiments.config.config_to_dict`): the same short sha256 of its sorted
    JSON text, so a manifest's config can be checked against its stored hash."""
    text = json.dumps(config, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _split(result: dict[str, Any]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    plain: dict[str, Any] = {}
    arrays: dict[str, np.ndarray] = {}
    for key, value in result.items():
        if isinstance(value, np.ndarray):
            arrays[key] = value
        elif isinstance(value, np.generic):
            plain[key] = value.item()
        else:
            plain[key] = value
    return plain, arrays


class RunStore:
    """The output folder of one experiment run."""

    def __init__(self, root: str | os.PathLike[str]) -> None:
        if os.fspath(root).strip() == "":
            raise ConfigError("the output folder (--out) is empty; give a folder path")
        self.root = Path(root)
        self.units_dir = self.root / "units"
        self._lock = FolderLock(self.root)
        self._created_units_dir = False
        self._created_manifest = False
        self.n_saved = 0
        """Units saved by this store (a failed run with none removes what it created)."""

    @property
    def manifest_path(self) -> Path:
        """Path of ``manifest.json``."""
        return self.root / "manifest.json"

    @property
    def locked(self) -> bool:
        """Whether this store holds the folder's lock."""
        return self._lock.held

    def _check_target(self, *, force: bool) -> None:
        if self.root.exists() and not self.root.is_dir():
            raise OutputError(
                f"the output folder {self.root} is an existing file; choose a folder path"
            )
        if not force and not is_run_folder(self.root):
            raise ConfigError(
                f"{self.root} exists and is not a frugalrl run folder (no manifest.json); choose "
                "another --out, or --force to write into it anyway"
            )

    def check_writable(self) -> None:
        """Create the folder and ``units/`` and check that files can be created in both (with
        unique probe names, so concurrent runs cannot disturb each other); raise
        :class:`OutputError` otherwise."""
        for folder in (self.root, self.units_dir):
            try:
                created = not folder.exists()
                folder.mkdir(parents=True, exist_ok=True)
                if created and folder == self.units_dir:
                    self._created_units_dir = True
                probe = folder / f".probe-{secrets.token_hex(6)}.tmp"
                os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
                probe.unlink()
            except OSError as exc:
                raise output_error(folder, exc) from None

    def acquire_lock(self) -> None:
        """Take the exclusive lock of the folder, or raise :class:`OutputError` at once if
        another run holds it."""
        self._lock.acquire()

    def close(self, *, discard: bool = False) -> None:
        """Release the lock (the lock file stays; it is harmless).

        With ``discard`` (a run that failed), first remove what this store created, provided it
        saved no unit: the manifest, an empty ``units/``, the lock file and the folder (where it
        created them and they hold nothing else). Nothing that existed before is touched.
        """
        if discard and self.locked and self.n_saved == 0:
            self._remove_created()
        self._lock.release(discard=discard and self.n_saved == 0)

    def _remove_created(self) -> None:
        if self._created_manifest:
            with contextlib.suppress(OSError):
                self.manifest_path.unlink()
            self._created_manifest = False
        if self._created_units_dir:
            with contextlib.suppress(OSError):
                self.units_dir.rmdir()  # only if empty
            self._created_units_dir = False

    def __enter__(self) -> RunStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def read_manifest(self) -> dict[str, Any] | None:
        """The stored manifest, or None if there is none."""
        if not self.manifest_path.exists():
            return None
        try:
            data = read_json(self.manifest_path, what="manifest")
        except DataFormatError as exc:
            raise DataFormatError(f"{exc}; delete the folder or use --force") from None
        if not isinstance(data, dict):
            raise DataFormatError(
                f"{self.manifest_path} is not a frugalrl manifest; delete the folder or use --force"
            )
        return data

    def open(self, manifest: dict[str, Any], *, resume: bool, force: bool) -> dict[str, Any] | None:
        """Lock the folder and prepare it for a run with ``manifest``; returns the stored manifest
        it replaced (a run continued with ``resume``), or None.

        A folder used by a running run is refused at once (whatever ``force`` says). A folder
        that is not a frugalrl run is refused unless ``force``. An existing run of a different
        experiment or config is refused unless ``force`` (which discards its units); so is a
        manifest of an unknown version, or one edited by hand (its config no longer hashes to its
        ``config_hash``). An existing run of the same config is refused unless ``resume`` or
        ``force``, so results are never silently mixed or overwritten. Nothing in the folder
        changes before every check passed (what taking the lock created is removed again on a
        refusal). Call :meth:`close` (or use the store as a context manager) to release the lock.
        """
        try:
            text = json.dumps({"manifest_version": MANIFEST_VERSION, **manifest}, indent=2)
        except RecursionError:
            raise ConfigError("the run's config is nested too deeply to be stored") from None
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"the run's manifest cannot be stored as JSON: {exc}") from None
        self._check_target(force=force)
        self.acquire_lock()
        try:
            return self._open_locked(manifest, text, resume=resume, force=force)
        except BaseException:
            self.close(discard=True)
            raise

    def write_manifest(self, manifest: Mapping[str, Any]) -> None:
        """Rewrite ``manifest.json`` (atomically) with ``manifest``, e.g. with the run's timing
        once it is known; the folder must be locked by this store."""
        if not self.locked:
            raise OutputError(f"{self.root} is not locked by this run; cannot write its manifest")
        doc = {"manifest_version": MANIFEST_VERSION, **manifest}
        atomic_write_text(self.manifest_path, json.dumps(to_jsonable(doc), indent=2) + "\n")

    def _open_locked(
        self, manifest: dict[str, Any], text: str, *, resume: bool, force: bool
    ) -> dict[str, Any] | None:
        had_manifest = self.manifest_path.exists()
        self.check_writable()
        old = None if force else self.read_manifest()
        if old is not None and not _looks_like_manifest(old):
            raise ConfigError(
                f"{self.manifest_path} is not a frugalrl manifest; choose another --out, or "
                "--force to write into the folder anyway"
            )
        if old is not None:
            self._check_stored_manifest(old)
            mismatch = _mismatch(old, manifest)
            if mismatch:
                raise ConfigError(
                    f"{self.root} holds a run of {mismatch}; use another --out, or --force to "
                    "discard it"
                )
            if not resume:
                raise ConfigError(
                    f"{self.root} already holds this run; use --resume to continue it or "
                    "--force to start again"
                )
        if force:
            for path in self.units_dir.iterdir():
                if path.is_file() and path.name.endswith(_UNIT_SUFFIXES):
                    try:
                        path.unlink()
                    except OSError as exc:
                        raise output_error(path, exc) from None
        atomic_write_text(self.manifest_path, text + "\n")
        self._created_manifest = not had_manifest
        return old

    def _check_stored_manifest(self, old: Mapping[str, Any]) -> None:
        """Refuse a stored manifest of an unknown version, or whose config was edited (it no
        longer hashes to its stored ``config_hash``)."""
        version = old.get("manifest_version")
        if type(version) is not int or version != MANIFEST_VERSION:
            raise DataFormatError(
                f"{self.manifest_path} has manifest version {version!r}, which this frugalrl "
                f"does not know (it reads version {MANIFEST_VERSION}); use the frugalrl that "
                "wrote it, or --force to start again"
            )
        config, stored = old.get("config"), old.get("config_hash")
        actual = config_dict_hash(config) if isinstance(config, dict) else None
        if actual is None or actual != stored:
            raise DataFormatError(
                f"{self.manifest_path} was edited: its config "
                + ("is not a table" if actual is None else f"hashes to {actual}")
                + f", not to its stored config_hash {stored!r}, so its units may belong to "
                "another config; use another --out, or --force to start again"
            )

    def _paths(self, key: str) -> tuple[Path, Path]:
        safe = key.replace("/", "__")
        return self.units_dir / f"{safe}.json", self.units_dir / f"{safe}.npz"

    def save_unit(self, key: str, result: dict[str, Any], meta: dict[str, Any]) -> None:
        """Store a finished unit atomically (arrays first, then the JSON commit marker), with the
        sha256 of the npz file and of the JSON result in ``meta["sha256"]``."""
        plain, arrays = _split(result)
        jpath, npath = self._paths(key)
        names = sorted(arrays)
        result_digest = _result_digest(plain, names)
        atomic_save_npz(npath, **arrays)
        try:
            npz_digest = hashlib.sha256(npath.read_bytes()).hexdigest()
        except OSError as exc:
            raise output_error(npath, exc) from None
        digests = {"npz": npz_digest, "result": result_digest}
        atomic_write_json(
            jpath,
            {
                "key": key,
                "meta": {**meta, "sha256": digests},
                "result": plain,
                "arrays": names,
            },
        )
        self.n_saved += 1

    def load_unit(self, key: str) -> dict[str, Any] | None:
        """The stored result of ``key``, or None if it is missing. A corrupt unit, or one whose
        files do not match the sha256 digests stored when it was saved (edited on disk), gives a
        :class:`UnitFileWarning` and None, so it is recomputed."""
        jpath, npath = self._paths(key)
        if not jpath.exists():
            return None
        try:
            result = _read_unit(key, jpath, npath)
        except Exception as exc:  # any corruption: recompute the unit
            reason = (
                str(exc) if isinstance(exc, _UnitMismatchError) else f"{type(exc).__name__}: {exc}"
            )
            warnings.warn(
                f"unit {key!r} in {self.units_dir} is corrupt ({reason}); recomputing it",
                UnitFileWarning,
                stacklevel=2,
            )
            return None
        return result

    def unit_meta(self, key: str) -> dict[str, Any] | None:
        """The stored metadata (seed, timing, sha256 digests) of a finished unit."""
        jpath, _ = self._paths(key)
        try:
            meta = read_json(jpath, what="unit file")["meta"]
        except (FrugalError, KeyError, TypeError):
            return None
        return meta if isinstance(meta, dict) else None


class _UnitMismatchError(Exception):
    """A unit file does not match its key or its stored digests."""


def _result_digest(plain: Mapping[str, Any], arrays: list[str]) -> str:
    """sha256 of a unit's JSON result, in a canonical form that survives the JSON round trip
    (tuples as lists, keys as strings, sorted keys)."""
    doc = json.loads(json.dumps({"result": plain, "arrays": arrays}, allow_nan=False))
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


def _read_unit(key: str, jpath: Path, npath: Path) -> dict[str, Any]:
    """The result stored in a unit's file pair, checked against its key and digests."""
    doc = read_json(jpath, what="unit file")
    if doc.get("key") != key:
        raise _UnitMismatchError(f"its file names unit {doc.get('key')!r}")
    digests = doc["meta"].get("sha256")
    if not isinstance(digests, dict):
        raise _UnitMismatchError("it has no sha256 digests (not written by this frugalrl)")
    if _result_digest(doc["result"], doc["arrays"]) != digests.get("result"):
        raise _UnitMismatchError(f"{jpath.name} does not match the sha256 stored when it was saved")
    data = read_bounded(npath, max_bytes=MAX_UNIT_NPZ_BYTES, what="unit array file")
    if hashlib.sha256(data).hexdigest() != digests.get("npz"):
        raise _UnitMismatchError(f"{npath.name} does not match the sha256 stored when it was saved")
    result = dict(doc["result"])
    with np.load(io.BytesIO(data), allow_pickle=False) as npz:
        for name in doc["arrays"]:
            result[name] = np.array(npz[name])
    return result


def _config_diff(old: Any, new: Mapping[str, Any], limit: int = 4) -> str:
    """The fields whose values differ, as ``field stored -> now`` (at most ``limit``)."""
    old = old if isinstance(old, dict) else {}
    missing = "<absent>"
    keys = sorted(k for k in {*old, *new} if old.get(k, missing) != new.get(k, missing))
    parts = [f"{k} {old.get(k, missing)!r} -> {new.get(k, missing)!r}" for k in keys[:limit]]
    if len(keys) > limit:
        parts.append(f"and {len(keys) - limit} more")
    return ", ".join(parts)


def _mismatch(old: Mapping[str, Any], manifest: Mapping[str, Any]) -> str:
    """What differs between a stored manifest and this run's (empty if it is the same run)."""
    if old.get("experiment") != manifest["experiment"]:
        return f"experiment {old.get('experiment')!r}, not {manifest['experiment']!r}"
    if old.get("config_hash") == manifest["config_hash"]:
        return ""
    return (
        f"{manifest['experiment']!r} with another config (stored hash {old.get('config_hash')}, "
        f"this run's {manifest['config_hash']}; stored -> now: "
        f"{_config_diff(old.get('config'), manifest['config'])})"
    )
