"""The IRL reward beside behavioural cloning on held-out demonstrations (frugalrl.irl.compare,
``frugalrl irl`` ``[compare]``; issue 18 part 2)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pytest

from frugalrl.data.io import save_npz
from frugalrl.data.types import Triplets
from frugalrl.errors import ConfigError
from frugalrl.irl.compare import compare_arms, recommendation, split_demonstrations
from frugalrl.irl.entry import add_arguments, load_config, main

A = np.array([[1.0, 0.1], [0.0, 1.0]])
B = np.array([[0.0], [0.1]])
K = np.array([[1.0, 1.5]])


def test_split_holds_out_whole_episodes_or_a_trailing_block() -> None:
    rng = np.random.default_rng(0)
    term = np.zeros(40, dtype=bool)
    term[9::10] = True  # 4 episodes of 10 rows
    train, test, k = split_demonstrations(40, term, 0.25, rng=rng)
    assert k == 1 and len(test) == 10 and len(train) == 30
    assert len(set(test // 10)) == 1  # one whole episode
    train, test, k = split_demonstrations(40, None, 0.25, rng=rng)
    assert k == 0 and test.tolist() == list(range(30, 40))
    with pytest.raises(Exception, match="held_out"):
        split_demonstrations(40, None, 1.0, rng=rng)


def test_the_recommendation_follows_the_paired_ci() -> None:
    assert recommendation((-0.2, -0.3, -0.1)).startswith("use the IRL reward")
    assert recommendation((0.2, 0.1, 0.3)).startswith("use BC: its held-out action error is lower")
    assert "includes 0" in recommendation((0.0, -0.1, 0.1))
    assert recommendation(None).startswith("use BC: the IRL reward has no policy")


def test_compare_arms_scores_both_policies_on_the_same_rows() -> None:
    rng = np.random.default_rng(1)
    s = rng.uniform(-1, 1, (200, 2))
    a = -s @ K.T
    exact = compare_arms(
        lambda x: -x @ K.T + 0.3, lambda x: -x @ K.T, s, a, train_rows=10, test_episodes=0
    )
    assert exact.arms[0].mean == pytest.approx(0.3) and exact.arms[1].mean == 0.0
    assert exact.recommendation.startswith("use the IRL reward")
    none = compare_arms(
        lambda x: -x @ K.T, None, s, a, train_rows=10, test_episodes=0, irl_note="x"
    )
    assert none.difference is None and none.arms[1].note == "x"
    assert json.loads(json.dumps(none.to_dict()))["arms"][1]["mean_action_error"] is None


CONFIG = """
[data]
path = "demos.npz"

[reward_features]
name = "quadratic"

[irl]
theta_set = "ball"

