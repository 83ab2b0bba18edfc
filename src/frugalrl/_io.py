"""Atomic file writing: every file frugalrl writes goes to a temporary file in the same folder
first and is renamed into place, so an interrupted write never leaves a partial file.

Files get the usual mode of a new file (``0o666`` minus the process umask), as if written with
``open(path, "w")``. A failed write (no space left, no permission, a file where a folder should
be) raises :class:`~frugalrl.errors.OutputError` with a one-line message, and leaves ``path`` as it
was. :func:`read_json` reads a JSON file and turns every way it can be broken into a
:class:`~frugalrl.errors.DataFormatError`.
"""

from __future__ import annotations

import contextlib
import errno
import io
import json
import math
import os
import secrets
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from frugalrl.errors import DataFormatError, FrugalError, OutputError

__all__ = [
    "atomic_open",
    "atomic_save_npz",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "output_error",
    "read_json",
    "to_jsonable",
]

_NO_SPACE = (errno.ENOSPC, errno.EDQUOT)


def output_error(path: str | os.PathLike[str], exc: OSError) -> OutputError:
    """A one-line :class:`OutputError` for an ``OSError`` met while writing ``path``."""
    reason = exc.strerror or str(exc)
    if exc.errno in _NO_SPACE:
        fix = "free some disk space or write to another folder"
    elif exc.errno in (errno.EACCES, errno.EPERM, errno.EROFS):
        fix = "choose a folder you can write to"
    elif exc.errno in (errno.ENOTDIR, errno.EEXIST):
        fix = "a file is in the way of a folder there; choose another path"
    else:
        fix = "check the path and try again"
    return OutputError(f"cannot write {os.fspath(path)}: {reason}; {fix}")


def _create_temp(target: Path) -> tuple[int, Path]:
    # os.open with mode 0o666 lets the kernel apply the umask, like open(path, "w") does
    # (tempfile.mkstemp would force 0o600, and the rename would keep it).
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        tmp = target.parent / f".{target.name[:200]}.{secrets.token_hex(6)}.tmp"
        try:
            return os.open(tmp, flags, 0o666), tmp
        except FileExistsError:
            continue
    raise FileExistsError(errno.EEXIST, "no free temporary file name", str(target))


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "wb") -> Iterator[IO[Any]]:
    """Open a temporary file next to ``path`` for writing; on success rename it to ``path``.

    On any exception the temporary file is removed and ``path`` is left untouched.
    """
    if mode not in ("w", "wb"):
        raise ValueError("atomic_open supports modes 'w' and 'wb'")
    target = Path(path)
    if os.fspath(path) == "" or target.name == "":
        raise OutputError(f"cannot write {os.fspath(path)!r}: it is not a file path")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = _create_temp(target)
    except OSError as exc:
        if isinstance(exc, FrugalError):
            raise
        raise output_error(target, exc) from None
    try:
        fh: IO[Any] = os.fdopen(fd, "wb") if mode == "wb" else os.fdopen(fd, "w", encoding="utf-8")
        with fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, FrugalError):
            raise output_error(target, exc) from None
        raise


def to_jsonable(obj: Any) -> Any:
    """``obj`` with tuples as lists, numpy arrays and scalars as Python values, and non-finite
    floats as ``"inf"`` / ``"-inf"`` (NaN as ``None``), so ``json.dumps(allow_nan=False)``
    accepts it. Nesting deeper than Python's recursion limit raises :class:`OutputError`."""
    try:
        return _jsonable(obj)
    except RecursionError:
        raise OutputError(
            "a value to be written as JSON is nested too deeply; flatten it"
        ) from None


def _jsonable(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return _jsonable(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    return obj


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_open(path, "w") as fh:
        fh.write(text)


def atomic_write_json(path: str | os.PathLike[str], obj: Any) -> None:
    """Write ``obj`` as indented JSON to ``path`` atomically (NaN/inf are refused; nesting
    deeper than Python's recursion limit raises :class:`OutputError`)."""
    try:
        text = json.dumps(obj, indent=2, allow_nan=False)
    except RecursionError:
        raise OutputError(
            f"cannot write {os.fspath(path)}: the value is nested too deeply for JSON; flatten it"
        ) from None
    atomic_write_text(path, text + "\n")


def read_json(path: str | os.PathLike[str], *, what: str = "file") -> Any:
    """The JSON value stored in ``path``. A missing, unreadable, non-UTF-8, invalid or too deeply
    nested file raises :class:`DataFormatError` naming ``what`` it is (e.g. ``"manifest"``)."""
    try:
        with open(path, encoding="utf-8") as fh:
            return json.load(fh)
    except RecursionError:
        reason = "it is nested too deeply"
    except (OSError, ValueError) as exc:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
        reason = getattr(exc, "strerror", None) or str(exc).splitlines()[0]
    raise DataFormatError(f"{what} {os.fspath(path)} cannot be read as JSON: {reason}")


def atomic_save_npz(path: str | os.PathLike[str], **arrays: Any) -> None:
    """``np.savez_compressed`` to ``path`` atomically. Object arrays are refused, so the file
    loads without pickle."""
    for name, value in arrays.items():
        if np.asarray(value).dtype == object:
            raise TypeError(f"array {name!r} has dtype object; it cannot be saved without pickle")
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())
