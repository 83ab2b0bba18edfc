"""Crash-safe storage of a run: a manifest and one atomically written file pair per finished unit.

Layout of ``--out DIR``::

    .frugalrl.lock        lock file: a run holds an exclusive flock on it while it runs
    manifest.json         experiment, config, config hash, preset, seeds, frugalrl version
    units/<key>.npz       the unit's numpy arrays (written first)
    units/<key>.json      the unit's other values, seed, timing (written last: the commit marker)

A unit counts as finished only when its JSON exists and both files load; a unit killed mid-write
leaves at most a temporary file, which is ignored.

Only one run at a time can use a folder: :meth:`RunStore.open` takes an exclusive ``flock`` on
``.frugalrl.lock`` (released by the kernel when the process ends, even on ``SIGKILL``), and a
second run into the same folder fails at once, ``--force`` or not. A folder that exists and is not
a frugalrl run (no manifest, other files) is refused unless ``force``.
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import warnings
from pathlib import Path
from typing import IO, Any

import numpy as np

from frugalrl._io import (
    atomic_save_npz,
    atomic_write_json,
    atomic_write_text,
    output_error,
    read_json,
)
from frugalrl.errors import ConfigError, DataFormatError, OutputError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: runs are not locked
    fcntl = None  # type: ignore[assignment]

__all__ = ["LOCK_NAME", "RunStore", "UnitFileWarning", "is_run_folder"]

MANIFEST_VERSION = 1
LOCK_NAME = ".frugalrl.lock"
"""Name of the lock file inside a run folder."""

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
    """A stored unit file was corrupt and will be recomputed."""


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
        self._lock: IO[bytes] | None = None

    @property
    def manifest_path(self) -> Path:
        """Path of ``manifest.json``."""
        return self.root / "manifest.json"

    @property
    def locked(self) -> bool:
        """Whether this store holds the folder's lock."""
        return self._lock is not None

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
                folder.mkdir(parents=True, exist_ok=True)
                probe = folder / f".probe-{secrets.token_hex(6)}.tmp"
                os.close(os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
                probe.unlink()
            except OSError as exc:
                raise output_error(folder, exc) from None

    def acquire_lock(self) -> None:
        """Take the exclusive lock of the folder, or raise :class:`OutputError` at once if
        another run holds it."""
        if self._lock is not None:
            return
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            fh = open(self.root / LOCK_NAME, "a+b")  # noqa: SIM115 - held until close()
        except OSError as exc:
            raise output_error(self.root, exc) from None
        if fcntl is not None:
            try:
                fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.seek(0)
                holder = fh.read(32).decode(errors="replace").strip() or "?"
                fh.close()
                raise OutputError(
                    f"{self.root} is in use by another frugalrl run (pid {holder}); wait for it "
                    "to finish or choose another --out"
                ) from None
        with contextlib.suppress(OSError):
            fh.truncate(0)
            fh.write(str(os.getpid()).encode())
            fh.flush()
        self._lock = fh

    def close(self) -> None:
        """Release the lock (the lock file stays; it is harmless)."""
        if self._lock is not None:
            with contextlib.suppress(OSError):
                self._lock.truncate(0)
            self._lock.close()  # closing the descriptor releases the flock
            self._lock = None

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

    def open(self, manifest: dict[str, Any], *, resume: bool, force: bool) -> None:
        """Lock the folder and prepare it for a run with ``manifest``.

        A folder used by a running run is refused at once (whatever ``force`` says). A folder
        that is not a frugalrl run is refused unless ``force``. An existing run of a different
        experiment or config is refused unless ``force`` (which discards its units). An existing
        run of the same config is refused unless ``resume`` or ``force``, so results are never
        silently mixed or overwritten. Nothing in the folder changes before every check passed.
        Call :meth:`close` (or use the store as a context manager) to release the lock.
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
            self._open_locked(manifest, text, resume=resume, force=force)
        except BaseException:
            self.close()
            raise

    def _open_locked(
        self, manifest: dict[str, Any], text: str, *, resume: bool, force: bool
    ) -> None:
        self.check_writable()
        old = None if force else self.read_manifest()
        if old is not None and not _looks_like_manifest(old):
            raise ConfigError(
                f"{self.manifest_path} is not a frugalrl manifest; choose another --out, or "
                "--force to write into the folder anyway"
            )
        if old is not None:
            same = (
                old.get("experiment") == manifest["experiment"]
                and old.get("config_hash") == manifest["config_hash"]
            )
            if not same:
                raise ConfigError(
                    f"{self.root} holds a run of {old.get('experiment')!r} with another config "
                    f"(hash {old.get('config_hash')} != {manifest['config_hash']}); use another "
                    "--out, or --force to discard it"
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

    def _paths(self, key: str) -> tuple[Path, Path]:
        safe = key.replace("/", "__")
        return self.units_dir / f"{safe}.json", self.units_dir / f"{safe}.npz"

    def save_unit(self, key: str, result: dict[str, Any], meta: dict[str, Any]) -> None:
        """Store a finished unit atomically (arrays first, then the JSON commit marker)."""
        plain, arrays = _split(result)
        jpath, npath = self._paths(key)
        atomic_save_npz(npath, **arrays)
        atomic_write_json(
            jpath, {"key": key, "meta": meta, "result": plain, "arrays": sorted(arrays)}
        )

    def load_unit(self, key: str) -> dict[str, Any] | None:
        """The stored result of ``key``, or None if it is missing. A corrupt unit gives a
        :class:`UnitFileWarning` and None, so it is recomputed."""
        jpath, npath = self._paths(key)
        if not jpath.exists():
            return None
        try:
            doc = json.loads(jpath.read_text())
            result = dict(doc["result"])
            with np.load(npath, allow_pickle=False) as npz:
                for name in doc["arrays"]:
                    result[name] = np.array(npz[name])
        except Exception as exc:  # any corruption: recompute the unit
            warnings.warn(
                f"unit {key!r} in {self.units_dir} is corrupt ({type(exc).__name__}: {exc}); "
                "recomputing it",
                UnitFileWarning,
                stacklevel=2,
            )
            return None
        return result

    def unit_meta(self, key: str) -> dict[str, Any] | None:
        """The stored metadata (seed, timing) of a finished unit."""
        jpath, _ = self._paths(key)
        try:
            meta = json.loads(jpath.read_text())["meta"]
        except (OSError, ValueError, KeyError, TypeError, RecursionError):
            return None
        return meta if isinstance(meta, dict) else None
