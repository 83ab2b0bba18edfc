"""Atomic file writing: every file frugalrl writes goes to a temporary file in the same folder
first and is renamed into place, so an interrupted write never leaves a partial file.

Files get the usual mode of a new file (``0o666`` minus the process umask), as if written with
``open(path, "w")``. A failed write (no space left, no permission, a file where a folder should
be) raises :class:`~frugalrl.errors.OutputError` with a one-line message, and leaves ``path`` as it
was. :func:`read_json` reads a JSON file and turns every way it can be broken into a
:class:`~frugalrl.errors.DataFormatError`; :func:`read_bounded` reads any file frugalrl loads with
a size limit, refusing devices (``/dev/zero``), FIFOs and folders before reading a byte.
"""

from __future__ import annotations

import contextlib
import errno
import io
import json
import math
import os
import secrets
import stat
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

import numpy as np

from frugalrl.errors import DataFormatError, FrugalError, OutputError

__all__ = [
    "MAX_JSON_BYTES",
    "MAX_WEIGHTS_BYTES",
    "atomic_open",
    "atomic_save_npz",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_text",
    "npy_claim",
    "output_error",
    "read_bounded",
    "read_json",
    "to_jsonable",
]

_NO_SPACE = (errno.ENOSPC, errno.EDQUOT)

MAX_JSON_BYTES = 64 * 2**20
"""Default size limit of a JSON file read by :func:`read_json` (metadata, manifests, results)."""
MAX_WEIGHTS_BYTES = 2**30
"""Size limit of a weights or arrays file (``weights.pt``, an IRL result's ``.npz``)."""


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


class _UnreadableError(Exception):
    """Why a file cannot be read (internal: turned into a :class:`DataFormatError`)."""


