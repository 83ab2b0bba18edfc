"""The output folder: one run at a time (flock), a user's folder is never overwritten without
--force, and every way the folder can be unusable is a one-line error that changes nothing."""

from __future__ import annotations

import errno
import json
import os
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

from frugalrl.cli import main
from frugalrl.errors import ConfigError, DataFormatError, FrugalError, OutputError
from frugalrl.experiments.selftest import SelftestConfig
from frugalrl.runner import RunStore, run_experiment
from frugalrl.runner.store import LOCK_NAME, is_run_folder


def _run(out: Path | str, **kw: object) -> object:
    return run_experiment("selftest", SelftestConfig(), out, backend="serial", progress=False, **kw)


def _snapshot(root: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name != LOCK_NAME
    }


def test_a_locked_folder_is_refused_at_once_even_with_force(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import fcntl

    _run(tmp_path)
    before = _snapshot(tmp_path)
    holder = RunStore(tmp_path)
    holder.acquire_lock()
    # "At once" without a clock: every lock attempt is non-blocking and nothing waits or retries.
    real_flock = fcntl.flock
    modes: list[int] = []

    def spy(fd: int, op: int) -> None:
        modes.append(op)
        real_flock(fd, op)

    def no_sleep(_: float) -> None:
        raise AssertionError("the refusal must not wait")

    monkeypatch.setattr(fcntl, "flock", spy)
    monkeypatch.setattr(time, "sleep", no_sleep)
    try:
        for kw in ({"force": True}, {"resume": True}):
            with pytest.raises(
                OutputError, match=rf"in use by another frugalrl run \(pid {os.getpid()}\)"
            ):
                _run(tmp_path, **kw)
        exclusive = [op for op in modes if op & fcntl.LOCK_EX]
        assert exclusive and all(op & fcntl.LOCK_NB for op in exclusive)
    finally:
        holder.close()
    assert _snapshot(tmp_path) == before
    assert _run(tmp_path, resume=True).n_computed == 0  # type: ignore[attr-defined]


@pytest.mark.slow
def test_a_running_run_locks_its_folder(tmp_path: Path) -> None:
    """A second run with --force into the folder of a running CLI run fails at once and does
    not disturb it."""
    out = tmp_path / "run"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "frugalrl.cli",
            "run",
            "selftest",
            "--set",
            "sleep=0.4",
            "--out",
            str(out),
            "--backend",
            "serial",
            "--no-progress",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.time() + 60
        while time.time() < deadline and not (out / "manifest.json").exists():
            time.sleep(0.05)
        assert (out / "manifest.json").exists()
        with pytest.raises(OutputError, match="in use by another frugalrl run"):
            run_experiment(
                "selftest",
                SelftestConfig(n_draws=9),
                out,
                backend="serial",
                force=True,
                progress=False,
            )
        assert proc.wait(timeout=60) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
    doc = json.loads((out / "results.json").read_text())
    assert doc["config"]["n_draws"] == SelftestConfig().n_draws
    assert len(list((out / "units").glob("*.json"))) == 6


def test_a_folder_that_is_not_a_run_is_refused_without_force(tmp_path: Path) -> None:
    user = tmp_path / "mine"
    user.mkdir()
    (user / "results.json").write_text("my own results\n")
    assert not is_run_folder(user)
    with pytest.raises(ConfigError, match=r"not a frugalrl run folder.*--force"):
        _run(user)
    assert sorted(p.name for p in user.iterdir()) == ["results.json"]  # not even a lock file
    assert (user / "results.json").read_text() == "my own results\n"
    assert (
        main(["run", "selftest", "--out", str(user), "--backend", "serial", "--no-progress"]) == 2
    )
    _run(user, force=True)  # an explicit --force writes into it
    assert json.loads((user / "results.json").read_text())["experiment"] == "selftest"


def test_empty_and_fresh_folders_are_run_folders(tmp_path: Path) -> None:
    assert is_run_folder(tmp_path / "new")
    (tmp_path / "empty").mkdir()
    assert is_run_folder(tmp_path / "empty")
    _run(tmp_path / "empty")
    assert is_run_folder(tmp_path / "empty")


def test_bad_out_paths_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(ConfigError, match="empty"):
        _run("")
    a_file = tmp_path / "f.txt"
    a_file.write_text("keep")
    with pytest.raises(OutputError, match="is an existing file"):
        _run(a_file)
    assert a_file.read_text() == "keep"
    run = ["--backend", "serial", "--no-progress"]
    for argv in (
        ["run", "selftest", "--out", "", *run],
        ["run", "selftest", "--out", str(a_file), *run],
        ["run", "selftest", "--out", str(a_file / "below"), *run],
        ["report", str(tmp_path), "--output", ""],
    ):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("frugalrl: error: ") and err.count("\n") == 1, err
    assert a_file.read_text() == "keep"


def test_force_on_unwritable_units_changes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _run(tmp_path)
    before = _snapshot(tmp_path)
    real_open = os.open

    def deny_units(path: object, flags: int, mode: int = 0o777, **kw: object) -> int:
        if Path(str(path)).parent.name == "units":
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real_open(path, flags, mode, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(os, "open", deny_units)
    with pytest.raises(OutputError, match="units: Permission denied; choose a folder"):
        _run(tmp_path, force=True)
    monkeypatch.undo()
    assert _snapshot(tmp_path) == before


def test_full_disk_is_a_clear_error_and_keeps_the_outputs(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _run(tmp_path)
    before = _snapshot(tmp_path)

    def no_space(fd: int) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", no_space)
    with pytest.raises(OutputError, match="No space left on device"):
        _run(tmp_path, resume=True)
    monkeypatch.undo()
    assert _snapshot(tmp_path) == before
    assert not [p for p in tmp_path.rglob("*.tmp")]


def test_deeply_nested_or_broken_manifest_is_a_clear_error(tmp_path: Path) -> None:
    _run(tmp_path)
    (tmp_path / "manifest.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(DataFormatError, match="nested too deeply; delete the folder or use"):
        _run(tmp_path, resume=True)
    (tmp_path / "manifest.json").write_text('{"manifest_version": 1, "experiment": [')
    with pytest.raises(DataFormatError, match="cannot be read as JSON"):
        _run(tmp_path, resume=True)
    assert _run(tmp_path, force=True).n_computed == 6  # type: ignore[attr-defined]


def test_outputs_honour_the_umask(tmp_path: Path) -> None:
    old = os.umask(0o022)
    try:
        _run(tmp_path)
    finally:
        os.umask(old)
    for name in ("results.json", "summary.md", "manifest.json", "units.csv"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o644, name


def test_errors_are_frugal_errors() -> None:
    assert issubclass(OutputError, FrugalError) and issubclass(OutputError, OSError)
