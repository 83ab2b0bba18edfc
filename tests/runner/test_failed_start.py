"""A run that fails before it saved a unit leaves the folder as it found it (issue 19): the
corrected rerun is not refused for want of --force, and nothing that existed before, nor any
saved unit, is ever removed."""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from frugalrl.cli import main
from frugalrl.errors import ParameterError
from frugalrl.experiments import base
from frugalrl.experiments.base import Experiment, Outcome, Unit, UnitContext, UnitResult, register
from frugalrl.runner import RunSummary, run_experiment
from frugalrl.runner.store import LOCK_NAME

NAME = "test-fails-in-a-unit"


@dataclass(frozen=True)
class FailConfig:
    """A toy experiment whose units fail from a given seed on."""

    fail_from: int = 0
    """Units of this seed or above raise a ParameterError (0: the very first unit fails)."""


def _units(config: FailConfig, seeds: Sequence[int]) -> list[Unit]:
    return [Unit(key=f"seed={s}", seed=s) for s in seeds]


def _run_unit(config: FailConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    if unit.seed >= config.fail_from:
        raise ParameterError(f"fail_from={config.fail_from} cannot be used with seed {unit.seed}")
    return {"x": float(ctx.rng.random())}


def _aggregate(config: FailConfig, results: Mapping[str, UnitResult]) -> Outcome:
    return Outcome(results={"n": len(results)}, measured=f"{len(results)} units")


@pytest.fixture(autouse=True)
def failing_experiment() -> Iterator[str]:
    register(
        Experiment(
            name=NAME,
            title="Fails in a unit",
            thesis_ref="-",
            claim="-",
            config_cls=FailConfig,
            units=_units,
            run_unit=_run_unit,
            aggregate=_aggregate,
            default_seeds=3,
            quick_seeds=2,
        )
    )
    yield NAME
    base._REGISTRY.pop(NAME, None)


def _run(out: Path, fail_from: int = 0, **kw: Any) -> RunSummary:
    return run_experiment(NAME, FailConfig(fail_from), out, backend="serial", progress=False, **kw)


def _tree(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*"))


def test_a_new_folder_is_removed_again(tmp_path: Path) -> None:
    out = tmp_path / "a" / "b" / "run"
    with pytest.raises(ParameterError, match="fail_from=0"):
        _run(out)
    assert not (tmp_path / "a").exists()  # the folder and the parents it created
    assert _run(out, fail_from=99).n_units == 3


def test_an_existing_folder_keeps_what_it_held(tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ParameterError):
        _run(empty)
    assert empty.is_dir() and _tree(empty) == []
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep")
    with pytest.raises(ParameterError):
        _run(mine, force=True)
    assert _tree(mine) == ["notes.txt"] and (mine / "notes.txt").read_text() == "keep"


def test_a_lock_file_and_units_folder_from_before_are_kept(tmp_path: Path) -> None:
    (tmp_path / "units").mkdir()
    (tmp_path / LOCK_NAME).write_bytes(b"")
    with pytest.raises(ParameterError):
        _run(tmp_path)
    assert _tree(tmp_path) == [LOCK_NAME, "units"]


def test_saved_units_and_their_manifest_are_kept(tmp_path: Path) -> None:
    with pytest.raises(ParameterError, match="seed 1"):
        _run(tmp_path, fail_from=1)
    assert [p.name for p in (tmp_path / "units").glob("*.json")] == ["seed=0.json"]
    assert (tmp_path / "manifest.json").is_file()
    again = _run(tmp_path, fail_from=1, seeds=[0], resume=True)
    assert again.n_computed == 0


def test_a_failed_session_that_saved_units_counts_in_the_wall_time(tmp_path: Path) -> None:
    """Issue 20: the wall time is summed over a run's sessions, including one that failed after
    it saved units; the resume that finishes the run adds its own."""
    with pytest.raises(ParameterError, match="seed 1"):
        _run(tmp_path, fail_from=1)
    failed = json.loads((tmp_path / "manifest.json").read_text())
    assert failed["sessions"][0]["finished"] is False and failed["sessions"][0]["n_computed"] == 1
    _run(tmp_path, fail_from=1, seeds=[0], resume=True)
    done = json.loads((tmp_path / "manifest.json").read_text())
    assert [s.get("finished", True) for s in done["sessions"]] == [False, True]
    assert done["wall_seconds"] == pytest.approx(sum(s["wall_seconds"] for s in done["sessions"]))


def test_a_resume_that_fails_before_its_first_unit_keeps_the_earlier_sessions(
    tmp_path: Path,
) -> None:
    """A resume interrupted before it computed a unit must not drop the time of the sessions
    that computed the saved units (it rewrites the manifest at its start)."""
    with pytest.raises(ParameterError, match="seed 1"):
        _run(tmp_path, fail_from=1, seeds=[0, 1])
    first = json.loads((tmp_path / "manifest.json").read_text())["sessions"]
    with pytest.raises(ParameterError, match="seed 1"):
        _run(tmp_path, fail_from=1, seeds=[0, 1], resume=True)
    after = json.loads((tmp_path / "manifest.json").read_text())
    assert after["sessions"][0] == first[0]
    assert [s["n_computed"] for s in after["sessions"]] == [1, 0]
    assert after["wall_seconds"] == pytest.approx(sum(s["wall_seconds"] for s in after["sessions"]))


def test_a_failed_resume_keeps_the_run(tmp_path: Path) -> None:
    _run(tmp_path, fail_from=1, seeds=[0])
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    with pytest.raises(ParameterError, match="seed 1"):
        _run(tmp_path, fail_from=1, seeds=[0, 1], resume=True)
    assert (tmp_path / "manifest.json").is_file()  # rewritten by the resume, never removed
    for path, data in before.items():
        if path.name not in (LOCK_NAME, "manifest.json"):
            assert path.read_bytes() == data, path


def test_the_corrected_rerun_needs_no_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    argv = ["run", NAME, "--out", str(out), "--backend", "serial", "--no-progress"]
    assert main([*argv, "--set", "fail_from=0"]) == 2
    err = capsys.readouterr().err
    assert err == "frugalrl: error: fail_from=0 cannot be used with seed 0\n"
    assert not out.exists()
    assert main([*argv, "--set", "fail_from=5"]) == 0
    assert json.loads((out / "results.json").read_text())["config"] == {"fail_from": 5}