def _file_kind(mode: int) -> str:
    """What a non-regular file is, for messages."""
    for test, kind in (
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return kind
    return "a special file"


def _size_text(n: int) -> str:
    """``n`` bytes as a short text (``"16 MiB"``, ``"300 bytes"``)."""
    if n >= 2**30:
        return f"{n / 2**30:.3g} GiB"
    if n >= 2**20:
        return f"{n / 2**20:.3g} MiB"
    return f"{n} bytes"


def _check_regular(mode: int, size: int, max_bytes: int) -> None:
    """Refuse (:class:`_UnreadableError`) a non-regular file or one over ``max_bytes``."""
    if not stat.S_ISREG(mode):
        raise _UnreadableError(
            f"it is {_file_kind(mode)}, not a regular file; pass the path of a saved file"
        )
    if size > max_bytes:
        raise _UnreadableError(
            f"it is {_size_text(size)}, more than the {_size_text(max_bytes)} limit for such a "
            "file: it is not a file frugalrl wrote, or it is damaged"
        )


def _read_at_most(fh: IO[bytes], limit: int, hint: int) -> bytes:
    """Up to ``limit`` bytes of ``fh``: a first read of ``hint`` bytes (the expected size), then
    1 MiB chunks, so memory never exceeds what was actually read."""
    parts = [fh.read(min(hint, limit))]
    total = len(parts[0])
    while total < limit:
        chunk = fh.read(min(2**20, limit - total))
        if not chunk:
            break
        parts.append(chunk)
        total += len(chunk)
    return parts[0] if len(parts) == 1 else b"".join(parts)


def _bounded_bytes(name: str, max_bytes: int) -> bytes:
    """The bytes of the regular file ``name`` (at most ``max_bytes``); raises
    :class:`_UnreadableError` with the reason otherwise."""
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    flags |= getattr(os, "O_BINARY", 0)
    try:
        st = os.stat(name)  # follows symlinks: a link to /dev/zero is a character device
        _check_regular(st.st_mode, st.st_size, max_bytes)
        # O_NONBLOCK: if the path was swapped for a FIFO since the stat, open does not block.
        with os.fdopen(os.open(name, flags), "rb") as fh:
            st = os.fstat(fh.fileno())
            _check_regular(st.st_mode, st.st_size, max_bytes)
            data = _read_at_most(fh, max_bytes + 1, st.st_size + 1)
    except OSError as exc:
        raise _UnreadableError(exc.strerror or str(exc).splitlines()[0]) from None
    if len(data) > max_bytes:
        raise _UnreadableError(
            f"it grew past the {_size_text(max_bytes)} limit while being read; read it again "
            "once it is complete"
        )
    return data


def _check_limit(max_bytes: int) -> None:
    if isinstance(max_bytes, bool) or not isinstance(max_bytes, int) or max_bytes < 0:
        raise ValueError(f"max_bytes must be an integer >= 0, got {max_bytes!r}")


def read_bounded(path: str | os.PathLike[str], *, max_bytes: int, what: str = "file") -> bytes:
    """The bytes of the regular file ``path``, at most ``max_bytes`` of them.

    A path that is not a regular file once symlinks are followed (a folder, ``/dev/zero``, a
    FIFO, a socket) is refused before it is opened, and checked again on the opened file; a file
    larger than ``max_bytes`` is refused by its size, and at most ``max_bytes + 1`` bytes are
    read, so a file growing while it is read cannot exhaust memory. Every failure, ``OSError``
    included, is a one-line :class:`DataFormatError` naming ``what`` the file is:
    ``"<what> <path> cannot be read: <reason>"``.
    """
    _check_limit(max_bytes)
    name = os.fspath(path)
    try:
        return _bounded_bytes(name, max_bytes)
    except _UnreadableError as exc:
        raise DataFormatError(f"{what} {name} cannot be read: {exc}") from None


def read_json(
    path: str | os.PathLike[str], *, what: str = "file", max_bytes: int = MAX_JSON_BYTES
) -> Any:
    """The JSON value stored in ``path``. A missing, unreadable, non-regular (``/dev/zero``),
    larger than ``max_bytes``, non-UTF-8, invalid or too deeply nested file raises
    :class:`DataFormatError` naming ``what`` it is (e.g. ``"manifest"``)."""
    _check_limit(max_bytes)
    try:
        return json.loads(_bounded_bytes(os.fspath(path), max_bytes).decode("utf-8"))
    except RecursionError:
        reason = "it is nested too deeply"
    except (_UnreadableError, ValueError) as exc:  # ValueError: UnicodeDecode, JSONDecode
        reason = str(exc).splitlines()[0]
    raise DataFormatError(f"{what} {os.fspath(path)} cannot be read as JSON: {reason}")


def npy_claim(member: IO[bytes]) -> tuple[tuple[int, ...], np.dtype[Any], int] | None:
    """The shape, dtype and byte count an ``.npy`` stream's header claims, read without
    allocating the array; the stream is left at the start of the data. None: a ``.npy`` format
    version other than 1.0 and 2.0 (the ones numpy writes).

    Raises:
        ValueError: the header is malformed.
    """
    version = np.lib.format.read_magic(member)
    if version == (1, 0):
        shape, _, dtype = np.lib.format.read_array_header_1_0(member)
    elif version == (2, 0):
        shape, _, dtype = np.lib.format.read_array_header_2_0(member)
    else:
        return None
    dims = tuple(int(d) for d in shape)
    return dims, dtype, math.prod(dims) * int(dtype.itemsize)


def atomic_save_npz(path: str | os.PathLike[str], **arrays: Any) -> None:
    """``np.savez_compressed`` to ``path`` atomically. Object arrays are refused, so the file
    loads without pickle."""
    for name, value in arrays.items():
        if np.asarray(value).dtype == object:
            raise TypeError(f"array {name!r} has dtype object; it cannot be saved without pickle")
    buf = io.BytesIO()
    np.savez_compressed(buf, **arrays)
    atomic_write_bytes(path, buf.getvalue())