[solver]
method = "gradient"
max_iter = 30
start_theta = [-0.5, -0.5, -0.5, 0.0, 0.0, 0.0]
start_gamma = 0.5
{extra}
"""


def _setup(tmp_path: Path, n: int, extra: str = "") -> Path:
    rng = np.random.default_rng(0)
    s = rng.uniform(-1, 1, (n, 2))
    a = -s @ K.T + 0.05 * rng.standard_normal((n, 1))
    save_npz(tmp_path / "demos.npz", Triplets(s, a, s @ A.T + a @ B.T))
    cfg = tmp_path / "irl.toml"
    cfg.write_text(CONFIG.format(extra=extra), encoding="utf-8")
    return cfg


def _run(cfg: Path, out: Path) -> int:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return main(parser.parse_args(["--config", str(cfg), "--out", str(out)]))


def test_frugalrl_irl_compares_with_bc_and_recommends(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = _setup(tmp_path, 120)
    assert _run(cfg, tmp_path / "o") == 0
    captured = capsys.readouterr()
    printed = captured.out
    assert "frugalrl irl: solving" in captured.err  # the progress bar of each solve
    assert "frugalrl irl: solving on the training part" in captured.err
    assert "compared with BC on held-out demonstrations: use " in printed
    res = json.loads((tmp_path / "o" / "results.json").read_text())
    c = res["comparison"]
    assert (c["train_rows"], c["test_rows"]) == (90, 30)
    names = ["MaxEnt-LQ", "projection (Abbeel & Ng)", "max-margin (Abbeel & Ng)", "GIRL"]
    assert [a["name"] for a in c["arms"]] == ["BC", "IRL reward", *names]
    # random states, not trajectories: the baselines that need trajectories say so
    assert all("no trajectories" in a["note"] for a in c["arms"][3:])
    bc = c["arms"][0]["mean_action_error"]
    assert 0.02 < bc < 0.08  # the demonstrations' action noise is 0.05 (‖·‖ of 1-D noise ≈ 0.04)
    assert c["recommendation"].startswith("use ")
    summary = (tmp_path / "o" / "summary.md").read_text()
    assert "IRL reward or behavioural cloning?" in summary and "**Recommendation: use" in summary
    assert res["config"]["compare"] == {
        "enabled": True,
        "held_out": 0.25,
        "baselines": "auto",
        "baseline_gamma": 0.9,
    }


def test_the_comparison_can_be_disabled_and_is_skipped_on_too_few_rows(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    off = _setup(tmp_path, 60, extra="[compare]\nenabled = false")
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = ["--config", str(off), "--out", str(tmp_path / "off"), "--no-progress"]
    assert main(parser.parse_args(args)) == 0
    assert "solving" not in capsys.readouterr().err
    res = json.loads((tmp_path / "off" / "results.json").read_text())
    assert res["comparison"] == {"skipped": "disabled ([compare] enabled = false)"}
    few = _setup(tmp_path, 24, extra="[compare]\nheld_out = 0.2")  # 5 held-out rows
    _run(few, tmp_path / "few")
    res = json.loads((tmp_path / "few" / "results.json").read_text())
    assert "held-out demonstration rows < 8" in res["comparison"]["skipped"]


def test_a_bad_compare_section_is_refused(tmp_path: Path) -> None:
    cfg = _setup(tmp_path, 60, extra="[compare]\nheld_out = 1.5")
    with pytest.raises(ConfigError, match="held_out"):
        load_config(cfg)
    cfg = _setup(tmp_path, 60, extra="[compare]\nfolds = 3")
    with pytest.raises(ConfigError, match="folds"):
        load_config(cfg)


def test_the_default_start_on_the_ball_is_a_concave_cost(tmp_path: Path) -> None:
    from frugalrl.irl.entry import build_problem
    from frugalrl.irl.outer import cost_direction

    cfg = _setup(tmp_path, 80)
    text = cfg.read_text().split("[irl]")[0]  # no theta set, no start: every default
    cfg.write_text(text, encoding="utf-8")
    problem, _ = build_problem(load_config(cfg))
    assert problem.theta_set == "ball"
    theta = cost_direction(problem)
    assert theta is not None and np.isclose(np.linalg.norm(theta), 1.0)
    rows = problem.lstd
    r = problem.reward_features(rows.obs, rows.acts) @ theta
    assert np.all(r <= 1e-9)  # -(|s|² + |a|²), scaled: a cost
    linear_only = tmp_path / "lin.toml"
    linear_only.write_text(text.replace('name = "quadratic"', 'name = "linear"'), encoding="utf-8")
    problem, _ = build_problem(load_config(linear_only))
    assert cost_direction(problem) is None  # linear features cannot express a quadratic cost


def test_time_limited_episodes_are_held_out_whole(tmp_path: Path) -> None:
    """Episodes that end by a time limit (truncated, never terminated) are still episodes."""
    from frugalrl.data.types import Transitions
    from frugalrl.irl.entry import run_config

    n = 120
    rng = np.random.default_rng(0)
    s = rng.uniform(-1, 1, (n, 2))
    a = -s @ K.T + 0.05 * rng.standard_normal((n, 1))
    truncated = np.zeros(n, dtype=bool)
    truncated[9::10] = True  # 12 episodes of 10 steps
    data = Transitions(s, a, np.zeros(n), s @ A.T + a @ B.T, np.zeros(n, dtype=bool), truncated)
    save_npz(tmp_path / "demos.npz", data)
    cfg = tmp_path / "irl.toml"
    cfg.write_text(CONFIG.format(extra=""), encoding="utf-8")
    out = run_config(load_config(cfg))
    assert out.comparison is not None
    assert out.comparison.test_episodes == 3 and out.comparison.test_rows == 30
    assert out.problem.lstd_terminated is not None and not np.any(out.problem.lstd_terminated)
