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
    if name == "tl-control":
        _check_tl_control_curves(doc, tmp_path)
    if name == "tl-mappings":
        _check_mapping_choice(doc, config)
    if name == "tl-physics-shift":
        _check_physics_shift(doc, config)
    if name == "tl-synthetic-budget":
        # the claim stands beside least squares on the same L target rows, per L
        by_l = doc["results"]["linear_by_target_size"]
        assert set(by_l) == {str(L) for L in config.target_sizes}
        assert all(v > 0 for v in by_l.values())
        assert "linear least squares on the same L target triplets" in doc["measured"]


def _check_physics_shift(doc: dict, config: object) -> None:
    """Every shift has a box error per model and L, the ratio table and the three MPC runs."""
    from frugalrl.experiments.transfer_physics_shift import (
        CEILING,
        CROSS_DOMAIN,
        CROSS_MODELS,
        MODELS,
    )

    res = doc["results"]
    sizes = list(config.target_sizes)  # type: ignore[attr-defined]
    assert set(res["box_error"]) == set(config.shifts)  # type: ignore[attr-defined]
    for shift, by_model in res["box_error"].items():
        # a cross-domain pair's transfer models are made from the GAAN-mapped rows
        assert set(by_model) == set(CROSS_MODELS if shift in CROSS_DOMAIN else MODELS)
        assert all(len(v) == len(sizes) and v[0][0] > 0 for v in by_model.values())
    assert "ratio.csv" in doc["tables"] and "physics_shift.png" in doc["figures"]
    # the three test sets in results.json, every model at every L (the ceiling at its own rows)
    for shift, by_set in res["test_set_error"].items():
        assert set(by_set) == {"uniform_box", "random_exploration", "task_trajectories"}
        for by_model in by_set.values():
            assert set(by_model) - {CEILING} <= set(res["box_error"][shift])
            assert all(v > 0 for m, by_l in by_model.items() for v in by_l.values())
        box = by_set["uniform_box"]
        for model, cis in res["box_error"][shift].items():
            assert [box[model][str(L)] for L in sizes] == pytest.approx([c[0] for c in cis])
    for control in res["control"].values():
        assert set(control) == {"transfer", "target_only", "ceiling"}
    assert res["aim_met"] in (True, False)


def _check_mapping_choice(doc: dict, config: object) -> None:
    """The mapping of record is the random-exploration argmin (the box only scores it); the box
    argmin is reported apart, as the oracle choice."""
    res = doc["results"]
    for L in config.target_sizes:  # type: ignore[attr-defined]
        pools = {k: v for k, v in res["median_error"].items() if f"_{L}^" in k and "[" in k}
        assert pools
        chosen = min(pools, key=lambda k: pools[k]["random"])
        assert res["chosen_mapping_per_L"][str(L)] == chosen
        assert res["oracle_mapping_per_L"][str(L)] == min(pools, key=lambda k: pools[k]["box"])
        t_l = res["median_error"][f"T_{L}"]["box"]
        assert res["aim_met"][str(L)] == (pools[chosen]["box"] <= 0.5 * t_l)


def _check_tl_control_curves(doc: dict, folder: Path) -> None:
    """The real-env learning curves and the §4.2.3 metrics table exist and are finite."""
    import numpy as np

    assert "real_success_curves.png" in doc["figures"] and "tl_metrics.csv" in doc["tables"]
    res = doc["results"]
    n_points = res["real_curves"]["x_iterations"][-1] + 1
    success = res["real_curves"]["success"]
    assert set(success) == set(res["policies"])
    for band in success.values():
        mean = np.asarray(band["mean"])
        assert mean.shape == (n_points,) and np.all((mean >= 0) & (mean <= 1))
    for band in res["real_curves"]["mean_return"].values():
        assert np.all(np.isfinite(band["mean"]))
    pairs = res["transfer_metrics"]["pairs"]
    assert len(pairs) == 9  # 3 transfer models + T_5000 vs T_300; those and T_300 vs real env
    for p in pairs:
        for name in ("jumpstart", "ultimate_policy", "auc_policy", "auc_baseline"):
            assert np.isfinite(p[name]["mean"])
    rows = (folder / "tl_metrics.csv").read_text().strip().splitlines()
    assert len(rows) == 1 + len(pairs)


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


def test_tl_mappings_never_chooses_on_the_box_test_set(tmp_path: Path) -> None:
    # Make the random-exploration argmin and the box argmin differ on purpose: the mapping of
    # record must follow the random-exploration set, the box argmin is only the oracle line.
    from frugalrl.runner.store import RunStore

    exp = get_experiment("tl-mappings")
    config = resolve_config(exp.config_cls, preset=exp.quick)
    run_experiment("tl-mappings", config, tmp_path, seeds=[0], backend="serial", progress=False)
    store = RunStore(tmp_path)
    units = exp.units(config, [0])
    results = {u.key: store.load_unit(u.key) for u in units}
    assert all(r is not None for r in results.values())
    L = config.target_sizes[0]
    pools = [k for k in results if f"/L={L}/" in k and "map=" in k]
    assert len(pools) >= 2
    good_on_random, good_on_box = pools[0], pools[1]
    for k in pools:
        results[k]["errors"] = {"random": 1.0, "box": 1.0}
    results[good_on_random]["errors"] = {"random": 1e-6, "box": 0.5}
    results[good_on_box]["errors"] = {"random": 0.5, "box": 1e-6}
    out = exp.aggregate(config, results).results
    chosen, oracle = out["chosen_mapping_per_L"][str(L)], out["oracle_mapping_per_L"][str(L)]
    assert chosen.endswith(f"[{good_on_random.split('map=')[1]}]")
    assert oracle.endswith(f"[{good_on_box.split('map=')[1]}]")
    assert out["median_error"][chosen]["box"] == 0.5
