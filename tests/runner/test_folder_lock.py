"""The output-folder lock shared by ``frugalrl run``, ``irl`` and ``transfer``: one holder at a
time, and a discarded lock removes what it created and nothing else."""

from __future__ import annotations

import os
from pathlib import Path
from typing import IO

import pytest

from frugalrl.errors import ConfigError, OutputError
from frugalrl.runner.store import (
    LOCK_NAME,
    FolderLock,
    check_out_folder,
    hold_out_folders,
)


def test_one_holder_at_a_time_with_its_pid(tmp_path: Path) -> None:
    first, second = FolderLock(tmp_path), FolderLock(tmp_path)
    first.acquire()
    assert first.held and (tmp_path / LOCK_NAME).read_text() == str(os.getpid())
    with pytest.raises(OutputError, match=rf"in use by another frugalrl run \(pid {os.getpid()}\)"):
        second.acquire()
    assert not second.held
    first.release()
    second.acquire()
    second.release()
    assert (tmp_path / LOCK_NAME).exists()  # a plain release keeps the (harmless) lock file


def test_discard_removes_only_what_the_lock_created(tmp_path: Path) -> None:
    lock = FolderLock(tmp_path / "a" / "b")
    lock.acquire()
    lock.release(discard=True)
    assert list(tmp_path.iterdir()) == []  # both folders and the lock file
    (tmp_path / "kept").mkdir()
    (tmp_path / "kept" / LOCK_NAME).write_text("")
    lock = FolderLock(tmp_path / "kept")
    lock.acquire()
    lock.release(discard=True)
    assert [p.name for p in (tmp_path / "kept").iterdir()] == [LOCK_NAME]
    lock = FolderLock(tmp_path / "written")
    lock.acquire()
    (tmp_path / "written" / "result.txt").write_text("x")
    lock.release(discard=True)
    assert [p.name for p in (tmp_path / "written").iterdir()] == ["result.txt"]


def test_a_lock_file_removed_while_locking_is_locked_again(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A run that ends removes the lock file it created; a run that had opened that file just
    before must not hold a lock on a removed file (which would guard nothing)."""
    real = FolderLock._open_and_lock
    calls: list[int] = []

    def removed_after_first_lock(self: FolderLock) -> IO[bytes]:
        fh = real(self)
        calls.append(1)
        if len(calls) == 1:
            self.path.unlink()
        return fh

    monkeypatch.setattr(FolderLock, "_open_and_lock", removed_after_first_lock)
    lock = FolderLock(tmp_path)
    lock.acquire()
    monkeypatch.undo()
    assert len(calls) == 2 and (tmp_path / LOCK_NAME).exists()
    with pytest.raises(OutputError, match="in use"):
        FolderLock(tmp_path).acquire()
    lock.release()


def test_hold_out_folders_discards_on_an_error_only(tmp_path: Path) -> None:
    folders = [tmp_path / "x" / "seed=1", tmp_path / "x" / "seed=2"]
    with pytest.raises(RuntimeError), hold_out_folders(folders) as locks:
        assert all(lock.held for lock in locks)
        raise RuntimeError("the run failed")
    assert not (tmp_path / "x").exists()
    with hold_out_folders(folders):
        pass
    assert all((f / LOCK_NAME).exists() for f in folders)
    (tmp_path / "busy").mkdir()
    holder = FolderLock(tmp_path / "busy")
    holder.acquire()
    with (
        pytest.raises(OutputError, match="in use"),
        hold_out_folders([tmp_path / "y", holder.root]),
    ):
        pass
    assert not (tmp_path / "y").exists()  # the lock taken before the refusal is discarded
    holder.release()


def test_check_out_folder(tmp_path: Path) -> None:
    def is_own(folder: Path) -> bool:
        return (folder / "ours.json").exists()

    def check(folder: Path, force: bool = False) -> None:
        check_out_folder(folder, force=force, is_own=is_own, what="frugalrl test")

    check(tmp_path / "missing")
    (tmp_path / LOCK_NAME).write_text("")
    check(tmp_path)  # a lock file alone is not someone else's file
    (tmp_path / "seed=1").mkdir()
    (tmp_path / "seed=1" / "ours.json").write_text("{}")
    check(tmp_path)  # the layout of a run with several seeds
    (tmp_path / "seed=2").mkdir()
    (tmp_path / "seed=2" / "theirs.txt").write_text("")
    with pytest.raises(ConfigError, match=r"not a frugalrl test output.*--force"):
        check(tmp_path)
    check(tmp_path, force=True)
    (tmp_path / "ours.json").write_text("{}")
    check(tmp_path)
