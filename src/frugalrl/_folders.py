"""Output folders of the commands: one exclusive lock per folder, and the refusal to write into a
folder that holds someone else's files.

:class:`FolderLock` is a ``flock`` on the folder's :data:`LOCK_NAME` file, released by the kernel
when the process ends (even on ``SIGKILL``), so a second frugalrl run into the same folder fails at
once. :func:`check_out_folder` refuses a non-empty folder that is not the command's own earlier
output unless ``force``; :func:`hold_out_folders` holds the locks of several folders for a
``with`` block. ``frugalrl run`` (:class:`frugalrl.runner.RunStore`), ``frugalrl irl`` and
``frugalrl transfer`` all use them; this module sits below all three, so none imports upward.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import IO

from frugalrl._io import output_error
from frugalrl.errors import ConfigError, OutputError

try:
    import fcntl
except ImportError:  # pragma: no cover - not POSIX: folders are not locked
    fcntl = None  # type: ignore[assignment]

__all__ = ["LOCK_NAME", "FolderLock", "check_out_folder", "hold_out_folders"]

LOCK_NAME = ".frugalrl.lock"
"""Name of the lock file inside a run folder."""


def _missing_dirs(root: Path) -> list[Path]:
    """``root`` and those of its parents that do not exist yet, innermost first."""
    missing = []
    for folder in (root, *root.parents):
        if folder.exists():
            break
        missing.append(folder)
    return missing


def _same_file(fh: IO[bytes], path: Path) -> bool:
    """Whether the open file ``fh`` is still the file at ``path`` (not removed or replaced)."""
    try:
        a, b = os.fstat(fh.fileno()), os.stat(path)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


class FolderLock:
    """The exclusive lock of an output folder: a ``flock`` on its :data:`LOCK_NAME` file, held by
    one frugalrl run while it writes there (the kernel releases it when the process ends, even on
    ``SIGKILL``). A second lock of the same folder fails at once with :class:`OutputError`.

    It remembers what :meth:`acquire` created (the folder and missing parents, the lock file), so
    :meth:`release` with ``discard`` can remove exactly that, and nothing that existed before.
    """

    def __init__(self, root: str | os.PathLike[str]) -> None:
        self.root = Path(root)
        self._fh: IO[bytes] | None = None
        self._created_dirs: list[Path] = []
        self._created_file = False

    @property
    def held(self) -> bool:
        """Whether this lock is held."""
        return self._fh is not None

    @property
    def path(self) -> Path:
        """Path of the lock file."""
        return self.root / LOCK_NAME

    def acquire(self) -> None:
        """Create the folder if needed and take its lock, or raise :class:`OutputError` at once if
        another run holds it."""
        if self._fh is not None:
            return
        created = _missing_dirs(self.root)
        try:
            self.root.mkdir(parents=True, exist_ok=True)
            existed = self.path.exists()
        except OSError as exc:
            raise output_error(self.root, exc) from None
        try:
            fh = self._lock_file()
        except BaseException:
            for folder in created:
                with contextlib.suppress(OSError):
                    folder.rmdir()  # only if empty
            raise
        with contextlib.suppress(OSError):
            fh.truncate(0)
            fh.write(str(os.getpid()).encode())
            fh.flush()
        self._fh, self._created_dirs, self._created_file = fh, created, not existed

    def _lock_file(self) -> IO[bytes]:
        """Open and lock the lock file. A run that ends removes the lock file it created, so
        retry on the new file if the one locked here was removed meanwhile (a lock on a removed
        file guards nothing)."""
        for _ in range(100):
            fh = self._open_and_lock()
            if fcntl is None or _same_file(fh, self.path):
                return fh
            fh.close()
        raise OutputError(  # pragma: no cover - the lock file keeps being replaced
            f"cannot lock {self.path}: it keeps being replaced; try again"
        )

    def _open_and_lock(self) -> IO[bytes]:
        try:
            fh = open(self.path, "a+b")  # noqa: SIM115 - held until release()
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
        return fh

    def release(self, *, discard: bool = False) -> None:
        """Release the lock. The lock file stays (it is harmless), unless ``discard``: then the
        lock file and the folders that :meth:`acquire` created are removed where nothing else
        is in them."""
        fh = self._fh
        if fh is None:
            return
        with contextlib.suppress(OSError):
            fh.truncate(0)
        if discard and self._created_file:
            with contextlib.suppress(OSError):
                self.path.unlink()  # while still locked: see acquire()
        fh.close()  # closing the descriptor releases the flock
        self._fh = None
        if discard:
            for folder in self._created_dirs:
                with contextlib.suppress(OSError):
                    folder.rmdir()  # only if empty


def _names_besides_lock(root: Path) -> list[str]:
    """Names in the folder ``root`` other than the lock file."""
    try:
        return [p.name for p in root.iterdir() if p.name != LOCK_NAME]
    except OSError as exc:
        raise ConfigError(f"cannot read --out {root}: {exc.strerror or exc}") from None


def _is_previous_output(folder: Path, is_own: Callable[[Path], bool]) -> bool:
    """Whether ``folder`` is empty (a lock file aside), a previous output (``is_own``), or only
    holds ``seed=S`` folders that are (the layout of a run with several seeds)."""
    names = _names_besides_lock(folder)
    if not names or is_own(folder):
        return True
    return all(name.startswith("seed=") and (folder / name).is_dir() for name in names) and all(
        _is_previous_output(folder / name, is_own) for name in names
    )


def check_out_folder(
    root: str | os.PathLike[str],
    *,
    force: bool,
    is_own: Callable[[Path], bool],
    what: str,
) -> None:
    """Refuse an existing folder ``root`` that holds files (a lock file aside) and is not a
    previous output of ``what`` (``is_own(root)`` false, nor only ``seed=S`` folders that are),
    unless ``force``: its files would be overwritten. A path that is not a folder is left to the
    caller.

    Raises:
        ConfigError: with the fix (another folder, or ``--force``).
    """
    folder = Path(root)
    if force or not folder.is_dir():
        return
    if not _is_previous_output(folder, is_own):
        raise ConfigError(
            f"--out {folder} holds files that are not a {what} output; choose another "
            "folder or pass --force to write into it"
        )


@contextlib.contextmanager
def hold_out_folders(roots: Sequence[str | os.PathLike[str]]) -> Iterator[list[FolderLock]]:
    """Hold the locks of the output folders ``roots`` for the ``with`` block (a second run into
    one of them fails at once with :class:`OutputError`). If the block raises, what taking the
    locks created (folders, lock files) is removed again where nothing else was written there."""
    locks: list[FolderLock] = []
    try:
        for root in roots:
            lock = FolderLock(root)
            lock.acquire()
            locks.append(lock)
        yield locks
    except BaseException:
        for lock in reversed(locks):
            lock.release(discard=True)
        raise
    for lock in reversed(locks):
        lock.release()
