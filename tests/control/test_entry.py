"""``frugalrl control`` end to end on a tiny Mountain Car dataset (fit on --data, then plan with
the saved bundle via --model), and every kind of bad input: exit status 2, one line on stderr,
nothing written."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from frugalrl.cli import ENTRY_COMMANDS
from frugalrl.cli import main as cli_main
from frugalrl.control import PlannerConfig
from frugalrl.control.entry import planner_config_from
from frugalrl.data import Transitions, Triplets, save_npz
from frugalrl.data.cache import exploration_triplets
from frugalrl.errors import ConfigError
from frugalrl.models import PredictorSpec, fit_predictor, load_predictor, save_predictor

ENV = "MountainCarContinuous-v0"
TINY = [
    "--episodes",
    "1",
    "--set",
    "horizon=5",
    "--set",
    "samples=16",
    "--set",
    "iterations=1",
    "--set",
    "elites=4",
    "--no-progress",
]
KEYS = {
    "success_rate",
    "episodes",
    "median_steps",
    "mean_return",
    "mean_return_ci95",
    "real_transitions",
    "planner",
    "objective",
    "shaping",
    "model",
    "plan_ms_median",
    "plan_ms_p95",
}


@pytest.fixture(scope="module")
def data_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """60 random-exploration rows of Mountain Car in 4 episodes of 15 (episode ends marked)."""
    rows = exploration_triplets(ENV, 60, 0, episode_length=15, use_cache=False)
    n = len(rows)
    ends = np.zeros(n, dtype=bool)
    ends[14::15] = True
    path = tmp_path_factory.mktemp("data") / "car.npz"
    save_npz(
        path,
        Transitions(rows.obs, rows.acts, np.zeros(n), rows.next_obs, np.zeros(n, bool), ends),
        metadata={"env_id": ENV},
    )
    return path


@pytest.fixture(scope="module")
def fitted(data_file: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("run") / "out"
    rc = cli_main(["control", "--env", ENV, "--data", str(data_file), "--out", str(out), *TINY])
    assert rc == 0
    return out


def test_registered_as_an_entry_command() -> None:
    assert ENTRY_COMMANDS["control"][0] == "frugalrl.control.entry"


def test_data_run_fits_chooses_saves_and_reports(fitted: Path) -> None:
    report = json.loads((fitted / "results.json").read_text())
    assert set(report) >= KEYS
    assert report["command"] == "frugalrl control" and report["episodes"] == 1
    assert 0.0 <= report["success_rate"] <= 1.0
    assert set(report["planner"]) == set(dataclasses.asdict(PlannerConfig()))
    assert (report["planner"]["horizon"], report["planner"]["samples"]) == (5, 16)
    assert report["objective"] == f"{ENV} reward" and report["shaping"] == "none"
    assert report["plan_ms_median"] > 0 and report["plan_ms_p95"] >= report["plan_ms_median"]
    # 4 episodes of 15: one held out, one for validation, two for training; the choice is
    # refitted on training + validation rows, which are the real transitions it saw.
    data = report["data"]
    assert (data["rows"], data["train_rows"], data["validation_rows"]) == (60, 30, 15)
    assert data["split"] == "by episode"
    assert report["real_transitions"] == 45
    chosen = data["chosen"]
    assert chosen == min(data["validation_median_error"], key=data["validation_median_error"].get)
    assert report["model"]["label"] == chosen and report["model"]["source"] == "fitted on --data"
    model = load_predictor(fitted / "model", obs_dim=2, act_dim=1)
    assert model.task == ENV and model.info["target_rows"] == 45
    summary = (fitted / "summary.md").read_text().splitlines()
    assert "success 0%" in summary[0] or "success 100%" in summary[0]
    assert "mean return" in summary[0] and "| objective |" in "\n".join(summary)
    assert (fitted / "trajectories.png").stat().st_size > 1000
    assert not list(fitted.rglob("*.tmp"))


def test_model_run_loads_the_bundle_and_is_reproducible(
    fitted: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    reports = []
    for name in ("a", "b"):
        out = tmp_path / name
        argv = ["control", "--env", ENV, "--model", str(fitted / "model"), "--out", str(out)]
        assert cli_main([*argv, "--planner", "mppi", "--shaping", "height", *TINY]) == 0
        reports.append(json.loads((out / "results.json").read_text()))
        assert not (out / "model").exists()
    a, b = reports
    assert a["returns"] == b["returns"]  # same seed, same episodes and plans
    assert a["planner"]["planner"] == "mppi" and a["real_transitions"] == 45
    assert a["shaping"].startswith("height") and "terminal height" in a["objective"]
    assert a["model"]["source"] == "loaded with --model"
    assert "frugalrl control: MountainCarContinuous-v0" in capsys.readouterr().out


def test_planner_config_from_file_then_set(tmp_path: Path) -> None:
    toml = tmp_path / "plan.toml"
    toml.write_text('planner = "mppi"\nhorizon = 7\n')
    cfg = planner_config_from({"horizon": "9"}, config_file=toml)
    assert (cfg.planner, cfg.horizon, cfg.samples) == ("mppi", 9, PlannerConfig().samples)
    toml.write_text('horizon = "7"\n')
    with pytest.raises(ConfigError):
        planner_config_from(config_file=toml)


def test_show_config(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli_main(["control", "--show-config", "--set", "horizon=12"]) == 0
    assert "horizon" in capsys.readouterr().out


def _bundle(path: Path, obs_dim: int, task: str | None) -> Path:
    rng = np.random.default_rng(0)
    s, a = rng.normal(size=(30, obs_dim)), rng.normal(size=(30, 1))
    model = fit_predictor(PredictorSpec("linear"), Triplets(s, a, s + 0.1 * a), seed=0, task=task)
    save_predictor(path, model)
    return path


def _bad_inputs(data: Path, tmp: Path) -> dict[str, list[str]]:
    pend = tmp / "pend.npz"
    s = np.random.default_rng(1).normal(size=(40, 3))
    save_npz(pend, Triplets(s, np.zeros((40, 1)), s))
    return {
        "unknown env id": ["--env", "NoSuchEnv-v9", "--data", str(data)],
        "env without a task": ["--env", "CartPole-v1", "--data", str(data)],
        "neither --model nor --data": ["--env", ENV],
        "both --model and --data": ["--env", ENV, "--data", str(data), "--model", str(tmp)],
        "no --env": ["--data", str(data)],
        "bundle of another task": [
            "--env",
            ENV,
            "--model",
            str(_bundle(tmp / "pend_task", 2, "Pendulum-v1")),
        ],
        "bundle of other dims": ["--env", ENV, "--model", str(_bundle(tmp / "dims", 3, None))],
        "missing bundle": ["--env", ENV, "--model", str(tmp / "nothing")],
        "data of other dims": ["--env", ENV, "--data", str(pend)],
        "bad --set value": ["--env", ENV, "--data", str(data), "--set", "horizon=abc"],
        "unknown --set field": ["--env", ENV, "--data", str(data), "--set", "nope=1"],
        "elites above samples": ["--env", ENV, "--data", str(data), "--set", "samples=4"],
        "unknown shaping": ["--env", ENV, "--data", str(data), "--shaping", "magic"],
        "no episodes": ["--env", ENV, "--data", str(data), "--episodes", "0"],
        "missing config file": ["--env", ENV, "--data", str(data), "--config", str(tmp / "x")],
    }


def test_bad_input_exits_2_with_one_line_and_writes_nothing(
    data_file: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for case, argv in _bad_inputs(data_file, tmp_path).items():
        out = tmp_path / "out"
        rc = cli_main(["control", *argv, "--out", str(out), "--no-progress"])
        err = capsys.readouterr().err.strip()
        assert rc == 2, case
        assert err.startswith("frugalrl: error:") and "\n" not in err, (case, err)
        assert not out.exists(), case


def test_non_box_action_space_is_refused(
    data_file: Path,
    tmp_path: Path,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    from frugalrl.models import tasks

    monkeypatch.setitem(tasks._FACTORIES, "CartPole-v1", lambda: tasks.pendulum_task())
    out = tmp_path / "out"
    rc = cli_main(["control", "--env", "CartPole-v1", "--data", str(data_file), "--out", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "continuous (Box)" in err and "\n" not in err
    assert not out.exists()


def test_a_foreign_out_folder_is_refused_unless_forced(
    fitted: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("keep me")
    argv = ["control", "--env", ENV, "--model", str(fitted / "model"), "--out", str(out), *TINY]
    assert cli_main(argv) == 2
    assert "--force" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]


def test_refit_runs_plan_act_refit_and_counts_every_row(data_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "refit"
    rc = cli_main(
        [
            "control",
            "--env",
            ENV,
            "--data",
            str(data_file),
            "--out",
            str(out),
            "--refit",
            *TINY[2:],
            "--episodes",
            "2",
            "--set",
            "horizon=3",
        ]
    )
    assert rc == 0
    report = json.loads((out / "results.json").read_text())
    assert report["refit"] is True and len(report["refits"]) == 2
    first, second = report["refits"]
    assert first["model_rows"] == 60  # every row of the file
    assert second["model_rows"] == first["model_rows"] + first["steps"]
    assert report["real_transitions_total"] == second["model_rows"] + second["steps"]
    assert report["real_transitions"] == second["model_rows"]
    bad = tmp_path / "bad"
    rc = cli_main(
        [
            "control",
            "--env",
            ENV,
            "--model",
            str(out / "model"),
            "--refit",
            "--out",
            str(bad),
            *TINY,
        ]
    )
    assert rc == 2 and not bad.exists()
