"""tl-physics-shift (issue 17 part 2): config checks, the pure helpers, a deterministic unit."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.errors import ConfigError
from frugalrl.experiments import get_experiment, resolve_config
from frugalrl.experiments.base import Unit, UnitContext
from frugalrl.experiments.transfer_physics_shift import (
    CROSS_MODELS,
    CROSS_TRANSFER,
    IP_BOX,
    MODELS,
    PRIOR_MODELS,
    SHIFTS,
    TARGET_ONLY,
    TEST_SETS,
    TRANSFER,
    PhysicsShiftConfig,
    PhysicsShiftStats,
    controller_state_rows,
    cross_models,
    gaan_mapped_rows,
    lqr_gain,
    make_inverted_pendulum,
    make_mountain_car,
    make_pendulum,
    median_error,
    physics_shift_verdict,
    prior_labels,
    shift_data,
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
    assert full.shifts == ("g11", "g14", "m1.3", "ip-pole3", "mc-power")
    assert full.target_sizes == (20, 50, 100, 200, 300)
    # the cross-domain GAAN at Table 4.2's settings
    gaan = (full.autoencoder_epochs, full.disc_pretrain_epochs, full.disc_adversarial_epochs)
    assert gaan == (68, 23, 18) and full.adversarial_iterations == 20
    assert (full.source_rows, full.ceiling_rows, full.test_rows) == (10_000, 10_000, 5000)
    # the long cross-domain units are scheduled first; every (shift, seed) once
    keys = [u.key for u in exp.units(full, [0, 1])]
    assert keys[:2] == ["shift=mc-power/seed=0", "shift=mc-power/seed=1"]
    assert sorted(keys) == sorted(f"shift={sh}/seed={s}" for sh in full.shifts for s in (0, 1))


@pytest.mark.parametrize(
    ("overrides", "match"),
    [
        ({"shifts": "g20"}, "shifts"),
        ({"shifts": "g14,g14"}, "repeat"),
        ({"mapping_priors": "gw,gw"}, "repeat"),
        ({"mapping_priors": "gaan"}, "mapping_priors"),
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


def test_shift_data_are_the_units_rows_and_every_target_only_class_is_fitted() -> None:
    """:func:`shift_data` gives the unit's own rows (a linear LS refitted on its pool gives the
    unit's linear LS errors), and the unit fits every target-only class of the protocol."""
    from frugalrl.models import fit_linear_model

    exp = get_experiment("tl-physics-shift")
    config = resolve_config(exp.config_cls, overrides={**TINY, "control_episodes": 0})
    unit = Unit(key="shift=m1.3/seed=3", seed=3, params={"shift": "m1.3"})
    out = exp.run_unit(config, unit, UnitContext(rng=np.random.default_rng(1), seed=1))
    pool, tests = shift_data(config, "m1.3", 3)
    assert len(pool) == 40 and set(tests) == set(TEST_SETS)
    errors = np.asarray(out["errors"])
    i = MODELS.index("linear LS")
    for j, L in enumerate(config.target_sizes):
        model = fit_linear_model(pool[:L])
        got = [median_error(model, tests[k]) for k in TEST_SETS]
        np.testing.assert_allclose(got, errors[i, j], rtol=1e-12)
    assert out["models"][: len(TARGET_ONLY)] == list(TARGET_ONLY)
    assert {"linear + residual MLP (target)", "Δs ensemble (target)"} <= set(TARGET_ONLY)
    only = errors[: len(TARGET_ONLY)]
    assert np.all(np.isfinite(only)) and np.all(only > 0)
    # five different classes give five different errors on the box
    assert len(set(only[:, 1, 0].tolist())) == len(TARGET_ONLY)


GAAN_TINY = {
    "disc_pretrain_epochs": 1,
    "disc_adversarial_epochs": 1,
    "autoencoder_epochs": 1,
    "adversarial_iterations": 1,
}


def test_cross_domain_models_follow_the_mapping_priors() -> None:
    assert cross_models(PhysicsShiftConfig()) == CROSS_MODELS
    assert prior_labels(["gw"]) == tuple(f"GW {m}" for m in PRIOR_MODELS)
    assert CROSS_MODELS[-6:] == prior_labels(["structured", "gw"])
    gaan_only = resolve_config(PhysicsShiftConfig, overrides={"mapping_priors": ""})
    assert gaan_only.mapping_priors == ()
    assert cross_models(gaan_only) == TARGET_ONLY + CROSS_TRANSFER


def test_structured_and_gw_priors_are_corrected_by_the_target_rows() -> None:
    """Each prior mapping's model alone and corrected, on a cross-domain unit's own rows: the
    linear correction fitted on the target rows beats the mapped model alone on the box."""
    from frugalrl.experiments.transfer_physics_shift import (
        _delta_spec,
        _prior_models,
        pair,
        source_rows,
    )

    config = resolve_config(
        PhysicsShiftConfig, overrides={**TINY, **GAAN_TINY, "shifts": "mc-power"}
    )
    source = source_rows(config, "mc-power", 0)
    pool, tests = shift_data(config, "mc-power", 0)
    task, spec = pair("mc-power").task, _delta_spec(config)
    for kind in ("structured", "gw"):
        models = _prior_models(kind, config, spec, source, pool[:40], 5, task)  # type: ignore[arg-type]
        assert tuple(models) == prior_labels([kind])
        err = {k: median_error(m, tests["uniform_box"]) for k, m in models.items()}
        assert all(np.isfinite(e) and e > 0 for e in err.values())
        name = prior_labels([kind])
        assert err[name[1]] < err[name[0]]
        again = _prior_models(kind, config, spec, source, pool[:40], 5, task)  # type: ignore[arg-type]
        assert median_error(again[name[2]], tests["uniform_box"]) == err[name[2]]


