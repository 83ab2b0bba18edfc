"""tl-physics-shift (issue 17 part 2): config checks, the pure helpers, a deterministic unit."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.errors import ConfigError
from frugalrl.experiments import get_experiment, resolve_config
from frugalrl.experiments.base import Unit, UnitContext
from frugalrl.experiments.transfer_physics_shift import (
    MODELS,
    SHIFTS,
    TEST_SETS,
    PhysicsShiftConfig,
    make_pendulum,
    swingup_torque,
    validation_split,
)

TINY = {
    "source_rows": 300,
    "target_sizes": "20,40",
    "ceiling_rows": 300,
    "test_rows": 200,
    "transition_epochs": 1,
    "control_episodes": 1,
    "control_size": 40,
    "control_horizon": 3,
    "control_samples": 5,
    "control_iterations": 1,
}


def test_registered_with_a_quick_preset() -> None:
    exp = get_experiment("tl-physics-shift")
    assert exp.config_cls is PhysicsShiftConfig and exp.default_seeds == 5
    quick = resolve_config(exp.config_cls, preset=exp.quick)
    assert quick.control_size in quick.target_sizes
    full = PhysicsShiftConfig()
    assert full.shifts == ("g11", "g14", "m1.3") and full.target_sizes == (20, 50, 100, 200, 300)
    assert (full.source_rows, full.ceiling_rows, full.test_rows) == (10_000, 10_000, 5000)


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"shifts": "g20"}, "shifts"),
        ({"shifts": "g14,g14"}, "repeat"),
        ({"target_sizes": "200,100"}, "increasing"),
        ({"control_size": "150"}, "control_size"),
        ({"validation_fraction": "1.5"}, "validation_fraction"),
        ({"control_episodes": "-1"}, "control_episodes"),
    ],
)
def test_bad_config_is_refused(overrides: dict[str, str], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        resolve_config(PhysicsShiftConfig, overrides=overrides)


def test_control_size_is_free_when_control_is_off() -> None:
    cfg = resolve_config(
        PhysicsShiftConfig, overrides={"control_episodes": "0", "control_size": "7"}
    )
    assert cfg.control_episodes == 0


def test_validation_split_holds_out_whole_episodes() -> None:
    assert validation_split(200, 20, 0.2) == 160  # 10 episodes, the last 2 held out
    assert validation_split(210, 20, 0.2) == 180  # 11 episodes (the last one partial)
    assert validation_split(40, 20, 0.2) == 20  # 2 episodes: at least one on each side
    assert validation_split(20, 20, 0.2) == 16  # one episode: its last rows
    assert validation_split(2, 20, 0.2) == 1
    with pytest.raises(ConfigError):
        validation_split(1, 20, 0.2)


@pytest.mark.parametrize("shift", sorted(SHIFTS))
def test_swingup_controller_swings_up_and_holds_each_target(shift: str) -> None:
    g, m = SHIFTS[shift]
    env = make_pendulum(g, m)
    assert env.unwrapped.m == m and env.unwrapped.g == g  # type: ignore[attr-defined]
    obs, _ = env.reset(seed=3)
    total = 0.0
    for _ in range(200):
        u = swingup_torque(obs, g=g, m=m)
        assert -2.0 <= u <= 2.0
        obs, r, *_ = env.step(np.array([u], dtype=np.float32))
        total += float(r)
    assert obs[0] > 0.99 and abs(obs[2]) < 0.1  # upright and still
    assert total > -400.0


def test_same_seed_gives_the_same_unit_result() -> None:
    exp = get_experiment("tl-physics-shift")
    config = resolve_config(exp.config_cls, overrides=TINY)
    unit = Unit(key="shift=g14/seed=0", seed=0, params={"shift": "g14"})

    def run() -> dict[str, object]:
        ctx = UnitContext(rng=np.random.default_rng(1), seed=1)
        return exp.run_unit(config, unit, ctx)

    a, b = run(), run()
    errors = np.asarray(a["errors"])
    assert errors.shape == (len(MODELS), 2, len(TEST_SETS)) and np.all(np.isfinite(errors))
    np.testing.assert_array_equal(errors, np.asarray(b["errors"]))
    np.testing.assert_array_equal(a["ceiling_errors"], b["ceiling_errors"])
    ca, cb = a["control"], b["control"]
    assert isinstance(ca, dict) and isinstance(cb, dict)
    for role in ("transfer", "target_only", "ceiling"):
        assert ca[role]["returns"] == cb[role]["returns"]
        assert ca[role]["model"] == cb[role]["model"]
    assert ca["validation_rows"] == 20
    # persistence does not depend on L
    p = MODELS.index("persistence")
    np.testing.assert_array_equal(errors[p, 0], errors[p, 1])
