"""``frugalrl report`` checks the structure of every results.json it shows (issue 19): a file that
is no kind of frugalrl result, or whose fields have the wrong types, is a one-line error (exit
status 2) and no page is written."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from frugalrl.cli import main
from frugalrl.errors import DataFormatError
from frugalrl.experiments.selftest import SelftestConfig
from frugalrl.report import render_report
from frugalrl.runner import run_experiment


def _results(tmp_path: Path, doc: Any) -> Path:
    run = tmp_path / "run"
    run.mkdir(exist_ok=True)
    (run / "results.json").write_text(json.dumps(doc))
    return run


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ({}, "is not a frugalrl results file: it has no 'experiment'"),
        ({"title": "x", "measured": "y", "seeds": [0]}, "is not a frugalrl results file"),
        ({"command": "frugalrl other"}, "is not a frugalrl results file"),
        ({"experiment": "selftest", "seeds": "0,1"}, "field 'seeds' must be a list of integers"),
        ({"experiment": "selftest", "seeds": [0, "1"]}, "field 'seeds' must be a list of int"),
        ({"experiment": "selftest", "seeds": [True]}, "field 'seeds' must be a list of int"),
        ({"experiment": "selftest", "provenance": {"seeds": 3}}, "field 'seeds' must be"),
        ({"experiment": None}, "field 'experiment' must be the experiment's name"),
        ({"experiment": ""}, "field 'experiment' must be the experiment's name"),
        ({"experiment": 3}, "field 'experiment' must be the experiment's name"),
        ({"experiment": "selftest", "title": ["x"]}, "field 'title' must be a str"),
        ({"experiment": "selftest", "verdict": 1}, "field 'verdict' must be a str"),
        ({"experiment": "selftest", "wall_seconds": "1"}, "field 'wall_seconds' must be"),
        ({"command": "frugalrl transfer", "seed": "3"}, "field 'seed' must be an integer"),
        ({"command": "frugalrl irl", "seed": 1.5}, "field 'seed' must be an integer"),
    ],
)
def test_a_results_file_of_the_wrong_structure_is_a_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], doc: Any, message: str
) -> None:
    _results(tmp_path, doc)
    with pytest.raises(DataFormatError, match=message):
        render_report(tmp_path)
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("frugalrl: error: ") and err.count("\n") == 1
    assert message.split(":")[0] in err
    assert not (tmp_path / "report.html").exists()


def test_a_bad_file_beside_good_runs_stops_the_report(tmp_path: Path) -> None:
    run_experiment(
        "selftest", SelftestConfig(), tmp_path / "good", backend="serial", progress=False
    )
    assert "Runner self-test" in render_report(tmp_path)
    _results(tmp_path, {})
    with pytest.raises(DataFormatError, match=r"run/results\.json is not a frugalrl results"):
        render_report(tmp_path)


def test_the_runs_frugalrl_writes_pass(tmp_path: Path) -> None:
    run_experiment("selftest", SelftestConfig(), tmp_path / "a", backend="serial", progress=False)
    legacy = {"experiment": "old", "reproduced": True, "provenance": {"seeds": [0, 1]}}
    _results(tmp_path, legacy)  # written before seeds and verdicts were top-level fields
    page = render_report(tmp_path)
    assert "[0, 1]" in page and "reproduced" in page