@pytest.mark.parametrize(("shift", "labels"), [("ip-pole3", MODELS), ("mc-power", CROSS_MODELS)])
def test_mujoco_and_cross_domain_units_are_deterministic(shift: str, labels: tuple[str]) -> None:
    pytest.importorskip("mujoco")
    exp = get_experiment("tl-physics-shift")
    config = resolve_config(exp.config_cls, overrides={**TINY, **GAAN_TINY, "shifts": shift})
    unit = Unit(key=f"shift={shift}/seed=0", seed=0, params={"shift": shift})

    def run() -> dict[str, object]:
        return exp.run_unit(config, unit, UnitContext(rng=np.random.default_rng(1), seed=1))

    a, b = run(), run()
    assert a["models"] == list(labels)
    errors = np.asarray(a["errors"])
    assert errors.shape == (len(labels), 2, len(TEST_SETS)) and np.all(np.isfinite(errors))
    np.testing.assert_array_equal(errors, np.asarray(b["errors"]))
    ca, n_only = a["control"], len(TARGET_ONLY)
    assert isinstance(ca, dict)
    assert ca["transfer"]["model"] in labels[n_only:]
    assert ca["target_only"]["model"] in labels[1:n_only]
    assert ca["transfer"]["returns"] == b["control"]["transfer"]["returns"]  # type: ignore[index]
    assert ca["objective"] == (
        "MountainCarContinuous-v0 reward + terminal height (10·sin 3x)"
        if shift == "mc-power"
        else "InvertedPendulum-v5 reward"
    )


def test_changed_simulators_carry_their_physics() -> None:
    pytest.importorskip("mujoco")
    heavy, plain = make_inverted_pendulum(3.0), make_inverted_pendulum()
    pole = heavy.unwrapped.model.body("pole").id  # type: ignore[attr-defined]
    ratio = heavy.unwrapped.model.body_mass[pole] / plain.unwrapped.model.body_mass[pole]  # type: ignore[attr-defined]
    assert ratio == pytest.approx(3.0)
    assert make_mountain_car(0.0025).unwrapped.power == 0.0025  # type: ignore[attr-defined]


def test_lqr_gain_of_exact_linear_rows_is_the_riccati_gain() -> None:
    from scipy.linalg import solve_discrete_are

    from frugalrl.data.types import Triplets

    a = np.array([[1.0, 0.1], [0.0, 1.0]])
    b = np.array([[0.0], [0.1]])
    rng = np.random.default_rng(0)
    obs, acts = rng.normal(size=(50, 2)), rng.normal(size=(50, 1))
    k = lqr_gain(Triplets(obs, acts, obs @ a.T + acts @ b.T), action_weight=0.1)
    p = solve_discrete_are(a, b, np.eye(2), 0.1 * np.eye(1))
    np.testing.assert_allclose(k, np.linalg.solve(0.1 + b.T @ p @ b, b.T @ p @ a), atol=1e-8)


def test_lqr_balances_the_heavy_pole_and_controller_rows_follow_it() -> None:
    pytest.importorskip("mujoco")
    from frugalrl.experiments.transfer_physics_shift import ip_box_rows

    env = make_inverted_pendulum(3.0)
    rng = np.random.default_rng(0)
    k = lqr_gain(ip_box_rows(env, 2000, rng))
    obs, _ = env.reset(seed=1)
    for _ in range(300):
        u = np.clip(-k @ obs, -3.0, 3.0).astype(np.float32)
        obs, _, terminated, _, _ = env.step(u)
        assert not terminated
    rows = controller_state_rows(env, lambda o: -k @ o, 150, rng, noise_std=0.5, max_steps=100)
    assert rows.obs.shape == (150, 4) and rows.acts.shape == (150, 1)
    assert np.all(np.abs(rows.obs[:, 1]) <= 0.2 + 1e-9)  # states of episodes still alive
    assert np.all(np.abs(rows.acts) <= 3.0)


def test_gaan_mapping_puts_source_rows_in_target_units() -> None:
    from frugalrl.experiments.transfer_physics_shift import mc_box_rows, uniform_box_rows

    config = resolve_config(PhysicsShiftConfig, overrides={**GAAN_TINY, "transition_epochs": 1})
    source = uniform_box_rows(make_pendulum(10.0, 1.0), 200, np.random.default_rng(0))
    target = mc_box_rows(make_mountain_car(0.0025), 60, np.random.default_rng(1))
    a = gaan_mapped_rows(config, source, target, seed=3)
    b = gaan_mapped_rows(config, source, target, seed=3)
    assert a.obs.shape == (200, 2) and a.acts.shape == (200, 1) and a.next_obs.shape == (200, 2)
    assert np.all(np.isfinite(a.obs))
    np.testing.assert_array_equal(a.obs, b.obs)


def test_verdict_reads_the_cross_domain_models_of_their_shift() -> None:
    ci = (0.01, 0.005, 0.015)
    bad = (0.2, 0.1, 0.3)
    box = {
        "mc-power": {**{k: [bad] for k in TARGET_ONLY}, **{k: [ci] for k in CROSS_TRANSFER}},
        "g14": {**{k: [bad] for k in TARGET_ONLY}, **{k: [bad] for k in TRANSFER}},
    }
    v = physics_shift_verdict(PhysicsShiftStats(target_sizes=(50,), box_error=box))
    assert v.halves == {"mc-power": True, "g14": False} and not v.aim_met
    assert v.best["mc-power"][50][0] in CROSS_TRANSFER


def test_ip_box_is_inside_the_termination_angle() -> None:
    assert IP_BOX.shape == (4, 2) and IP_BOX[1, 1] == 0.2
