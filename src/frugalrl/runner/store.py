"""Crash-safe storage of a run: a manifest and one atomically written file pair per finished unit.

Layout of ``--out DIR``::

    manifest.json         experiment, config, config hash, frugalrl version
    units/<key>.npz       the unit's numpy arrays (written first)
    units/<key>.json      the unit's other values, seed, timing (written last: the commit marker)

A unit counts as finished only when its JSON exists and both files load; a unit killed mid-write
leaves at most a temporary file, which is ignored.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from frugalrl._io import atomic_save_npz, atomic_write_json
from frugalrl.errors import ConfigError, DataFormatError

__all__ = ["RunStore", "UnitFileWarning"]

MANIFEST_VERSION = 1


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
        self.root = Path(root)
        self.units_dir = self.root / "units"

    @property
    def manifest_path(self) -> Path:
        """Path of ``manifest.json``."""
        return self.root / "manifest.json"

    def check_writable(self) -> None:
        """Raise :class:`ConfigError` if the folder cannot be created or written."""
        try:
            self.units_dir.mkdir(parents=True, exist_ok=True)
            probe = self.root / ".write-test"
            probe.write_bytes(b"")
            probe.unlink()
        except OSError as exc:
            raise ConfigError(
                f"cannot write to output folder {self.root}: {exc.strerror}"
            ) from None

    def read_manifest(self) -> dict[str, Any] | None:
        """The stored manifest, or None if there is none."""
        if not self.manifest_path.exists():
            return None
        try:
            data = json.loads(self.manifest_path.read_text())
        except (OSError, ValueError) as exc:
            raise DataFormatError(
                f"{self.manifest_path} is corrupt ({exc}); delete the folder or use --force"
            ) from None
        if not isinstance(data, dict):
            raise DataFormatError(f"{self.manifest_path} is not a manifest")
        return data

    def open(self, manifest: dict[str, Any], *, resume: bool, force: bool) -> None:
        """Prepare the folder for a run with ``manifest``.

        An existing run of a different experiment or config is refused unless ``force`` (which
        discards its units). An existing run of the same config is refused unless ``resume`` or
        ``force``, so results are never silently mixed or overwritten.
        """
        self.check_writable()
        old = self.read_manifest()
        if old is not None and not force:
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
            for path in self.units_dir.glob("*"):
                path.unlink()
        atomic_write_json(self.manifest_path, {"manifest_version": MANIFEST_VERSION, **manifest})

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
        except (OSError, ValueError, KeyError):
            return None
        return meta if isinstance(meta, dict) else None
