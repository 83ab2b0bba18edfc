"""Quick presets are recorded everywhere, and a quick run never says "reproduced"."""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import pytest

from frugalrl.cli import main
from frugalrl.errors import ConfigError
from frugalrl.experiments import base
from frugalrl.experiments.base import (
    Experiment,
    Outcome,
    Unit,
    UnitContext,
    UnitResult,
    register,
    verdict_label,
)
from frugalrl.experiments.selftest import SelftestConfig
from frugalrl.report import render_report
from frugalrl.runner import run_experiment


@dataclass(frozen=True)
class ClaimConfig:
    """A toy experiment whose claim always holds."""

    size: int = 10
    """Problem size (the quick preset makes it 2)."""


def _units(config: ClaimConfig, seeds: Sequence[int]) -> list[Unit]:
    return [Unit(key=f"seed={s}", seed=s) for s in seeds]


def _run_unit(config: ClaimConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    return {"x": float(ctx.rng.random())}


def _aggregate(config: ClaimConfig, results: Mapping[str, UnitResult]) -> Outcome:
    return Outcome(results={"n": len(results)}, measured="the toy claim holds", reproduced=True)


@pytest.fixture
def toy_claim() -> Iterator[str]:
    name = "test-toy-claim"
    register(
        Experiment(
            name=name,
            title="Toy claim",
            thesis_ref="Fig 0.0",
            claim="The toy holds.",
            config_cls=ClaimConfig,
            units=_units,
            run_unit=_run_unit,
            aggregate=_aggregate,
            quick={"size": 2},
            default_seeds=3,
            quick_seeds=2,
        )
    )
    yield name
    base._REGISTRY.pop(name, None)


def test_verdict_labels() -> None:
    assert verdict_label(True, "full") == "reproduced"
    assert verdict_label(False, "full") == "NOT reproduced"
    for r in (True, False, None):
        text = verdict_label(r, "quick")
        assert text.startswith("indicative (quick preset)")
        assert "reproduced" not in text
    with pytest.raises(ConfigError, match="preset"):
        verdict_label(True, "tiny")  # type: ignore[arg-type]


def test_quick_run_is_labelled_everywhere_and_never_reproduced(
    toy_claim: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    quick, full = tmp_path / "quick", tmp_path / "full"
    argv = ["run", toy_claim, "--backend", "serial", "--no-progress", "--out"]
    assert main([*argv, str(quick), "--quick"]) == 0
    assert "verdict: indicative (quick preset)" in capsys.readouterr().out
    assert main([*argv, str(full)]) == 0
    assert "verdict: reproduced" in capsys.readouterr().out

    assert json.loads((quick / "manifest.json").read_text())["preset"] == "quick"
    doc = json.loads((quick / "results.json").read_text())
    assert doc["preset"] == "quick"
    assert doc["verdict"] == "indicative (quick preset): consistent with the claim"
    assert doc["reproduced"] is None and doc["claim_met"] is True
    assert doc["seeds"] == [0, 1]
    summary = (quick / "summary.md").read_text()
    assert "indicative (quick preset)" in summary and "**Preset.** quick" in summary
    assert "reproduced" not in summary

    doc = json.loads((full / "results.json").read_text())
    assert (doc["preset"], doc["verdict"], doc["reproduced"]) == ("full", "reproduced", True)
    assert "**Verdict.** reproduced" in (full / "summary.md").read_text()

    page = render_report(tmp_path)
    quick_row = next(r for r in page.split("</tr>") if ">quick</a>" in r)
    assert "indicative (quick preset)" in quick_row and "reproduced" not in quick_row


def test_preset_is_detected_from_the_config_and_overrides_are_recorded(tmp_path: Path) -> None:
    s = run_experiment(
        "selftest", SelftestConfig(n_draws=3), tmp_path / "a", backend="serial", progress=False
    )
    assert s.preset == "quick"
    s = run_experiment(
        "selftest", SelftestConfig(n_draws=4), tmp_path / "b", backend="serial", progress=False
    )
    assert s.preset == "full"
    manifest = json.loads((tmp_path / "b" / "manifest.json").read_text())
    assert manifest["overrides"] == {"n_draws": 4}
    with pytest.raises(ConfigError, match="unknown preset"):
        run_experiment(
            "selftest",
            SelftestConfig(),
            tmp_path / "c",
            preset="tiny",  # type: ignore[arg-type]
            backend="serial",
            progress=False,
        )


def test_a_seeds_only_quick_preset_is_detected(tmp_path: Path) -> None:
    name = "test-seeds-only-quick"
    register(
        Experiment(
            name=name,
            title="Seeds-only quick preset",
            thesis_ref="Fig 0.1",
            claim="The toy holds.",
            config_cls=ClaimConfig,
            units=_units,
            run_unit=_run_unit,
            aggregate=_aggregate,
            quick={},
            default_seeds=5,
            quick_seeds=2,
        )
    )
    try:
        kw = {"backend": "serial", "progress": False}
        quick = run_experiment(name, ClaimConfig(), tmp_path / "q", seeds=[0, 1], **kw)
        full = run_experiment(name, ClaimConfig(), tmp_path / "f", seeds=range(5), **kw)
        few = run_experiment(
            name, ClaimConfig(), tmp_path / "x", seeds=range(3), preset="full", **kw
        )
    finally:
        base._REGISTRY.pop(name, None)
    assert (quick.preset, quick.verdict[:25]) == ("quick", "indicative (quick preset)")
    assert (full.preset, full.verdict) == ("full", "reproduced")
    assert "the thesis's setting has 5 runs" in (tmp_path / "x" / "summary.md").read_text()
    assert few.verdict == "reproduced"
