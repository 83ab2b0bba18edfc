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
