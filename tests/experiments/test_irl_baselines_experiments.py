"""The irl-baselines comparison and the Fig 3.3 step-size grid of irl-sample-efficiency."""

from __future__ import annotations

import math

import numpy as np
import pytest

from frugalrl.errors import ConfigError
from frugalrl.experiments import Unit, config_to_dict, get_experiment, resolve_config
from frugalrl.experiments.irl_baselines import BaselinesConfig, samples_above
from frugalrl.runner import run_unit_by_name

_SMALL = {
    "sample_budget": 1_200,
    "pitch_sample_budget": 1_200,
    "irl_n_gammas": 6,
    "irl_n_theta0": 6,
    "irl_max_iter": 10,
    "n_eval_states": 5,
    "eval_horizon": 10,
    "methods": ["sample_aware", "sample_aware_demos", "bc", "girl", "al_projection"],
}


def _unit(case: str, seed: int, **over: object) -> dict[str, object]:
    exp = get_experiment("irl-baselines")
    cfg = config_to_dict(resolve_config(exp.config_cls, overrides={**_SMALL, **over}))
    res, _ = run_unit_by_name(
        "irl-baselines", cfg, Unit(key=f"case={case}/seed={seed}", seed=seed, params={"case": case})
    )
    return res


def test_samples_above_is_one_sided() -> None:
    s = [0, 10, 20, 30]
    assert samples_above(s, [-5, 1, -1, 2], 0.0) == 30
    assert samples_above(s, [1, 2, 3, 4], 0.0) == 0
    assert math.isinf(samples_above(s, [1, 2, 3, -4], 0.0))


def test_scalar_unit_is_deterministic_and_validates_rewards() -> None:
    a = _unit("scalar", 1)
    b = _unit("scalar", 1)
    np.testing.assert_array_equal(a["reach"], b["reach"])
    np.testing.assert_array_equal(a["samples.sample_aware"], b["samples.sample_aware"])
    methods = list(a["methods"])  # type: ignore[call-overload]
    # BC of the linear expert is within 5 % of its gain (a row at 0 samples).
    assert a["reach"][methods.index("bc")] == 0.0  # type: ignore[index]
    # The expert-recovering formulation: γ* = 0 and a greedy gain equal to the expert's.
    j = methods.index("sample_aware")
    assert a["gamma"][j] == 0.0  # type: ignore[index]
    assert a["greedy_gain_error"][j] < 1e-6  # type: ignore[index]
    assert np.asarray(a["samples.girl"])[-1] <= 1_200


def test_saturated_and_pitch_units_run() -> None:
    sat = _unit("scalar_saturated_shift", 0, methods=["sample_aware", "bc"])
    assert sat["criterion"] == "return"
    assert np.isfinite(sat["expert_return"])  # type: ignore[arg-type]
    pitch = _unit("pitch", 0, methods=["sample_aware", "bc"])
    assert np.asarray(pitch["target_gain"]).shape == (3,)


def test_baselines_config_validation() -> None:
    with pytest.raises(ConfigError, match="unknown case"):
        BaselinesConfig(cases=("nope",))
    with pytest.raises(ConfigError, match="unknown method"):
        BaselinesConfig(methods=("nope",))
    with pytest.raises(ConfigError):
        BaselinesConfig(shift_range=(3.0, 1.0))
    with pytest.raises(ConfigError):
        BaselinesConfig(sample_budget=0)


# -- Fig 3.3 step-size grid ------------------------------------------------------------------------


def test_sample_efficiency_unit_runs_the_step_size_grid() -> None:
    exp = get_experiment("irl-sample-efficiency")
    over = {
        "sample_budget": 400,
        "eval_horizon": 5,
        "n_eval_states": 3,
        "irl_n_gammas": 5,
        "irl_n_theta0": 5,
        "learning_rates": [0.1, 1.0],
        "real_horizons": [2],
    }
    cfg = config_to_dict(resolve_config(exp.config_cls, overrides=over))
    unit = Unit(
        key="setting=real_H2/split=train/seed=10000",
        seed=10_000,
        params={"setting": "real_H2", "split": "train"},
    )
    res, _ = run_unit_by_name("irl-sample-efficiency", cfg, unit)
    assert res["split"] == "train"
    grid = np.asarray(res["grid_eta"])
    assert grid.shape == (4, np.asarray(res["samples"]).size)
    # The configured step size (0.1, inv_sqrt) is one grid point and reuses the same run.
    np.testing.assert_array_equal(grid[2], res["eta"])
    units = exp.units(resolve_config(exp.config_cls, overrides=over), [0, 1])
    assert sum(u.params["split"] == "train" for u in units) == 2 * 5
    with pytest.raises(ConfigError, match="training seeds"):
        exp.units(resolve_config(exp.config_cls, overrides=over), [10_001])


