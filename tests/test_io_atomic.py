"""frugalrl._io: atomic writes honour the umask, fail with one-line errors and leave the target
as it was; read_json turns every broken file into a DataFormatError."""

from __future__ import annotations

import errno
import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from frugalrl._io import (
    atomic_save_npz,
    atomic_write_json,
    atomic_write_text,
    read_json,
    to_jsonable,
)
from frugalrl.errors import DataFormatError, FrugalError, OutputError


@pytest.mark.parametrize("umask", [0o022, 0o077, 0o002, 0o027])
def test_files_get_the_mode_the_umask_asks_for(tmp_path: Path, umask: int) -> None:
    old = os.umask(umask)
    try:
        atomic_write_text(tmp_path / "a.txt", "x")
        atomic_save_npz(tmp_path / "b.npz", x=np.zeros(3))
        atomic_write_text(tmp_path / "a.txt", "overwritten")  # replacing keeps the rule
    finally:
        os.umask(old)
    for name in ("a.txt", "b.npz"):
        mode = stat.S_IMODE((tmp_path / name).stat().st_mode)
        assert mode == 0o666 & ~umask, f"{name}: {oct(mode)}"


def test_full_disk_is_a_clear_error_and_the_old_file_survives(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "results.json"
    atomic_write_json(target, {"old": 1})
    before = target.read_bytes()

    def no_space(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", no_space)
    with pytest.raises(OutputError, match="No space left on device; free some disk space") as ei:
        atomic_write_json(target, {"new": 2})
    assert "\n" not in str(ei.value)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.json"]  # no temp file left


def test_unwritable_places_are_output_errors(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(OutputError, match="Not a directory"):
        atomic_write_text(blocker / "sub" / "a.txt", "x")
    with pytest.raises(OutputError, match="not a file path"):
        atomic_write_text("", "x")
    assert blocker.read_text() == "x"


def test_errors_from_the_writer_pass_through_unchanged(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match="dtype object"):
        atomic_save_npz(tmp_path / "x.npz", x=np.array([object()]))
    assert not list(tmp_path.iterdir())


def _deep(depth: int) -> list[object]:
    root: list[object] = []
    node = root
    for _ in range(depth):
        child: list[object] = []
        node.append(child)
        node = child
    return root


def test_deeply_nested_values_are_refused_before_writing(tmp_path: Path) -> None:
    deep = _deep(100_000)
    with pytest.raises(OutputError, match="nested too deeply"):
        to_jsonable({"x": deep})
    with pytest.raises(OutputError, match="nested too deeply"):
        atomic_write_json(tmp_path / "deep.json", deep)
    assert not (tmp_path / "deep.json").exists()


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        (b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),
        (b"{not json", "Expecting property name"),
        (b"\xff\xfe\x00garbage", "codec"),
        (b"", "Expecting value"),
    ],
)
def test_read_json_turns_broken_files_into_data_format_errors(
    tmp_path: Path, content: bytes, reason: str
) -> None:
    path = tmp_path / "m.json"
    path.write_bytes(content)
    with pytest.raises(DataFormatError, match=reason) as ei:
        read_json(path, what="manifest")
    assert str(ei.value).startswith("manifest ")
    assert "\n" not in str(ei.value)


def test_read_json_reads_and_names_missing_files(tmp_path: Path) -> None:
    (tmp_path / "ok.json").write_text(json.dumps({"a": [1, 2]}))
    assert read_json(tmp_path / "ok.json") == {"a": [1, 2]}
    with pytest.raises(FrugalError, match="No such file"):
        read_json(tmp_path / "missing.json")
