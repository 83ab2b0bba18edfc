"""Smoke runs: every registered experiment runs its --quick preset and writes its outputs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from frugalrl.experiments import get_experiment, list_experiments, resolve_config
from frugalrl.runner import run_experiment

NAMES = [e.name for e in list_experiments()]


@pytest.mark.parametrize("name", NAMES)
def test_quick_preset_runs_and_writes_outputs(name: str, tmp_path: Path) -> None:
    exp = get_experiment(name)
    config = resolve_config(exp.config_cls, preset=exp.quick)
    summary = run_experiment(
        name, config, tmp_path, seeds=list(range(exp.quick_seeds)), backend="serial", progress=False
    )
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["experiment"] == name
    assert doc["measured"] and doc["claim"]
    for fig in doc["figures"]:
        assert (tmp_path / fig).stat().st_size > 1000
    for table in doc["tables"]:
        assert (tmp_path / table).read_text().count("\n") >= 2
    assert "**Thesis claim.**" in (tmp_path / "summary.md").read_text()
    assert summary.n_computed == summary.n_units
    # A quick preset is recorded as such and never says "reproduced".
    assert doc["preset"] == "quick" and doc["reproduced"] is None
    assert doc["verdict"].startswith("indicative (quick preset)")


def test_lqg_basics_quick_reproduces_the_expert_gain(tmp_path: Path) -> None:
    exp = get_experiment("lqg-basics")
    config = resolve_config(exp.config_cls, preset=exp.quick)
    summary = run_experiment(
        "lqg-basics", config, tmp_path, seeds=[0, 1], backend="serial", progress=False
    )
    res = summary.outcome.results
    assert abs(res["expert_gain"] - 0.5884) < 1e-4
    assert res["lstdq_max_coef_error"] < 1e-8
    assert all(abs(e + 0.5884) < 0.05 for e in res["final_eta"])
