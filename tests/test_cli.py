"""The command line: help, version, listings, run options, one-line errors with exit status 2."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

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


def test_show_config_prints_types_values_defaults_and_docstrings(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["run", "selftest", "--quick", "--set", "n_settings=4", "--show-config"]) == 0
    out = capsys.readouterr().out
    assert "(quick preset); seeds [0, 1]" in out
    assert "n_settings: int, >= 1, <= 1_000_000 (size bound) = 4  [default 2]" in out
    assert "n_draws: int, >= 1, <= 1_000_000 (size bound) = 3  [default 5]" in out  # quick preset
    assert "    Numbers drawn by each unit." in out  # the field's docstring


def test_run_config_file_and_allow_large(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = tmp_path / "selftest.toml"
    cfg.write_text("n_settings = 3\nn_draws = 2_000_000\n")
    argv = ["run", "selftest", "--config", str(cfg), "--set", "n_settings=5", "--show-config"]
    assert main(argv) == 2
    assert "n_draws: must be <= 1_000_000 (a size bound" in capsys.readouterr().err
    assert main([*argv, "--allow-large"]) == 0
    out = capsys.readouterr().out
    assert "n_settings: int" in out and "= 5" in out and "= 2000000" in out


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
        (["run", "selftest", "--set", "n_draws=many"], "n_draws: must be an integer"),
        (["run", "selftest", "--set", "n_draws=0"], "n_draws: must be >= 1"),
        (["run", "selftest", "--set", "sleep=-1"], "sleep: must be >= 0"),
        (["run", "selftest", "--set", "sleep=nan"], "sleep: must be a number, got NaN"),
        (["run", "selftest", "--set", "n_draws=1e12"], "--allow-large"),
        (["run", "selftest", "--set", "bogus=1"], "unknown config field 'bogus'"),
        (["run", "selftest", "--set", "novalue"], "field=value"),
        (["run", "selftest", "--config", "/dev/zero"], "is not a regular file"),
        (["run", "selftest", "--config", "/nonexistent.toml"], "does not exist"),
        (["run", "selftest", "--seed-list", "1,x"], "--seed-list"),
        (["run", "selftest", "--seed-list=-1"], "seeds must lie in 0..4294967295, got -1"),
        (["run", "selftest", "--seeds", "0"], "--seeds must be >= 1"),
        (["run", "irl-vs-real", "--set", "policy_std=-1"], "policy_std: must be > 0"),
        (["run", "irl-vs-real", "--set", "policy_std=0"], "policy_std: must be > 0"),
        (["run", "irl-vs-real", "--set", "policy_std=inf"], "policy_std: must be a finite"),
        (["run", "irl-vs-real", "--set", "learning_rate=-inf"], "learning_rate: must be > 0"),
        (["run", "irl-vs-real", "--set", "gamma_expert=1.5"], "gamma_expert: must be < 1"),
        (["run", "irl-vs-real", "--set", "n_eval_states=0"], "n_eval_states: must be >= 1"),
        (["run", "irl-vs-real", "--set", "irl_horizon=0"], "irl_horizon: must be >= 1"),
        (["run", "irl-vs-real", "--set", "irl_n_gammas=-1"], "irl_n_gammas: must be >= 2"),
        (["run", "irl-vs-real", "--set", "sample_budget=1e12"], "sample_budget: must be <="),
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
    assert not (tmp_path / "o").exists()  # nothing written: no manifest.json, no units/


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


class AcceptedError(Exception):
    """Raised by the stubbed runner: the input passed the config layer."""


_FIELDS = ["n_settings", "n_draws", "sleep", "empty", "bogus", ""]


_FIXTURES_OK = [HealthCheck.function_scoped_fixture]


@settings(max_examples=40, deadline=None, suppress_health_check=_FIXTURES_OK)
@given(
    items=st.lists(
        st.tuples(st.sampled_from(_FIELDS), st.text(max_size=12)).map(lambda kv: "=".join(kv)),
        min_size=1,
        max_size=3,
    ),
    extra=st.sampled_from([[], ["--quick"], ["--allow-large"], ["--seeds", "2"]]),
)
def test_fuzz_run_set_gives_success_or_a_one_line_error(
    items: list[str], extra: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import frugalrl.runner as runner

    def fake_run_experiment(name: str, config: Any, out: Path, **kwargs: Any) -> Any:
        assert config.n_settings >= 1 and config.n_draws >= 1 and config.sleep >= 0
        raise AcceptedError

    out = tmp_path / "fuzz-out"
    argv = ["run", "selftest", "--out", str(out), *extra]
    for item in items:
        argv += ["--set", item]
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(runner, "run_experiment", fake_run_experiment)
        capsys.readouterr()
        try:
            code = main(argv)
        except AcceptedError:
            return
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("frugalrl: error: ") and err.count("\n") == 1
    assert not out.exists()


@settings(max_examples=60, deadline=None, suppress_health_check=_FIXTURES_OK)
@given(
    content=st.one_of(
        st.binary(max_size=40),
        st.lists(
            st.tuples(
                st.sampled_from([*_FIELDS[:-1], "[t]", "x.y"]),
                st.sampled_from(["1", "-1", "2.5", "1e12", "nan", "inf", '"a"', "true", "[1]"]),
            ).map(lambda kv: f"{kv[0]} = {kv[1]}"),
            max_size=4,
        ).map(lambda lines: "\n".join(lines).encode()),
    ),
    seed_list=st.one_of(st.none(), st.text(alphabet="0123456789,-x ", max_size=8)),
)
def test_fuzz_run_config_file_and_seed_list(
    content: bytes, seed_list: str | None, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    import frugalrl.runner as runner

    def fake_run_experiment(name: str, config: Any, out: Path, **kwargs: Any) -> Any:
        assert all(0 <= s < 2**32 for s in kwargs["seeds"])
        raise AcceptedError

    cfg = tmp_path / "fuzz.toml"
    cfg.write_bytes(content)
    out = tmp_path / "fuzz-out"
    argv = ["run", "selftest", "--out", str(out), "--config", str(cfg)]
    if seed_list is not None:
        argv.append(f"--seed-list={seed_list}")
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(runner, "run_experiment", fake_run_experiment)
        capsys.readouterr()
        try:
            code = main(argv)
        except AcceptedError:
            return
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("frugalrl: error: ") and err.count("\n") == 1, err
    assert not out.exists()
