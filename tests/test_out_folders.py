"""``frugalrl irl`` and ``frugalrl transfer`` lock their output folder for the whole run, as
``frugalrl run`` does, and refuse a folder of someone else's files without --force (issue 19):
two runs into one folder used to both exit 0, the last writer's files remaining."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from frugalrl.cli import main
from frugalrl.data import Triplets, save_npz
from frugalrl.errors import OutputError, ParameterError
from frugalrl.irl.entry import add_arguments, write_scalar_lqg_demo
from frugalrl.irl.entry import main as irl_main
from frugalrl.runner.store import LOCK_NAME, RunStore

IRL_TOML = """
[data]
path = "demo.npz"

[reward_features]
name = "frugalrl.irl.entry:lqg_reward_features"
A = 1.0
B = 1.0
Q = 1.0
R = 1.0

[solver]
n_gammas = 5
n_thetas = 5
max_iter = 3
"""


@pytest.fixture
def irl_config(tmp_path: Path) -> str:
    write_scalar_lqg_demo(tmp_path / "demo.npz")
    path = tmp_path / "irl.toml"
    path.write_text(IRL_TOML, encoding="utf-8")
    return str(path)


@pytest.fixture
def transfer_data(tmp_path: Path, rng: np.random.Generator) -> list[str]:
    for name, n, d in (("src", 60, 3), ("tgt", 40, 2)):
        s, a = rng.uniform(-1, 1, (n, d)), rng.uniform(-1, 1, (n, 1))
        save_npz(tmp_path / f"{name}.npz", Triplets(s, a, 0.9 * s + 0.1 * a))
    return ["--source", str(tmp_path / "src.npz"), "--target", str(tmp_path / "tgt.npz")]


@pytest.fixture
def stub_irl(monkeypatch: pytest.MonkeyPatch) -> list[Path]:
    """Stub the solve and the writer of ``frugalrl irl``; records the folders written, and
    checks that each is locked while the run works in it."""
    import frugalrl.irl.entry as entry

    written: list[Path] = []

    def fake_write(cfg: Any, out: Any, out_dir: Path) -> list[Path]:
        _assert_locked(out_dir)
        (out_dir / "results.json").write_text(json.dumps({"command": "frugalrl irl"}))
        written.append(out_dir)
        return []

    monkeypatch.setattr(entry, "run_config", lambda cfg, **_: cfg)
    monkeypatch.setattr(entry, "write_outputs", fake_write)
    monkeypatch.setattr(entry, "_print_result", lambda out, out_dir: None)
    return written


@pytest.fixture
def stub_transfer(monkeypatch: pytest.MonkeyPatch) -> list[Path]:
    """Stub the fit of ``frugalrl transfer`` the same way."""
    import frugalrl.transfer.entry as entry

    written: list[Path] = []

    def fake(sources: Any, target: Any, out: Any, **kwargs: Any) -> dict[str, Any]:
        _assert_locked(Path(out))
        report = {
            "command": "frugalrl transfer",
            "errors": {"persistence": {"median": 1.0}},
            "recommended_model": "x",
            "transfer_verdict": {},
            "seconds": 0.0,
        }
        (Path(out) / "results.json").write_text(json.dumps(report))
        written.append(Path(out))
        return report

    monkeypatch.setattr(entry, "run_transfer", fake)
    return written


def _assert_locked(folder: Path) -> None:
    """A second lock of ``folder`` fails at once: the run holds it."""
    with pytest.raises(OutputError, match="in use by another frugalrl run"):
        RunStore(folder).acquire_lock()


@pytest.fixture
def holder(tmp_path: Path) -> Iterator[tuple[Path, int]]:
    """Another process holding the lock of ``tmp_path / "out"`` (a running frugalrl run)."""
    out = tmp_path / "out"
    code = (
        "import sys\nfrom frugalrl.runner.store import RunStore\n"
        f"store = RunStore({str(out)!r})\nstore.acquire_lock()\nprint('locked', flush=True)\n"
        "sys.stdin.read()\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "locked"
        yield out, proc.pid
    finally:
        proc.kill()
        proc.wait()


def _one_line_error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.startswith("frugalrl: error: ") and err.count("\n") == 1, err
    return err


def test_irl_into_a_folder_in_use_fails_at_once(
    irl_config: str,
    holder: tuple[Path, int],
    stub_irl: list[Path],
    capsys: pytest.CaptureFixture[str],
) -> None:
    out, pid = holder
    for extra in ([], ["--force"], ["--seed-list", "1"]):
        assert main(["irl", "--config", irl_config, "--out", str(out), *extra]) == 2
        assert f"in use by another frugalrl run (pid {pid})" in _one_line_error(capsys)
    assert stub_irl == [] and sorted(p.name for p in out.iterdir()) == [LOCK_NAME]


def test_transfer_into_a_folder_in_use_fails_at_once(
    transfer_data: list[str],
    holder: tuple[Path, int],
    stub_transfer: list[Path],
    capsys: pytest.CaptureFixture[str],
) -> None:
    out, pid = holder
    for extra in ([], ["--force"]):
        assert main(["transfer", *transfer_data, "--out", str(out), *extra]) == 2
        assert f"in use by another frugalrl run (pid {pid})" in _one_line_error(capsys)
    assert stub_transfer == [] and sorted(p.name for p in out.iterdir()) == [LOCK_NAME]


def test_irl_and_transfer_hold_the_lock_for_the_whole_run(
    irl_config: str,
    transfer_data: list[str],
    tmp_path: Path,
    stub_irl: list[Path],
    stub_transfer: list[Path],
) -> None:
    """The stubs check that the folder is locked while the run writes into it; every seed's
    folder is; the lock is released afterwards."""
    irl_out, tl_out = tmp_path / "irl", tmp_path / "tl"
    assert main(["irl", "--config", irl_config, "--out", str(irl_out)]) == 0
    assert main(["irl", "--config", irl_config, "--out", str(irl_out / "s"), "--seeds", "2"]) == 0
    assert main(["transfer", *transfer_data, "--out", str(tl_out), "--seed-list", "3,4"]) == 0
    assert stub_irl == [irl_out, irl_out / "s" / "seed=0", irl_out / "s" / "seed=1"]
    assert stub_transfer == [tl_out / "seed=3", tl_out / "seed=4"]
    for folder in (*stub_irl, *stub_transfer):
        store = RunStore(folder)
        store.acquire_lock()  # released: a next run may start
        store.close()


def test_transfer_refuses_a_folder_of_other_files_without_force(
    transfer_data: list[str],
    tmp_path: Path,
    stub_transfer: list[Path],
    capsys: pytest.CaptureFixture[str],
) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "results.json").write_text('{"precious": true}')
    assert main(["transfer", *transfer_data, "--out", str(mine)]) == 2
    err = _one_line_error(capsys)
    assert "holds files that are not a frugalrl transfer output" in err and "--force" in err
    assert sorted(p.name for p in mine.iterdir()) == ["results.json"]  # not even a lock file
    assert json.loads((mine / "results.json").read_text()) == {"precious": True}
    assert stub_transfer == []
    a_file = tmp_path / "afile"
    a_file.write_text("x")
    assert main(["transfer", *transfer_data, "--out", str(a_file)]) == 2
    assert "exists and is not a folder" in _one_line_error(capsys)
    # A previous transfer output (one seed or several), an empty folder and --force are accepted.
    previous = tmp_path / "previous"
    assert main(["transfer", *transfer_data, "--out", str(previous)]) == 0
    assert main(["transfer", *transfer_data, "--out", str(previous)]) == 0
    several = tmp_path / "several"
    assert main(["transfer", *transfer_data, "--out", str(several), "--seeds", "2"]) == 0
    assert main(["transfer", *transfer_data, "--out", str(several), "--seeds", "2"]) == 0
    (tmp_path / "empty").mkdir()
    assert main(["transfer", *transfer_data, "--out", str(tmp_path / "empty")]) == 0
    assert main(["transfer", *transfer_data, "--out", str(mine), "--force"]) == 0
    assert stub_transfer[-1] == mine
    assert json.loads((mine / "results.json").read_text())["command"] == "frugalrl transfer"


def test_a_failed_run_leaves_no_lock_or_folder_behind(
    irl_config: str,
    transfer_data: list[str],
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """A run that fails removes the folders and lock files its locks created, so the folder is
    not refused afterwards; a folder that existed stays, with what it held."""
    import frugalrl.irl.entry as irl_entry
    import frugalrl.transfer.entry as tl_entry

    def fail(*args: Any, **kwargs: Any) -> Any:
        raise ParameterError("this input fails in the solver")

    monkeypatch.setattr(irl_entry, "run_config", fail)
    monkeypatch.setattr(tl_entry, "run_transfer", fail)
    new = tmp_path / "new" / "out"
    existing = tmp_path / "existing"
    existing.mkdir()
    for argv in (
        ["irl", "--config", irl_config, "--out", str(new)],
        ["irl", "--config", irl_config, "--out", str(new), "--seed-list", "1,2"],
        ["transfer", *transfer_data, "--out", str(new), "--seeds", "2"],
        ["irl", "--config", irl_config, "--out", str(existing)],
        ["transfer", *transfer_data, "--out", str(existing)],
    ):
        assert main(argv) == 2
        assert "this input fails in the solver" in _one_line_error(capsys)
        assert not (tmp_path / "new").exists()
        assert existing.is_dir() and list(existing.iterdir()) == []


def test_a_lock_file_left_behind_does_not_make_a_folder_foreign(
    irl_config: str,
    transfer_data: list[str],
    tmp_path: Path,
    stub_irl: list[Path],
    stub_transfer: list[Path],
) -> None:
    for command, argv in (("irl", ["--config", irl_config]), ("transfer", transfer_data)):
        out = tmp_path / command
        out.mkdir()
        (out / LOCK_NAME).write_text("12345")  # a run killed as it started
        assert main([command, *argv, "--out", str(out)]) == 0
    assert stub_irl == [tmp_path / "irl"] and stub_transfer == [tmp_path / "transfer"]


def test_a_real_irl_run_into_a_folder_in_use_writes_nothing(
    irl_config: str, holder: tuple[Path, int], tmp_path: Path
) -> None:
    out, pid = holder
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    with pytest.raises(OutputError, match=rf"in use by another frugalrl run \(pid {pid}\)"):
        irl_main(parser.parse_args(["--config", irl_config, "--out", str(out)]))
    assert sorted(p.name for p in out.iterdir()) == [LOCK_NAME]
    assert main(["irl", "--config", irl_config, "--out", str(tmp_path / "free")]) == 0
    assert (tmp_path / "free" / "results.json").is_file()