def test_step_size_study_chooses_on_train_and_reports_on_test() -> None:
    from frugalrl.experiments.irl_sample_efficiency import (
        SampleEfficiencyConfig,
        _step_size_stats,
        _step_size_text,
    )

    cfg = SampleEfficiencyConfig(
        real_horizons=(2,), learning_rates=(0.1, 1.0), lr_schedules=("constant",), n_train_seeds=2
    )
    eta_e = -0.5884
    samples = np.array([0.0, 100.0, 200.0, 300.0])
    fast = np.array([0.0, eta_e, eta_e, eta_e])  # within 5 % from 100 samples
    slow = np.array([0.0, 0.0, eta_e, eta_e])  # from 200
    never = np.zeros(4)
    results = {}
    # IRL: lr 1.0 fast on train; real: lr 0.1 slow, lr 1.0 never on train.
    for split, seeds in (("train", (10_000, 10_001)), ("test", (0, 1))):
        for s in seeds:
            results[f"setting=irl/split={split}/seed={s}"] = {
                "setting": "irl",
                "split": split,
                "samples": samples,
                "grid_eta": np.stack([slow, fast]),
            }
            results[f"setting=real_H2/split={split}/seed={s}"] = {
                "setting": "real_H2",
                "split": split,
                "samples": samples,
                "grid_eta": np.stack([slow if split == "train" else fast, never]),
            }
    study, rows = _step_size_stats(cfg, results, eta_e)
    text = _step_size_text(cfg, study)
    assert study["chosen"]["irl"]["learning_rate"] == 1.0
    assert study["chosen"]["real_H2"]["learning_rate"] == 0.1
    # Held-out: both arms reach at 100 samples with their chosen step sizes: ratio 1.
    assert study["ratios"]["real_H2"]["ratios"] == [1.0, 1.0]
    assert len(rows) == 2 * 2 * 2  # settings × splits × grid points
    assert "held-out" in text


def test_aggregate_labels_small_runs_indicative_and_compares_to_the_best_baseline() -> None:
    over = {"methods": ["sample_aware", "bc", "girl"], "cases": ["scalar"]}
    results = {f"case=scalar/seed={s}": _unit("scalar", s, **over) for s in (0, 1)}
    cfg = resolve_config(BaselinesConfig, overrides={**_SMALL, **over})
    out = get_experiment("irl-baselines").aggregate(cfg, results)
    assert out.measured.startswith("INDICATIVE ONLY")
    header, rows = out.tables["comparison"]
    assert len(rows) == 3 and header[0] == "case"
    comp = out.results["cases"]["scalar"]["comparison"]
    assert comp["best_baseline"] in ("bc", "girl")


def test_mountaincar_irl_features_recover_a_linear_expert_at_gamma_zero() -> None:
    from frugalrl.experiments.irl_baselines import (
        MountainCarImitationFeatures,
        mountaincar_irl_problem,
    )
    from frugalrl.experiments.irl_mountaincar import MountainCarFeatures
    from frugalrl.irl import potential

    rng = np.random.default_rng(0)
    w = np.array([-0.3, 0.8, 0.1])

    def expert(s: np.ndarray) -> np.ndarray:
        return (MountainCarFeatures()(np.atleast_2d(s)) @ w).reshape(-1, 1)

    s = np.column_stack([rng.uniform(-1.2, 0.5, 300), rng.uniform(-0.07, 0.07, 300)])
    a = expert(s) + 0.3 * rng.standard_normal((300, 1))
    s2 = s + 0.01 * rng.standard_normal(s.shape)
    problem = mountaincar_irl_problem(expert, s, a, s2, np.zeros(300, dtype=bool))
    phi = MountainCarImitationFeatures()(s, a)
    assert phi.shape == (300, 4)
    np.testing.assert_allclose(phi[:, 0], -(a[:, 0] ** 2))
    # r₁'s action monomials, θ ∝ (1, 2w): at γ = 0 the expert is Q̂'s greedy policy and the
    # slack vanishes, so the feasible set is η^E alone and F = 0; another target gives F > 0.
    true = np.concatenate([[1.0], 2.0 * w])
    assert potential(problem, true / np.linalg.norm(true), 0.0).value < 1e-8
    wrong = np.concatenate([[1.0], 2.0 * (w + np.array([0.3, 0.0, 0.0]))])
    assert potential(problem, wrong / np.linalg.norm(wrong), 0.0).value > 1e-3


def test_mountaincar_unit_runs_sample_aware_irl_and_reports_its_validation() -> None:
    small = {
        "mc_sample_budget": 1_000,
        "mc_checkpoints": 2,
        "mc_eval_episodes": 1,
        "mc_demo_episodes": 1,
        "mc_irl_n_gammas": 4,
        "mc_irl_n_directions": 20,
        "irl_max_iter": 5,
    }
    res = _unit("mountaincar", 0, **small)
    methods = list(res["methods"])  # type: ignore[call-overload]
    assert methods == ["bc", "bc_imitation", "sample_aware_irl", "real_reward"]
    irl = res["irl.mountaincar"]
    assert isinstance(irl, dict)
    assert 0.0 <= irl["gamma"] <= 0.99 and len(irl["theta"]) == 4
    assert np.linalg.norm(irl["theta"]) <= 1.0 + 1e-9
    assert isinstance(irl["validation_flagged"], bool) and irl["validation_message"]
    assert res["gamma"][methods.index("sample_aware_irl")] == pytest.approx(irl["gamma"])  # type: ignore[index]
    assert np.asarray(res["samples.sample_aware_irl"])[-1] <= 1_000
