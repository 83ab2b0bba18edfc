"""The committed reproduction record (issue 11) and the tools that write it."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from frugalrl.errors import ConfigError, DataFormatError
from frugalrl.experiments import get_experiment, resolve_config
from frugalrl.experiments.record import (
    DOC_FILE,
    RECORD_FILE,
    WALL_FROM_RESULTS,
    RecordEntry,
    add_run,
    check_records,
    default_config_hash,
    load_records,
    mark_stale,
    render_markdown,
)
from frugalrl.runner import run_experiment

REPO = Path(__file__).resolve().parents[2]


def test_committed_record_covers_every_experiment_at_its_current_defaults() -> None:
    records = load_records(REPO)
    assert check_records(records) == []
    # The markdown is generated from the JSON and committed beside it.
    assert (REPO / DOC_FILE).read_text(encoding="utf-8") == render_markdown(records)
    for entry in records.values():
        for rel in (entry.figure, entry.data):
            if rel is not None:
                assert (REPO / "results" / rel).is_file(), rel


def test_the_committed_record_renders_as_a_report(tmp_path: Path) -> None:
    """Each compact results.json names only the figure copied beside it, so `frugalrl report
    results` finds every figure it embeds."""
    from frugalrl.report import write_report

    for data in (REPO / "results").glob("*/results.json"):
        for name in json.loads(data.read_text(encoding="utf-8")).get("figures") or []:
            assert (data.parent / name).is_file(), (data, name)
    assert write_report(REPO / "results", tmp_path / "report.html").is_file()


def test_committed_record_is_compact() -> None:
    total = sum(p.stat().st_size for p in (REPO / "results").rglob("*") if p.is_file())
    assert total < 8 * 2**20


def _selftest_run(tmp_path: Path) -> Path:
    exp = get_experiment("selftest")
    out = tmp_path / "run"
    run_experiment(
        "selftest",
        resolve_config(exp.config_cls),
        out,
        seeds=[0, 1],
        backend="serial",
        progress=False,
    )
    return out


def test_add_run_then_mark_stale(tmp_path: Path) -> None:
    root = tmp_path / "repo"
    run = _selftest_run(tmp_path)
    entry = add_run(root, run, command="frugalrl run selftest --seeds 2")
    assert entry.status == "measured"
    assert entry.config_hash == default_config_hash("selftest")
    assert entry.preset == "full"
    assert entry.seeds == (0, 1)
    manifest = json.loads((run / "manifest.json").read_text())
    assert entry.wall_seconds == manifest["wall_seconds"] and entry.wall_source == "manifest"
    assert entry.data == "selftest/results.json"
    assert (root / "results" / "selftest" / "results.json").is_file()
    loaded = load_records(root)
    assert loaded == {"selftest": entry}
    doc = (root / DOC_FILE).read_text(encoding="utf-8")
    assert "| [selftest](#selftest) |" in doc and "frugalrl run selftest --seeds 2" in doc

    stale = mark_stale(root, "selftest", "defaults changed")
    assert stale.status == "stale" and stale.measured == entry.measured
    assert "**Stale.** defaults changed" in (root / DOC_FILE).read_text(encoding="utf-8")


def test_unit_compute_counts_only_the_recorded_seeds(tmp_path: Path) -> None:
    # a folder resumed with fewer seeds holds extra units; they are not part of this run
    exp = get_experiment("selftest")
    run = tmp_path / "run"
    for seeds in ([0, 1, 2], [0, 1]):
        run_experiment(
            "selftest",
            resolve_config(exp.config_cls),
            run,
            seeds=seeds,
            backend="serial",
            progress=False,
            resume=True,
        )
    # The manifest's unit_seconds (what the record reads) sums this run's units only.
    manifest = json.loads((run / "manifest.json").read_text())
    own = 0.0
    for path in (run / "units").glob("*.json"):
        doc = json.loads(path.read_text())
        if doc["meta"]["seed"] in (0, 1):
            own += doc["meta"]["seconds"]
    assert manifest["unit_seconds"] == pytest.approx(own, abs=2e-3)
    # A run folder from before issue 20 (no timing in its manifest) falls back on the unit files.
    for key in ("unit_seconds", "wall_seconds", "sessions", "session_wall_seconds"):
        manifest.pop(key)
    (run / "manifest.json").write_text(json.dumps(manifest))
    seeds_seen = []
    for path in (run / "units").glob("*.json"):
        doc = json.loads(path.read_text())
        doc["meta"]["seconds"] = 100.0 * (doc["meta"]["seed"] + 1)  # 100, 200, 300 s per unit
        path.write_text(json.dumps(doc))
        seeds_seen.append(doc["meta"]["seed"])
    assert sorted(seeds_seen) == [0, 0, 1, 1, 2, 2]  # two settings per seed
    entry = add_run(tmp_path / "repo", run, command="x")
    assert entry.seeds == (0, 1)
    assert entry.compute_seconds == 600.0  # seeds 0 and 1, not the stored seed-2 units
    results = json.loads((run / "results.json").read_text())
    assert entry.wall_seconds == results["wall_seconds"]
    assert entry.wall_source == WALL_FROM_RESULTS


# -- only generated numbers (issue 20) ---------------------------------------------------------


def test_wall_time_comes_from_the_manifest(tmp_path: Path) -> None:
    run = _selftest_run(tmp_path)
    manifest = json.loads((run / "manifest.json").read_text())
    assert manifest["wall_seconds"] > 0 and len(manifest["sessions"]) == 1
    assert manifest["sessions"][0]["n_computed"] == manifest["n_units"]
    # A changed manifest changes the record: the number is the manifest's, not results.json's.
    manifest["wall_seconds"] = 1234.5
    manifest["unit_seconds"] = 2000.0
    (run / "manifest.json").write_text(json.dumps(manifest))
    entry = add_run(tmp_path / "repo", run, command="x")
    assert (entry.wall_seconds, entry.compute_seconds) == (1234.5, 2000.0)
    assert entry.wall_source == "manifest"
    doc = (tmp_path / "repo" / DOC_FILE).read_text(encoding="utf-8")
    assert "wall time 1234 s (manifest)" in doc and "20.6 min |" in doc


def _resume(run: Path) -> int:
    exp = get_experiment("selftest")
    cfg = resolve_config(exp.config_cls)
    summary = run_experiment(
        "selftest", cfg, run, seeds=[0, 1], backend="serial", progress=False, resume=True
    )
    return summary.n_computed


def test_a_resumed_re_aggregation_keeps_the_original_wall_time(tmp_path: Path) -> None:
    run = _selftest_run(tmp_path)
    manifest = json.loads((run / "manifest.json").read_text())
    manifest["sessions"][0]["wall_seconds"] = 1000.0  # as if the units had taken 1000 s
    manifest["sessions"][0]["started"] = "2026-01-01T00:00:00+0000"
    manifest["wall_seconds"] = 1000.0
    (run / "manifest.json").write_text(json.dumps(manifest))
    assert _resume(run) == 0  # nothing computed: only the aggregation runs again
    after = json.loads((run / "manifest.json").read_text())
    assert len(after["sessions"]) == 2 and after["sessions"][1]["n_computed"] == 0
    assert 1000.0 < after["wall_seconds"] < 1060.0
    assert after["wall_seconds"] == pytest.approx(1000.0 + after["session_wall_seconds"])
    results = json.loads((run / "results.json").read_text())
    assert results["wall_seconds"] == after["wall_seconds"]
    assert "over 2 sessions" in (run / "summary.md").read_text(encoding="utf-8")
    entry = add_run(tmp_path / "repo", run, command="x")
    assert entry.wall_seconds == after["wall_seconds"] and entry.wall_source == "manifest"
    # the record names when the run began, not when its last session did
    assert entry.recorded == "2026-01-01T00:00:00+0000" == after["sessions"][0]["started"]


def test_a_resume_of_a_folder_from_before_issue_20_counts_its_results_wall_time(
    tmp_path: Path,
) -> None:
    run = _selftest_run(tmp_path)
    manifest = json.loads((run / "manifest.json").read_text())
    for key in ("unit_seconds", "wall_seconds", "sessions", "session_wall_seconds"):
        manifest.pop(key)
    (run / "manifest.json").write_text(json.dumps(manifest))
    results = json.loads((run / "results.json").read_text())
    results["wall_seconds"] = 500.0
    (run / "results.json").write_text(json.dumps(results))
    assert _resume(run) == 0
    after = json.loads((run / "manifest.json").read_text())
    assert 500.0 < after["wall_seconds"] < 560.0
    assert after["sessions"][0]["wall_seconds"] == 500.0 and "source" in after["sessions"][0]


def test_cli_refuses_a_typed_wall_time(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from frugalrl.cli import main

    run = _selftest_run(tmp_path)
    root = tmp_path / "repo"
    assert main(["record", str(run), "--root", str(root), "--wall-seconds", "1.5"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "manifest" in err and "--wall-seconds" in err
    assert not (root / RECORD_FILE).exists()  # nothing recorded
    with pytest.raises(TypeError):
        add_run(root, run, wall_seconds=1.5)  # type: ignore[call-arg]


def test_committed_wall_times_are_generated() -> None:
    """No wall time in the record is typed by hand: each comes from the run's manifest or, for a
    run folder from before issue 20, equals the stored results.json's own (last-session) value."""
    sources = set()
    for entry in load_records(REPO).values():
        if entry.wall_seconds is None:
            continue
        sources.add(entry.wall_source)
        assert entry.wall_source in ("manifest", WALL_FROM_RESULTS), entry.experiment
        if entry.wall_source == WALL_FROM_RESULTS:
            assert entry.data, entry.experiment
            stored = json.loads((REPO / "results" / entry.data).read_text(encoding="utf-8"))
            assert entry.wall_seconds == stored["provenance"]["wall_seconds"], entry.experiment
            assert entry.compute_seconds == round(stored["provenance"]["unit_seconds"], 1)
    assert "manifest" in sources
    doc = (REPO / DOC_FILE).read_text(encoding="utf-8")
    assert "typed by hand (" not in doc and "(typed)" not in doc


