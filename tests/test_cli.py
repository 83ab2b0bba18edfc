"""The command line: help, version, listings, run options, one-line errors with exit status 2."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from frugalrl import __version__
from frugalrl.cli import main


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert __version__ in capsys.readouterr().out


def test_help_without_command(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([]) == 0
    out = capsys.readouterr().out
    for cmd in ("envs", "list", "run", "demo", "report"):
        assert cmd in out


def test_envs_lists_registered_environments(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["envs"]) == 0
    out = capsys.readouterr().out
    for env_id in ("frugalrl/LQG-v0", "frugalrl/ScalarLQG-v0", "frugalrl/PitchControl-v0"):
        assert env_id in out


def test_list_shows_experiments(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list"]) == 0
    assert "selftest" in capsys.readouterr().out


def test_show_config_prints_resolved_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "selftest", "--quick", "--set", "n_settings=4", "--show-config"]) == 0
    cfg = json.loads(capsys.readouterr().out)
    assert cfg["n_settings"] == 4
    assert cfg["n_draws"] == 3  # from the quick preset
    assert cfg["seeds"] == [0, 1]


def test_run_writes_outputs_and_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    assert (
        main(
            [
                "run",
                "selftest",
                "--quick",
                "--out",
                str(out),
                "--backend",
                "serial",
                "--no-progress",
                "--seed-list",
                "4,7",
            ]
        )
        == 0
    )
    assert (out / "results.json").exists()
    assert json.loads((out / "manifest.json").read_text())["seeds"] == [4, 7]
    assert main(["report", str(tmp_path)]) == 0
    page = (tmp_path / "report.html").read_text()
    assert "Runner self-test" in page


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "no-such-thing"], "unknown experiment"),
        (["run", "selftest", "--set", "n_draws=many"], "n_draws must be an integer"),
        (["run", "selftest", "--set", "bogus=1"], "unknown config field 'bogus'"),
        (["run", "selftest", "--set", "novalue"], "field=value"),
        (["run", "selftest", "--seed-list", "1,x"], "--seed-list"),
        (["run", "selftest", "--seeds", "0"], "--seeds must be >= 1"),
        (["report", "/nonexistent/folder"], "is not a folder"),
    ],
)
def test_bad_input_gives_one_line_error_and_status_2(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert main([*argv, *(["--out", str(tmp_path / "o")] if argv[0] == "run" else [])]) == 2
    err = capsys.readouterr().err
    assert message in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "o" / "results.json").exists()


def test_demo_runs_the_listed_experiments_and_writes_the_report(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # The real demo list is smoke-tested preset by preset; here: the wiring, twice (re-runnable).
    import frugalrl.cli as cli

    monkeypatch.setattr(cli, "DEMO_EXPERIMENTS", ("selftest",))
    out = tmp_path / "demo"
    for _ in range(2):
        assert main(["demo", "--out", str(out), "--backend", "serial", "--no-progress"]) == 0
    assert (out / "selftest" / "results.json").exists()
    assert "report:" in capsys.readouterr().out
    assert "Runner self-test" in (out / "report.html").read_text()


def test_demo_runs_the_registered_flagship_experiments() -> None:
    import frugalrl.cli as cli
    from frugalrl.experiments import get_experiment

    for name in ("irl-sample-efficiency", "irl-landscape", "tl-prediction"):
        assert name in cli.DEMO_EXPERIMENTS
    for name in cli.DEMO_EXPERIMENTS:
        assert get_experiment(name).name == name  # registered: the demo never skips one
