"""tl-control's real-env learning curves, §4.2.3 transfer metrics and MPC arms (issue 16)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest

from frugalrl.errors import ConfigError
from frugalrl.experiments import get_experiment, resolve_config
from frugalrl.experiments.transfer_common import model_label
from frugalrl.experiments.transfer_control import (
    MPC_CLASSES,
    REAL,
    ArmResult,
    ControlConfig,
    _train_and_test,
    control_groups,
    curve_point,
    fewest_real_transitions_arm,
    mpc_arms,
)
from frugalrl.runner import run_experiment

TINY = ControlConfig(
    ddpg_iterations=2,
    ddpg_steps_per_iteration=60,
    ddpg_learning_starts=50,
    ddpg_gradient_steps=1,
    train_episode_steps=100,
    eval_episodes=2,
    eval_max_steps=60,
    curve_eval_episodes=3,
)


def test_curve_starts_at_the_untrained_policy() -> None:
    from frugalrl.rl.ddpg import make_ddpg

    env = gym.make(TINY.target_env, max_episode_steps=TINY.train_episode_steps)
    _, _, _, real = _train_and_test(TINY, env, seed=7, run_seed=3, progress=False)
    assert real.shape == (TINY.ddpg_iterations + 1, 2) and np.all(np.isfinite(real))
    assert np.all((real[:, 0] >= 0) & (real[:, 0] <= 1))
    untrained = make_ddpg(gym.make(TINY.target_env), TINY.ddpg(), seed=7)
    assert tuple(real[0]) == curve_point(TINY, untrained, 3)
    # fixed start states: the same policy evaluated twice gives the same point
    assert curve_point(TINY, untrained, 3) == curve_point(TINY, untrained, 3)


def _fake(config: ControlConfig, curves: dict[str, list[list[float]]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for group, labels in control_groups(config).items():
        for sd in range(len(next(iter(curves.values())))):
            r: dict[str, Any] = {"labels": labels}
            for i, lab in enumerate(labels):
                y = np.asarray(curves[lab][sd], dtype=np.float64)
                r[f"p{i}_curve"] = np.linspace(-1.0, 0.0, config.ddpg_iterations)
                r[f"p{i}_steps"] = np.full(4, 100)
                r[f"p{i}_reached"] = np.ones(4, dtype=bool)
                r[f"p{i}_eval_success"] = y
                r[f"p{i}_eval_return"] = -10.0 * (1 - y)
            out[f"train={group}/seed={sd}"] = r
    return out


def test_metrics_table_against_hand_computed_curves() -> None:
    config = ControlConfig(ddpg_iterations=2, ultimate_last=2)
    small = model_label(config.small_target)
    labels = [lab for labs in control_groups(config).values() for lab in labs]
    curves = {lab: [[0.2, 0.6, 1.0], [0.0, 1.0, 1.0]] for lab in labels}
    curves[small] = [[0.0, 0.0, 0.2], [0.0, 0.2, 0.2]]
    outcome = get_experiment("tl-control").aggregate(config, _fake(config, curves))
    pairs = {(p["policy"], p["baseline"]): p for p in outcome.results["transfer_metrics"]["pairs"]}
    row = pairs[("T_pend_300^5000", small)]
    assert row["n_runs"] == 2
    assert row["jumpstart"]["mean"] == pytest.approx(0.1)  # (0.2 + 0.0) / 2
    # AUCs: transfer 0.4 + 0.8 = 1.2 and 0.5 + 1 = 1.5; T_300 0.1 and 0.1 + 0.2 = 0.3
    assert row["auc_policy"]["mean"] == pytest.approx(1.35)
    assert row["auc_baseline"]["mean"] == pytest.approx(0.2)
    assert row["transfer_efficiency"]["mean"] == pytest.approx((11.0 + 4.0) / 2)
    assert row["ultimate_policy"]["mean"] == pytest.approx((0.8 + 1.0) / 2)
    assert row["ttt_policy"]["mean"] == pytest.approx(1.5) and row["ttt_baseline"]["mean"] is None
    lo, hi = row["auc_policy"]["ci"]
    assert 1.2 <= lo <= hi <= 1.5
    assert (REAL, small) not in pairs and (small, REAL) in pairs
    header, rows = outcome.tables["tl_metrics"]
    assert len(rows) == len(pairs) and len(header) == len(rows[0])
    assert "real_success_curves" in outcome.figures
    assert f"{'T_pend_300^5000'} vs {small} jumpstart" in outcome.key_numbers
    assert "efficiency +7.50" in outcome.measured


def test_results_without_curves_still_aggregate() -> None:
    config = ControlConfig(ddpg_iterations=2)
    labels = [lab for labs in control_groups(config).values() for lab in labs]
    res = _fake(config, {lab: [[0.0, 0.5, 1.0]] for lab in labels})
    for r in res.values():
        for k in [k for k in r if "_eval_" in k]:
            del r[k]
    outcome = get_experiment("tl-control").aggregate(config, res)
    assert "tl_metrics" not in outcome.tables and "real_success_curves" not in outcome.figures


def test_new_fields_are_validated() -> None:
    with pytest.raises(ConfigError, match="ultimate_last"):
        ControlConfig(ddpg_iterations=2, ultimate_last=4)
    with pytest.raises(ConfigError, match="success_threshold"):
        ControlConfig(success_threshold=1.5)
    with pytest.raises(ConfigError, match="curve_eval_episodes"):
        ControlConfig(curve_eval_episodes=0)


# --- MPC arms (issue 16 item 4) ---------------------------------------------------------------


def test_fewest_real_transitions_arm_on_hand_made_tables() -> None:
    rows = [
        ArmResult("DDPG in real env", 12000, 1.0),
        ArmResult("MPC on mlp_delta", 50, 0.92),
        ArmResult("MPC on linear", 20, 0.88),  # below 90 %: never chosen
        ArmResult("MPC on ensemble", 50, 0.96),
        ArmResult("DDPG in T_5000", 5000, 0.9),
    ]
    assert fewest_real_transitions_arm(rows) == ArmResult("MPC on ensemble", 50, 0.96)
    # a tie in transitions and success: the label in alphabetical order
    tied = [ArmResult("b", 20, 0.95), ArmResult("a", 20, 0.95), ArmResult("c", 10, 0.5)]
    assert fewest_real_transitions_arm(tied) == ArmResult("a", 20, 0.95)
    # exactly 90 % counts; nothing reaching it gives None
    assert fewest_real_transitions_arm([ArmResult("x", 300, 0.9)]) == ArmResult("x", 300, 0.9)
    assert fewest_real_transitions_arm([ArmResult("x", 20, 0.89)]) is None
    assert fewest_real_transitions_arm([]) is None
    best = fewest_real_transitions_arm(rows, level=0.99)
    assert best is not None and best.arm == "DDPG in real env"


def _fake_mpc(labels: list[str], model: str, n: int, rate: float, seed: int) -> dict[str, Any]:
    r: dict[str, Any] = {
        "mpc_labels": labels,
        "mpc_model": model,
        "objective": "MountainCarContinuous-v0 reward + terminal height (10·sin 3x)",
        "real_transitions": [n] * len(labels),
        "fit_seconds": 0.0,
    }
    for i in range(len(labels)):
        reached = np.arange(10) < round(10 * rate)
        r[f"m{i}_steps"] = np.where(reached, 150, 450)
        r[f"m{i}_reached"] = reached
        r[f"m{i}_returns"] = np.where(reached, 90.0, -5.0) + seed
        r[f"m{i}_plan_seconds_median"] = 0.01
    return r


def test_aggregate_names_the_fewest_transitions_arm_first() -> None:
    config = ControlConfig(ddpg_iterations=2, mpc_real_sizes=(20, 50))
    labels = [lab for labs in control_groups(config).values() for lab in labs]
    res = _fake(config, {lab: [[0.0, 0.5, 1.0], [0.0, 1.0, 1.0]] for lab in labels})
    for sd in (0, 1):
        res[f"mpc/model=linear/L=20/seed={sd}"] = _fake_mpc(
            ["MPC on linear"], "linear", 20, 0.8, sd
        )
        res[f"mpc/model=linear/L=50/seed={sd}"] = _fake_mpc(
            ["MPC on linear"], "linear", 50, 1.0, sd
        )
        res[f"mpc/model=T_300/seed={sd}"] = _fake_mpc(["MPC on T_300"], "T_300", 300, 1.0, sd)
    outcome = get_experiment("tl-control").aggregate(config, res)
    first = outcome.measured.split(". ")[0]
    assert first.startswith("Fewest real transitions to ≥ 90% real success: MPC on linear from 50")
    arms = outcome.results["arms"]
    assert arms["fewest_real_transitions"]["arm"] == "MPC on linear"
    by = {(r["arm"], r["real_transitions"]): r for r in arms["table"]}
    row = by[("MPC on linear", 20)]
    assert row["success_rate"] == pytest.approx(0.8) and row["runs"] == 2
    assert row["episodes"] == 20 and row["median_steps_to_goal"] == 150
    assert row["mean_return"] == pytest.approx(0.8 * 90 - 0.2 * 5 + 0.5)
    assert row["planning_seconds_per_step"] == pytest.approx(0.01)
    # the DDPG arms are in the table: in a model at its L, in the real env at its steps, and the
    # first real-env curve point at >= 90 % (iteration 2 on the mean curve [0, 0.75, 1])
    assert by[("DDPG in T_300", 300)]["success_rate"] == 1.0
    assert ("DDPG in real env", 2 * config.ddpg_steps_per_iteration) in by
    assert ("DDPG in real env, iteration 2", 2 * config.ddpg_steps_per_iteration) in by
    header, rows = outcome.tables["arms"]
    assert len(rows) == len(arms["table"]) and len(header) == len(rows[0])
    # the thesis's part is unchanged
    assert (
        outcome.results["claims"]
        == (
            get_experiment("tl-control")
            .aggregate(config, {k: v for k, v in res.items() if not k.startswith("mpc/")})
            .results["claims"]
        )
    )


def test_no_arm_reaching_90_percent_is_said() -> None:
    config = ControlConfig(ddpg_iterations=2)
    labels = [lab for labs in control_groups(config).values() for lab in labs]
    res = _fake(config, {lab: [[0.0, 0.0, 0.0]] for lab in labels})
    for r in res.values():
        r["p0_reached"] = np.zeros(4, dtype=bool)
        if "p1_reached" in r:
            for i in range(len(r["labels"])):
                r[f"p{i}_reached"] = np.zeros(4, dtype=bool)
    res["mpc/model=linear/L=20/seed=0"] = _fake_mpc(["MPC on linear"], "linear", 20, 0.5, 0)
    outcome = get_experiment("tl-control").aggregate(config, res)
    assert outcome.measured.startswith(
        "Fewest real transitions to ≥ 90% real success: no arm reaches it."
    )
    assert outcome.results["arms"]["fewest_real_transitions"] is None


def test_mpc_units_leave_the_ddpg_units_alone() -> None:
    exp = get_experiment("tl-control")
    on, off = ControlConfig(), ControlConfig(mpc=False)
    old = [u.key for u in exp.units(off, [0, 1])]
    assert old == [f"train={g}/seed={s}" for g in control_groups(off) for s in (0, 1)]
    keys = [u.key for u in exp.units(on, [0])]
    assert keys[:4] == [k for k in old if k.endswith("seed=0")]
    assert "mpc/model=transfer/seed=0" in keys and "mpc/model=ensemble/L=300/seed=0" in keys
    assert len(keys) == 4 + 3 + len(MPC_CLASSES) * 4
    assert mpc_arms(on)["transfer"] == [f"MPC on {t}" for t in control_groups(on)["transfer"]]
    # the planner is control-budget's
    from frugalrl.experiments.control_budget import ControlBudgetConfig

    assert on.planner() == ControlBudgetConfig().planner()
    assert on.mpc_shaping == ControlBudgetConfig().shaping


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"mpc_episodes": 0}, "mpc_episodes"),
        ({"mpc_real_sizes": (50, 20)}, "mpc_real_sizes"),
        ({"mpc_real_sizes": (1, 20)}, "mpc_real_sizes"),
        ({"mpc_real_sizes": (20, 6000)}, "target_pool_size"),
        ({"mpc_classes": ("cubic",)}, "mpc_classes"),
        ({"mpc_classes": ("linear", "linear")}, "repeat"),
        ({"mpc_samples": 1}, "mpc_samples"),
        ({"mpc_horizon": 0}, "mpc_horizon"),
        ({"mpc_shaping": "speed"}, "mpc_shaping"),
        ({"mpc": "yes"}, "mpc"),
        ({"mpc_classes": (), "mpc_experiment_models": False}, "plans on nothing"),
    ],
)
def test_mpc_fields_reject_bad_values(overrides: dict[str, Any], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        ControlConfig(**overrides)


def test_mpc_fields_resolve_from_the_command_line() -> None:
    cfg = resolve_config(
        ControlConfig, overrides={"mpc_real_sizes": "20,50", "mpc_classes": "linear"}
    )
    assert cfg.mpc_real_sizes == (20, 50) and cfg.mpc_classes == ("linear",)
    with pytest.raises(ConfigError):
        resolve_config(ControlConfig, overrides={"mpc_episodes": "-1"})


def test_quick_preset_has_the_mpc_arms(tmp_path: Path) -> None:
    exp = get_experiment("tl-control")
    config: ControlConfig = resolve_config(exp.config_cls, preset=exp.quick)
    run_experiment("tl-control", config, tmp_path, seeds=[0], backend="serial", progress=False)
    doc = json.loads((tmp_path / "results.json").read_text())
    table = doc["results"]["arms"]["table"]
    mpc = [r for r in table if r["method"] == "MPC"]
    expected = [lab for labs in mpc_arms(config).values() for lab in labs]
    assert [r["arm"] for r in mpc] == expected  # one L in the quick preset
    for r in mpc:
        assert 0.0 <= r["success_rate"] <= 1.0 and np.isfinite(r["mean_return"])
        assert r["episodes"] == config.mpc_episodes and r["planning_seconds_per_step"] > 0
        assert "terminal height" in r["objective"]
    assert {r["real_transitions"] for r in mpc if r["model"] in MPC_CLASSES} == {20}
    first = (tmp_path / "summary.md").read_text().split("**Measured.**", 1)[1].strip()
    assert first.lstrip("- ").startswith("Fewest real transitions to ≥ 90% real success:")
    assert (tmp_path / "arms.csv").read_text().count("\n") == 1 + len(table)
    assert "arms.png" in doc["figures"] and "arms.csv" in doc["tables"]


def test_mpc_plans_on_the_network_ddpg_trains_in() -> None:
    import torch

    from frugalrl.experiments.transfer_common import derive_seed, target_data
    from frugalrl.experiments.transfer_control import _fit_model, _planning_model

    config = ControlConfig(
        target_pool_size=400,
        large_target=400,
        small_target=100,
        transition_epochs=2,
        source_size=300,
        test_size=100,
    )
    tgt = target_data(config, 0, include_test=False)
    seed = derive_seed(0, "model", 100)
    net, env = _fit_model(config, tgt.pool[:100], tgt, seed)
    env.close()
    bundle = _planning_model(config, tgt.pool[:100], tgt, seed)
    core: Any = bundle.core  # the same TransitionModel class as `net`
    for a, b in zip(net.state_dict().values(), core.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    raw = tgt.normalizer.inverse_transform(tgt.pool[:5])
    expected = tgt.normalizer.obs.inverse_transform(
        net.predict(tgt.pool[:5].obs, tgt.pool[:5].acts)
    )
    assert np.allclose(bundle.predict(raw.obs, raw.acts), expected, atol=1e-5)


def test_mpc_unit_with_ensembles_and_the_guard() -> None:
    from frugalrl.experiments.base import Unit, UnitContext

    exp = get_experiment("tl-control")
    config: ControlConfig = resolve_config(
        exp.config_cls,
        preset=exp.quick,
        overrides={
            "source_size": 300,
            "target_pool_size": 400,
            "large_target": 400,
            "small_target": 100,
            "transition_epochs": 1,
            "ensemble_size": 2,
            "guard_quantile": 0.9,
            "mpc_horizon": 5,
            "ddpg_iterations": 1,
            "ultimate_last": 1,
        },
    )
    unit = Unit(key="mpc/model=T_100/seed=0", seed=0, params={"mpc": "T_100"})
    ctx = UnitContext(rng=np.random.default_rng(1), seed=1)
    out = exp.run_unit(config, unit, ctx)
    assert out["mpc_labels"] == ["MPC on T_100"] and out["real_transitions"] == [100]
    assert out["m0_reached"].shape == (config.mpc_episodes,)
    assert np.all(np.isfinite(out["m0_returns"]))
    again = exp.run_unit(config, unit, UnitContext(rng=np.random.default_rng(2), seed=2))
    assert np.array_equal(out["m0_returns"], again["m0_returns"])  # the run seed decides
