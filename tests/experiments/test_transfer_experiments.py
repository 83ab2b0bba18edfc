"""Helpers of the transfer experiments (tl-prediction, tl-synthetic-budget, tl-target-budget,
tl-control): the dataset cache, T_L^S names and pools, time-to-goal bookkeeping, DDPG curve points,
references, config checks, and determinism of a unit."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import torch

from frugalrl.data import Triplets, load_npz
from frugalrl.errors import ConfigError, ParameterError, ShapeError
from frugalrl.experiments import get_experiment, resolve_config
from frugalrl.experiments.base import Unit, UnitContext
from frugalrl.experiments.transfer_common import (
    CACHE_ENV_VAR,
    CacheWarning,
    cache_dir,
    cache_path,
    derive_seed,
    error_summary,
    evaluate_time_to_goal,
    exploration_triplets,
    mixed_training_set,
    model_label,
    reduced_settings,
    reference_errors,
    short_name,
    time_to_goal,
)
from frugalrl.experiments.transfer_control import ControlConfig, control_groups, iteration_curve
from frugalrl.experiments.transfer_prediction import PredictionConfig, prediction_models
from frugalrl.rl.ddpg import DDPGTrainingCurve

MC = "MountainCarContinuous-v0"


@pytest.fixture(autouse=True)
def _cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    root = tmp_path / "cache"
    monkeypatch.setenv(CACHE_ENV_VAR, str(root))
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield root
    torch.set_num_threads(previous)


# ---- dataset cache -----------------------------------------------------------------------------


def test_cache_dir_follows_the_environment(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert cache_dir() == tmp_path / "cache"
    monkeypatch.delenv(CACHE_ENV_VAR)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "frugalrl"
    p = cache_path(MC, 100, 7, episode_length=None)
    assert p.parent == tmp_path / "xdg" / "frugalrl" / "datasets"
    assert "n100" in p.name and "seed7" in p.name and "epenv" in p.name


def test_cached_datasets_are_deterministic_and_keyed(_cache: Path) -> None:
    a = exploration_triplets(MC, 120, 3)
    path = cache_path(MC, 120, 3)
    assert path.is_file()
    b = exploration_triplets(MC, 120, 3)  # read back from the cache
    fresh = exploration_triplets(MC, 120, 3, use_cache=False)
    for x in (b, fresh):
        np.testing.assert_array_equal(a.stacked(), x.stacked())
    other = exploration_triplets(MC, 120, 4)
    assert not np.array_equal(a.stacked(), other.stacked())
    short = exploration_triplets(MC, 120, 3, episode_length=10)
    assert cache_path(MC, 120, 3, episode_length=10).is_file()
    assert not np.array_equal(a.stacked(), short.stacked())
    # a prefix of a longer run is the shorter run (target sets are nested prefixes)
    np.testing.assert_array_equal(exploration_triplets(MC, 60, 3).stacked(), a[:60].stacked())
    assert load_npz(path).metadata["env_id"] == MC
    assert not [p for p in path.parent.iterdir() if p.name.endswith(".tmp")]


def test_corrupt_or_foreign_cache_files_are_recomputed(_cache: Path) -> None:
    good = exploration_triplets(MC, 50, 1, use_cache=False)
    path = cache_path(MC, 50, 1)
    path.parent.mkdir(parents=True)
    path.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.warns(CacheWarning, match="regenerating"):
        got = exploration_triplets(MC, 50, 1)
    np.testing.assert_array_equal(got.stacked(), good.stacked())
    assert load_npz(path).metadata["seed"] == 1  # the file was replaced by a valid one
    # a valid dataset written for another key at this path is not trusted either
    exploration_triplets(MC, 50, 2)
    os.replace(cache_path(MC, 50, 2), path)
    with pytest.warns(CacheWarning, match="another dataset"):
        again = exploration_triplets(MC, 50, 1)
    np.testing.assert_array_equal(again.stacked(), good.stacked())


def test_cache_writes_are_atomic(_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import frugalrl._io as fio

    def broken_fsync(fd: int) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(fio.os, "fsync", broken_fsync)
    with pytest.warns(CacheWarning, match="cannot write"):
        data = exploration_triplets(MC, 40, 5)
    assert len(data) == 40
    path = cache_path(MC, 40, 5)
    assert not path.exists()
    assert not list(path.parent.glob("*"))  # no partial or temporary file left


def test_discrete_actions_are_encoded_as_signed_floats() -> None:
    cp = exploration_triplets("CartPole-v1", 80, 0)
    assert cp.act_dim == 1 and set(np.unique(cp.acts)) == {-1.0, 1.0}


# ---- names, pools, references --------------------------------------------------------------------


def test_model_labels_follow_the_thesis_notation() -> None:
    assert model_label(200) == "T_200"
    assert model_label(0, 5000, "pend") == "T_pend^5000"
    assert model_label(200, 5000, "cp") == "T_cp_200^5000"
    assert model_label(200, 10000, "multi") == "T_multi_200^10000"
    assert short_name("Pendulum-v1") == "pend" and short_name("CartPole-v1") == "cp"
    assert short_name("ns/Hopper-v5") == "hopper"
    with pytest.raises(ParameterError, match="both counts are 0"):
        model_label(0)
    with pytest.raises(ParameterError, match="source"):
        model_label(10, 10)
    with pytest.raises(ParameterError, match="count"):
        model_label(-1)
    labels = [m[0] for m in prediction_models(PredictionConfig())]
    assert labels == [
        "T_200",
        "T_5000",
        "T_pend^5000",
        "T_cp^5000",
        "T_pend_200^5000",
        "T_cp_200^5000",
        "T_multi_200^10000",
    ]
    assert control_groups(ControlConfig())["transfer"] == [
        "T_pend_300^5000",
        "T_cp_300^5000",
        "T_multi_300^10000",
    ]


def _rows(n: int, value: float) -> Triplets:
    return Triplets(np.full((n, 2), value), np.full((n, 1), value), np.full((n, 2), value))


def test_mixed_training_sets_take_the_first_rows_of_each_part() -> None:
    target, syn_a, syn_b = _rows(10, 0.0), _rows(8, 1.0), _rows(8, 2.0)
    mixed = mixed_training_set(target, 4, [syn_a, syn_b], 3)
    assert len(mixed) == 4 + 2 * 3
    np.testing.assert_array_equal(mixed.obs[:, 0], [0] * 4 + [1] * 3 + [2] * 3)
    assert len(mixed_training_set(target, 0, [syn_a], 8)) == 8  # synthetic only, T_src^S
    assert len(mixed_training_set(target, 10, [syn_a], 0)) == 10  # target only, T_L
    with pytest.raises(ParameterError, match="target rows"):
        mixed_training_set(target, 11, [], 0)
    with pytest.raises(ParameterError, match="synthetic rows"):
        mixed_training_set(target, 1, [syn_a], 9)
    with pytest.raises(ParameterError, match="empty"):
        mixed_training_set(target, 0, [], 0)
    with pytest.raises(ShapeError):
        mixed_training_set(
            target, 1, [Triplets(np.zeros((3, 3)), np.zeros((3, 1)), np.zeros((3, 3)))], 1
        )


def test_references_and_error_summary() -> None:
    rng = np.random.default_rng(0)
    s, a = rng.uniform(-1, 1, (50, 2)), rng.uniform(-1, 1, (50, 1))
    data = Triplets(s, a, 0.5 * s + a)  # exactly affine
    refs = reference_errors(data[:30], data[30:])
    np.testing.assert_allclose(refs["persistence"], np.sum((data[30:].next_obs - s[30:]) ** 2, 1))
    assert np.max(refs["linear"]) < 1e-20
    summ = error_summary([1.0, 2.0, 3.0, 4.0, 100.0])
    assert summ == {"median": 3.0, "q25": 2.0, "q75": 4.0, "mean": 22.0, "n": 5}
    with pytest.raises(ParameterError):
        error_summary([])


def test_derived_seeds_are_stable_and_distinct() -> None:
    assert derive_seed(0, "target-train", MC) == derive_seed(0, "target-train", MC)
    seeds = {derive_seed(s, role) for s in range(3) for role in ("a", "b")}
    assert len(seeds) == 6 and all(0 <= x < 2**63 for x in seeds)


# ---- time to goal --------------------------------------------------------------------------------


def test_time_to_goal_keeps_failures() -> None:
    ttg = time_to_goal([0, 5, 450, 0, 30], 450)
    assert ttg.steps.tolist() == [450, 5, 450, 450, 30]
    assert ttg.reached.tolist() == [False, True, True, False, True]
    assert ttg.n == 5 and ttg.success_rate == 0.6
    assert ttg.median_steps == 450.0  # failures count as the step limit
    assert ttg.median_success_steps == 30.0
    assert ttg.to_dict()["failures"] == 2
    none = time_to_goal([0, 0], 450)
    assert none.success_rate == 0.0 and none.median_success_steps is None
    with pytest.raises(ParameterError, match=r"0\.\.450"):
        time_to_goal([451], 450)
    with pytest.raises(ParameterError, match="whole"):
        time_to_goal([1.5], 450)
    with pytest.raises(ShapeError):
        time_to_goal([[1]], 450)


def test_evaluate_time_to_goal_in_the_real_env() -> None:
    def pump(obs: np.ndarray) -> np.ndarray:  # push along the velocity: reaches the goal
        return np.where(obs[:, 1:2] >= 0, 1.0, -1.0)

    def idle(obs: np.ndarray) -> np.ndarray:
        return np.zeros((obs.shape[0], 1))

    good = evaluate_time_to_goal(pump, MC, 6, max_steps=450, seed=0)
    bad = evaluate_time_to_goal(idle, MC, 6, max_steps=450, seed=0)
    assert good.n == bad.n == 6  # failures are not dropped
    assert good.success_rate == 1.0 and good.steps.max() < 450
    assert bad.success_rate == 0.0 and bad.steps.tolist() == [450] * 6
    again = evaluate_time_to_goal(pump, MC, 6, max_steps=450, seed=0)
    np.testing.assert_array_equal(good.steps, again.steps)
    short = evaluate_time_to_goal(pump, MC, 6, max_steps=20, seed=0)
    assert short.success_rate == 0.0 and short.max_steps == 20


def test_iteration_curve_smooths_finished_episodes() -> None:
    curve = DDPGTrainingCurve(
        timesteps=np.array([150, 250, 260, 590], dtype=np.int64),
        returns=np.array([1.0, 2.0, 3.0, 10.0]),
        lengths=np.array([150, 100, 10, 330], dtype=np.int64),
    )
    pts = iteration_curve(curve, 6, 100, window=2)
    assert np.isnan(pts[0])  # no episode finished in the first 100 steps
    np.testing.assert_allclose(pts[1:], [1.0, 2.5, 2.5, 2.5, 6.5])


# ---- configs ------------------------------------------------------------------------------


def test_config_checks_and_quick_caveat() -> None:
    with pytest.raises(ConfigError, match="target_pool_size"):
        resolve_config(PredictionConfig, overrides={"small_target": "6000"})
    with pytest.raises(ConfigError, match="budgets"):
        resolve_config(
            get_experiment("tl-synthetic-budget").config_cls, overrides={"budgets": "0,9000"}
        )
    with pytest.raises(ConfigError, match="increasing"):
        resolve_config(
            get_experiment("tl-target-budget").config_cls, overrides={"target_sizes": "300,100"}
        )
    with pytest.raises(ConfigError, match="Mountain Car"):
        resolve_config(ControlConfig, overrides={"target_env": "Pendulum-v1"})
    exp = get_experiment("tl-prediction")
    quick = resolve_config(exp.config_cls, preset=exp.quick)
    assert any(s.startswith("autoencoder_epochs=2") for s in reduced_settings(quick))
    assert reduced_settings(PredictionConfig()) == []
    assert PredictionConfig().autoencoder_epochs == 68  # Table 4.2 defaults
    assert PredictionConfig().test_size == 50_000
    import dataclasses

    from frugalrl.rl.ddpg import THESIS_DDPG

    # Table 4.3 (20 × 600 transitions) in every field; the thesis states no exploration noise,
    # and the preset's 0.04 does not solve the real env, so the experiment explores with 0.5.
    ddpg = ControlConfig().ddpg()
    assert dataclasses.replace(ddpg, noise_sigma=THESIS_DDPG.noise_sigma) == THESIS_DDPG
    assert ddpg.noise_sigma == 0.5
    assert (ControlConfig().eval_episodes, ControlConfig().eval_max_steps) == (500, 450)


def test_prediction_unit_is_deterministic() -> None:
    exp = get_experiment("tl-prediction")
    config = resolve_config(
        exp.config_cls,
        preset=exp.quick,
        overrides={
            "source_size": 300,
            "target_pool_size": 400,
            "large_target": 400,
            "small_target": 50,
            "test_size": 300,
            "transition_epochs": 1,
            "compare_delta": False,
        },
    )
    unit = Unit(key="seed=0", seed=0)

    def run() -> dict[str, object]:
        seq = np.random.SeedSequence(1)
        ctx = UnitContext(rng=np.random.default_rng(seq), seed=1)
        return exp.run_unit(config, unit, ctx)

    a, b = run(), run()
    assert a["labels"] == b["labels"] and len(a["labels"]) == 7 + 3
    np.testing.assert_array_equal(a["errors"], b["errors"])
    assert np.asarray(a["errors"]).shape == (10, 300)


def test_prediction_unit_reports_the_protocol_on_three_test_sets() -> None:
    from frugalrl.experiments.transfer_common import TEST_SETS
    from frugalrl.experiments.transfer_prediction import protocol_groups

    exp = get_experiment("tl-prediction")
    config = resolve_config(
        exp.config_cls,
        preset=exp.quick,
        overrides={
            "source_size": 200,
            "target_pool_size": 300,
            "large_target": 300,
            "small_target": 40,
            "test_size": 200,
            "transition_epochs": 1,
        },
    )
    ctx = UnitContext(rng=np.random.default_rng(0), seed=0)
    res = exp.run_unit(config, Unit(key="seed=0", seed=0), ctx)
    proto = res["protocol"]
    assert tuple(proto) == TEST_SETS
    only, trans = protocol_groups(config)
    for table in proto.values():
        assert {"persistence", "linear LS", *only, *trans} <= set(table)
        assert all(s["n"] == 200 for s in table.values())
    assert res["validation_choice"] in {"linear", "linear_residual", "mlp", "mlp_delta", "ensemble"}
    # Linear dynamics away from the walls: linear LS beats persistence on every test set.
    for table in proto.values():
        assert table["linear LS"]["median"] < table["persistence"]["median"]


def test_protocol_aggregation_and_transfer_verdict() -> None:
    from frugalrl.experiments.transfer_common import (
        protocol_table,
        seed_ci,
        transfer_verdict,
    )

    def run(scale: float) -> dict[str, dict[str, dict[str, float]]]:
        return {
            "uniform_box": {
                "persistence": {"median": 1.0 * scale},
                "linear LS": {"median": 0.5 * scale},
                "T_L [mlp]": {"median": 0.4 * scale},
                "mix": {"median": 0.1 * scale},
            }
        }

    table, rows = protocol_table([run(1.0), run(1.2), run(0.8)])
    t = table["uniform_box"]
    assert t["mix"]["mean"] == pytest.approx(0.1) and t["mix"]["n"] == 3
    assert 0.08 <= t["mix"]["lo"] <= 0.1 <= t["mix"]["hi"] <= 0.12  # bootstrap stays in range
    assert t["mix"]["beats_persistence"] and t["mix"]["beats_linear"]
    assert len(rows) == 4
    v = transfer_verdict(t, ["linear LS", "T_L [mlp]"], ["mix"])
    assert v["helped"] and v["clearly"] and v["best_target_only"] == "T_L [mlp]"
    assert v["ratio"] == pytest.approx(0.25)
    worse = transfer_verdict(t, ["linear LS", "mix"], ["T_L [mlp]"])
    assert not worse["helped"] and "did NOT help" in worse["text"]
    assert seed_ci([2.0]) == (2.0, None, None)
    m, lo, hi = seed_ci([1.0, 2.0, 3.0, 4.0, 5.0])
    assert m == 3.0 and lo is not None and hi is not None and 1.0 <= lo < 3.0 < hi <= 5.0


def test_control_guard_needs_an_ensemble() -> None:
    with pytest.raises(ConfigError, match="ensemble_size >= 2"):
        resolve_config(ControlConfig, overrides={"guard_penalty": "1.0"})
    with pytest.raises(ConfigError, match="penalty"):
        resolve_config(ControlConfig, overrides={"ensemble_size": "3", "guard_penalty": "-1"})
    cfg = resolve_config(
        ControlConfig, overrides={"ensemble_size": "3", "guard_max_disagreement": "0.2"}
    )
    assert cfg.ensemble_size == 3 and cfg.guard_max_disagreement == 0.2
    assert ControlConfig().ensemble_size == 1  # the thesis's single networks by default


def test_control_guard_quantile_is_checked() -> None:
    with pytest.raises(ConfigError, match="ensemble_size >= 2"):
        resolve_config(ControlConfig, overrides={"guard_quantile": "0.99"})
    with pytest.raises(ConfigError, match="not both"):
        resolve_config(
            ControlConfig,
            overrides={
                "ensemble_size": "3",
                "guard_quantile": "0.99",
                "guard_max_disagreement": "0.2",
            },
        )
    with pytest.raises(ConfigError, match="guard_quantile"):
        resolve_config(ControlConfig, overrides={"ensemble_size": "3", "guard_quantile": "0"})
    cfg = resolve_config(ControlConfig, overrides={"ensemble_size": "3", "guard_quantile": "0.99"})
    assert cfg.guard_quantile == 0.99 and ControlConfig().guard_quantile is None


def test_control_unit_calibrates_and_records_the_guard() -> None:
    exp = get_experiment("tl-control")
    config = resolve_config(
        exp.config_cls,
        preset=exp.quick,
        overrides={
            "source_size": 300,
            "target_pool_size": 400,
            "large_target": 400,
            "small_target": 100,
            "ddpg_iterations": 1,
            "ddpg_steps_per_iteration": 50,
            "ddpg_learning_starts": 20,
            "eval_episodes": 2,
            "transition_epochs": 1,
            "ensemble_size": 2,
            "guard_quantile": 0.9,
            "ultimate_last": 1,
            "curve_eval_episodes": 1,
        },
    )
    unit = Unit(key="train=T_100/seed=0", seed=0, params={"group": "T_100"})
    ctx = UnitContext(rng=np.random.default_rng(np.random.SeedSequence(1)), seed=1)
    out = exp.run_unit(config, unit, ctx)
    threshold = float(out["p0_guard_threshold"])  # type: ignore[arg-type]
    assert np.isfinite(threshold) and threshold > 0
    outcome = exp.aggregate(config, {unit.key: out})
    assert outcome.results["policies"]["T_100"]["guard_threshold_per_run"] == [threshold]
    assert "0.9 quantile" in outcome.measured and f"T_100 {threshold:.3g}" in outcome.measured