def test_a_changed_config_is_custom_and_flagged(tmp_path: Path) -> None:
    exp = get_experiment("irl-landscape")
    records = {
        exp.name: RecordEntry(
            experiment=exp.name,
            thesis_ref=exp.thesis_ref,
            claim=exp.claim,
            status="measured",
            config_hash="0" * 16,
        )
    }
    problems = check_records(records)
    assert any("irl-landscape: recorded config hash" in p for p in problems)
    assert any("no entry" in p for p in problems)


def test_figures_outside_the_run_folder_are_not_copied(tmp_path: Path) -> None:
    run = _selftest_run(tmp_path)
    secret = tmp_path / "secret.png"
    secret.write_bytes(b"not a figure")
    doc = json.loads((run / "results.json").read_text())
    doc["figures"] = ["../secret.png"]
    (run / "results.json").write_text(json.dumps(doc))
    entry = add_run(tmp_path / "repo", run)
    assert entry.figure is None
    assert not (tmp_path / "repo" / "results" / "selftest" / "secret.png").exists()
    copy = json.loads((tmp_path / "repo" / "results" / "selftest" / "results.json").read_text())
    assert copy["figures"] == []  # the copy names no figure it does not hold


def test_bad_input(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="needs a reason"):
        RecordEntry(experiment="x", thesis_ref="", claim="", status="stale")
    with pytest.raises(ConfigError, match="measured or stale"):
        RecordEntry(experiment="x", thesis_ref="", claim="", status="done")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="not a run folder"):
        add_run(tmp_path, tmp_path / "missing")
    (tmp_path / RECORD_FILE).parent.mkdir(parents=True)
    (tmp_path / RECORD_FILE).write_text("{not json")
    with pytest.raises(DataFormatError, match="cannot be read as JSON"):
        load_records(tmp_path)
    (tmp_path / RECORD_FILE).write_text(json.dumps({"format": "other"}))
    with pytest.raises(DataFormatError, match="not a frugalrl reproduction record"):
        load_records(tmp_path)


def test_cli_record(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from frugalrl.cli import main

    run = _selftest_run(tmp_path)
    root = tmp_path / "repo"
    assert main(["record", str(run), "--root", str(root), "--command", "x"]) == 0
    assert "selftest: recorded" in capsys.readouterr().out
    assert main(["record", "--root", str(root), "--stale", "irl-pitch"]) == 2
    assert "needs --why" in capsys.readouterr().err
    assert main(["record", "--root", str(root), "--stale", "irl-pitch", "--why", "new"]) == 0
    assert load_records(root)["irl-pitch"].stale_reason == "new"
    assert main(["record", "--root", str(root), "--stale", "no-such", "--why", "x"]) == 2
    assert main(["record", "--root", str(root)]) == 0
    assert (root / DOC_FILE).is_file()
