"""control-budget (issue 16 item 4): the quick run, the verdict rule, config checks, a
deterministic unit, and the Mountain Car simulator against the real env."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from frugalrl.envs import MOUNTAIN_CAR_POWER, MountainCarSim
from frugalrl.errors import ConfigError
from frugalrl.experiments import get_experiment, resolve_config
from frugalrl.experiments.base import Unit, UnitContext
from frugalrl.experiments.control_budget import (
    ARMS,
    ENV_ID,
    ControlBudgetConfig,
    ControlBudgetStats,
    control_budget_verdict,
)
from frugalrl.models.testsets import uniform_box_triplets
from frugalrl.runner import run_experiment


def test_registered_with_honest_defaults_and_a_quick_preset() -> None:
    exp = get_experiment("control-budget")
    assert exp.config_cls is ControlBudgetConfig and exp.default_seeds == 5
    full = ControlBudgetConfig()
    assert full.arms == ARMS and full.real_sizes == (20, 50, 100, 300)
    assert (full.shaping, full.sim_power) == ("height", 0.0025)
    # PlannerConfig's defaults at full size but the horizon (10: chosen before the full run)
    p = full.planner()
    assert (p.horizon, p.samples, p.iterations, p.elites) == (10, 300, 4, 30)
    assert full.episodes == 10
    units = exp.units(full, list(range(5)))
    assert len(units) == 5 * (3 * 4 + 1)  # the simulator alone runs once per seed
    assert {u.params["L"] for u in units if u.params["arm"] == "simulator"} == {0}


def test_quick_preset_runs_and_writes_outputs(tmp_path: Path) -> None:
    exp = get_experiment("control-budget")
    config = resolve_config(exp.config_cls, preset=exp.quick)
    summary = run_experiment(
        "control-budget",
        config,
        tmp_path,
        seeds=list(range(exp.quick_seeds)),
        backend="serial",
        progress=False,
    )
    assert summary.n_computed == summary.n_units
    doc = json.loads((tmp_path / "results.json").read_text())
    assert doc["preset"] == "quick" and doc["verdict"].startswith("indicative (quick preset)")
    assert doc["measured"].startswith("Fewest real transitions to ≥ 90 % real success")
    assert "control_budget.png" in doc["figures"] and "success.csv" in doc["tables"]
    res = doc["results"]
    assert res["objective"].startswith("MountainCarContinuous-v0 reward + terminal height")
    assert set(res["success"]) == set(ARMS)
    assert set(res["success"]["simulator"]) == {"0"}
    for by_n in res["success"].values():
        for mean, *_ in by_n.values():
            assert 0.0 <= mean <= 1.0
    assert res["aim_met"] in (True, False)
    rows = (tmp_path / "success.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + 3 * len(config.real_sizes) + 1


def test_verdict_meets_the_aim_only_with_the_simulator() -> None:
    v = control_budget_verdict(
        ControlBudgetStats(
            success={
                "linear": {20: 0.3, 50: 0.4, 300: 0.96},
                "simulator": {0: 0.0},
                "simulator+correction": {20: 1.0, 50: 0.96},
            }
        )
    )
    assert v.aim_met is True and v.reproduced is None
    assert v.checks == {"target_only_meets": False, "simulator_arm_meets": True}
    assert v.meets == {"linear": [], "simulator": [], "simulator+correction": [20, 50]}
    assert v.fewest_to_90 == ("simulator+correction", 20, 1.0)
    assert v.fewest_to_90_target_only == ("linear", 300, 0.96)  # 300 > 50: not the aim
    assert "uses a simulator" in v.reason and "target-only arm does not" in v.reason


def test_verdict_not_met_and_the_boundaries() -> None:
    v = control_budget_verdict(
        ControlBudgetStats(
            success={
                "linear": {20: 0.94, 50: 0.9, 100: 1.0},
                "mlp_delta_small": {20: 0.0, 50: 0.5},
                "simulator": {0: 0.2},
            }
        )
    )
    assert v.aim_met is False
    assert v.checks == {"target_only_meets": False, "simulator_arm_meets": False}
    # 0.9 counts as reaching 90 %; the fewest rows win over a higher success at more rows
    assert v.fewest_to_90 == ("linear", 20, 0.94)
    # exactly 95 % from exactly 50 rows meets the aim, target only
    w = control_budget_verdict(ControlBudgetStats(success={"mlp_delta_small": {50: 0.95}}))
    assert w.aim_met is True and w.checks["target_only_meets"] is True
    none = control_budget_verdict(ControlBudgetStats(success={"linear": {20: 0.5}}))
    assert none.fewest_to_90 is None and none.fewest_to_90_target_only is None


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"arms": "ridge"}, "arms"),
        ({"arms": "linear,linear"}, "repeat"),
        ({"real_sizes": "50,20"}, "increasing"),
        ({"shaping": "speed"}, "shaping"),
        ({"sim_power": "0"}, "sim_power"),
        ({"episodes": "0"}, "episodes"),
    ],
)
def test_bad_config_is_refused(overrides: dict[str, str], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        resolve_config(ControlBudgetConfig, overrides=overrides)


def test_same_seed_gives_the_same_unit_result() -> None:
    exp = get_experiment("control-budget")
    config = resolve_config(
        exp.config_cls,
        overrides={"episodes": "1", "horizon": "5", "samples": "10", "iterations": "1"},
    )
    unit = Unit(key="arm=linear/L=20/seed=3", seed=3, params={"arm": "linear", "L": 20})

    def run() -> dict[str, object]:
        return exp.run_unit(config, unit, UnitContext(rng=np.random.default_rng(1), seed=1))

    a, b = run(), run()
    assert a["real_rows"] == 20 and a["episodes"] == 1
    for key in ("steps", "returns", "success_rate", "mean_return"):
        assert a[key] == b[key], key


def test_simulator_equals_the_real_env_step() -> None:
    rows = uniform_box_triplets(2000, rng=np.random.default_rng(0), env_id=ENV_ID)
    pred = MountainCarSim(MOUNTAIN_CAR_POWER).predict(rows.obs, rows.acts)
    np.testing.assert_allclose(pred, rows.next_obs, rtol=0, atol=1e-6)
    # the left wall stops the car: v' = 0 there
    wall = MountainCarSim().predict(np.array([[-1.19, -0.07]]), np.array([[-1.0]]))
    assert wall[0, 0] == -1.2 and wall[0, 1] == 0.0
    # a wrong power is a different simulator
    wrong = MountainCarSim(0.0025).predict(rows.obs, rows.acts)
    assert np.max(np.abs(wrong - rows.next_obs)) > 1e-4
    with pytest.raises(ValueError, match="power"):
        MountainCarSim(0.0)
