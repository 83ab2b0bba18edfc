"""The IRL baselines beside BC and the IRL reward on the user's demonstrations (``frugalrl irl``
``[compare] baselines``, frugalrl.irl.compare.baseline_arms; issue 18 part 2)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
import pytest

from frugalrl.data.io import save_npz
from frugalrl.data.types import Trajectories, Transitions
from frugalrl.envs.lqg import LQGSystem, optimal_gain
from frugalrl.errors import ConfigError, ParameterError
from frugalrl.features import QuadraticFeatures
from frugalrl.irl.baselines import girl, lq_feature_expectations, lq_optimal_policy
from frugalrl.irl.compare import (
    ArmPolicy,
    ArmScore,
    baseline_arms,
    compare_arms,
    demonstration_windows,
    recommend,
    recommendation,
)
from frugalrl.irl.entry import add_arguments, load_config, main
from frugalrl.irl.features import QuadraticFormFeatures, as_quadratic_form_features
from frugalrl.irl.validation import LinearDynamics, lqg_optimal_affine_policy

A = np.array([[1.0, 0.2], [-0.1, 0.95]])  # examples/irl_own_system.py's system
B = np.array([[0.0], [0.15]])
Q = np.array([[1.0, 0.0], [0.0, 0.3]])
R = np.array([[0.2]])
GAMMA = 0.9
NAMES = ["MaxEnt-LQ", "projection (Abbeel & Ng)", "max-margin (Abbeel & Ng)", "GIRL"]


def _expert_gain() -> np.ndarray:
    system = LQGSystem(A=A, B=B, Q=Q, R=R)
    return np.asarray(optimal_gain(system, GAMMA))


def _episodes(n_episodes: int, horizon: int, seed: int = 0) -> list[Transitions]:
    """Noisy LQR-expert episodes of the 2-D system, truncated at ``horizon``."""
    K = _expert_gain()
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_episodes):
        x = rng.uniform(-1, 1, 2)
        obs, acts, nxt = [], [], []
        for _ in range(horizon):
            u = -K @ x + 0.05 * rng.standard_normal(1)
            x2 = A @ x + B @ u
            obs.append(x)
            acts.append(u)
            nxt.append(x2)
            x = x2
        trunc = np.zeros(horizon, dtype=bool)
        trunc[-1] = True
        out.append(
            Transitions(
                np.array(obs),
                np.array(acts),
                np.zeros(horizon),
                np.array(nxt),
                np.zeros(horizon, dtype=bool),
                trunc,
            )
        )
    return out


def _rows(n_episodes: int, horizon: int, seed: int = 0) -> Transitions:
    return Trajectories(tuple(_episodes(n_episodes, horizon, seed))).flatten()


def _squares() -> QuadraticFormFeatures:
    """φ = [s0², s1², a²] over [s; a; 1]: three weights for an affine 1-D policy (3 parameters),
    so that GIRL identifies the reward."""
    H = np.zeros((3, 4, 4))
    for i in range(3):
        H[i, i, i] = 1.0
    return QuadraticFormFeatures(H, 2, ("s0^2", "s1^2", "a^2"))


def _affine(s: np.ndarray) -> np.ndarray:
    return np.hstack([s, np.ones((s.shape[0], 1))])


def _arms(features: object, data: Transitions, **kw: object) -> list[ArmPolicy]:
    return baseline_arms(
        ["maxent", "projection", "max_margin", "girl"],
        states=data.obs,
        actions=data.acts,
        next_states=data.next_obs,
        ends=np.asarray(data.truncated) | np.asarray(data.terminated),
        reward_features=features,
        policy_features=_affine,
        signed=True,
        gamma=GAMMA,
        **kw,  # type: ignore[arg-type]
    )


def test_every_baseline_arm_runs_on_an_lqr_expert_and_gets_a_finite_score() -> None:
    """12 episodes of 50 steps (windows of 44 = the effective horizon of γ = 0.9) and the three
    squares as features: every baseline has a policy. MaxEnt-LQ and max-margin recover the
    expert's gain on the fitted dynamics; GIRL's G(PO)MDP Jacobian is noise-dominated with a
    near-deterministic expert (action noise 0.05) and projection stops when its reward stops
    being concave: both are only required to give a finite score."""
    train, test = _rows(12, 50, seed=0), _rows(8, 10, seed=1)
    arms = _arms(_squares(), train, start=-np.ones(3) / np.sqrt(3))
    assert [a.name for a in arms] == NAMES
    assert all(a.policy is not None for a in arms), [a.note for a in arms]
    coef = np.linalg.lstsq(_affine(train.obs), train.acts, rcond=None)[0]
    c = compare_arms(
        lambda s: _affine(s) @ coef,
        None,
        test.obs,
        test.acts,
        train_rows=len(train),
        test_episodes=8,
        baselines=arms,
    )
    assert [a.name for a in c.arms] == ["BC", "IRL reward", *NAMES]
    for a in c.arms[2:]:
        assert a.mean is not None and math.isfinite(a.mean) and a.difference is not None
        assert all(math.isfinite(x) for x in a.difference)
    K = _expert_gain()
    for arm in (arms[0], arms[2]):
        gain = -getattr(arm.policy, "K")  # noqa: B009 (the LQ policy a = -K s + k)
        assert np.linalg.norm(gain + K) / np.linalg.norm(K) < 0.1, arm.name
        score = c.arms[2 + arms.index(arm)].mean
        assert score is not None and score < 0.06  # the action noise is 0.05
    d = json.loads(json.dumps(c.to_dict(), allow_nan=False))
    assert d["arms"][2]["minus_bc"] is not None and d["recommended"] == c.recommended


def test_generic_quadratic_features_skip_girl_with_its_reason() -> None:
    train = _rows(24, 10)
    phi = as_quadratic_form_features(QuadraticFeatures(), 2, 1)
    start = -np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]) / np.sqrt(3)  # -(|s|² + a²)
    arms = _arms(phi, train, start=start)
    by = {a.name: a for a in arms}
    assert by["MaxEnt-LQ"].policy is not None
    assert by["GIRL"].policy is None
    assert "6 reward features > 3 policy parameters" in str(by["GIRL"].note)


def test_non_quadratic_features_skip_every_baseline_with_a_reason() -> None:
    from frugalrl.features.registry import make_features

    train = _rows(12, 10)
    rbf = make_features("rbf", centers=[[0.0, 0.0, 0.0], [0.5, 0.5, 0.5]], widths=0.5)
    arms = _arms(rbf, train)
    assert [a.name for a in arms] == NAMES
    for a in arms:
        assert a.policy is None
        assert a.note is not None and a.note.startswith("skipped: the reward features are not")
        assert "\n" not in a.note


def test_rows_that_are_not_trajectories_skip_the_trajectory_baselines() -> None:
    rng = np.random.default_rng(0)
    s = rng.uniform(-1, 1, (80, 2))
    a = -s @ _expert_gain().T + 0.05 * rng.standard_normal((80, 1))
    demos, why = demonstration_windows(s, a, s @ A.T + a @ B.T, None, max_length=44)
    assert demos is None and "no two consecutive steps" in why
    arms = baseline_arms(
        ["projection", "maxent"],
        states=s,
        actions=a,
        next_states=s @ A.T + a @ B.T,
        ends=None,
        reward_features=_squares(),
        policy_features=_affine,
        signed=True,
        gamma=GAMMA,
        start=-np.ones(3) / np.sqrt(3),
    )
    assert [x.name for x in arms] == ["MaxEnt-LQ", "projection (Abbeel & Ng)"]  # fixed order
    assert arms[0].policy is not None
    assert arms[1].policy is None and "no trajectories" in str(arms[1].note)


def test_windows_are_equal_length_runs_of_consecutive_steps() -> None:
    eps = [*_episodes(2, 10), *_episodes(1, 7, seed=3)]
    data = Trajectories(tuple(eps)).flatten()
    ends = np.asarray(data.truncated)
    demos, why = demonstration_windows(data.obs, data.acts, data.next_obs, ends, max_length=44)
    assert demos is not None and demos.horizon == 7 and demos.n_trajectories == 3
    assert "3 windows of 7 consecutive steps" in why
    np.testing.assert_allclose(demos.states[:, 1:], demos.next_states[:, :-1])
    demos, _ = demonstration_windows(data.obs, data.acts, data.next_obs, ends, max_length=3)
    assert demos is not None and demos.horizon == 3 and demos.n_trajectories == 3 + 3 + 2
    # the same episodes stored time-major (row t·n + i is step t of episode i), without ends
    eps = _episodes(4, 6)
    order = [e for t in range(6) for e in range(4)]
    steps = [t for t in range(6) for _ in range(4)]
    s = np.stack([eps[e].obs[t] for e, t in zip(order, steps, strict=True)])
    a = np.stack([eps[e].acts[t] for e, t in zip(order, steps, strict=True)])
    s2 = np.stack([eps[e].next_obs[t] for e, t in zip(order, steps, strict=True)])
    demos, why = demonstration_windows(s, a, s2, None, max_length=44)
    assert demos is not None and (demos.n_trajectories, demos.horizon) == (4, 6), why
    np.testing.assert_array_equal(demos.states[2], eps[2].obs)


def test_the_recommendation_picks_the_lowest_arm_whose_ci_is_below_bc() -> None:
    def arm(name: str, role: str, mean: float, diff: tuple[float, float, float] | None) -> ArmScore:
        return ArmScore(name, "", mean, (mean, mean), None, diff, role)  # type: ignore[arg-type]

    bc = arm("BC", "BC", 0.5, None)
    irl_ns = arm("IRL reward", "IRL", 0.45, (-0.05, -0.1, 0.02))
    irl_better = arm("IRL reward", "IRL", 0.4, (-0.1, -0.15, -0.05))
    base_better = arm("MaxEnt-LQ", "baseline", 0.3, (-0.2, -0.3, -0.1))
    base_ns = arm("GIRL", "baseline", 0.2, (-0.3, -0.8, 0.2))  # lowest mean, CI includes 0
    name, text = recommend([bc, irl_ns, base_better, base_ns])
    assert name == "MaxEnt-LQ"
    assert text.startswith("use the MaxEnt-LQ reward (a baseline): its policy's held-out")
    assert "transfer to changed dynamics, is not measured here" in text
    name, text = recommend([bc, irl_better, base_better])
    assert name == "MaxEnt-LQ" and "(IRL reward also are)" in text
    name, text = recommend([bc, irl_better, arm("GIRL", "baseline", 0.45, (-0.05, -0.1, -0.01))])
    assert name == "IRL reward" and text.startswith("use the IRL reward")
    name, text = recommend([bc, irl_ns, base_ns])
    assert name == "BC" and text.startswith("use BC: the IRL reward's policy is not better")
    assert "no baseline (GIRL) is better than BC" in text
    # BC and the IRL reward only: the sentence of recommendation()
    for d in ((-0.2, -0.3, -0.1), (0.2, 0.1, 0.3), (0.0, -0.1, 0.1)):
        assert recommend([bc, arm("IRL reward", "IRL", 0.4, d)])[1] == recommendation(d)
    no_irl = ArmScore("IRL reward", "", None, None, "x", role="IRL")
    assert recommend([bc, no_irl])[1] == recommendation(None)


def test_lq_closed_forms_take_the_fitted_constant_term() -> None:
    c = np.array([0.1, -0.2])
    H = np.zeros((4, 4))
    H[:2, :2] = -Q
    H[2, 2] = -R[0, 0]
    pol = lq_optimal_policy(A, B, H, GAMMA, c=c)
    K, k = lqg_optimal_affine_policy(LinearDynamics(A, B, c), H, GAMMA)
    np.testing.assert_allclose(pol.K, K, atol=1e-8)  # both a = -K s + k
    np.testing.assert_allclose(pol.k, k, atol=1e-8)
    base = lq_optimal_policy(A, B, H, GAMMA)
    assert np.allclose(base.k, 0.0) and np.allclose(base.K, pol.K)
    forms = _squares().matrices
    x0 = np.array([[0.5, -0.5]])
    kw = {"action_std": 0.0, "init_states": x0, "horizon": 2, "gamma": 1.0}
    mu = lq_feature_expectations(A, B, forms, pol.K, pol.k, c=c, **kw)  # type: ignore[arg-type]
    a0 = -pol.K @ x0[0] + pol.k
    x1 = A @ x0[0] + B @ a0 + c
    a1 = -pol.K @ x1 + pol.k
    expected = np.array(
        [x0[0, 0] ** 2 + x1[0] ** 2, x0[0, 1] ** 2 + x1[1] ** 2, a0[0] ** 2 + a1[0] ** 2]
    )
    np.testing.assert_allclose(mu, expected, rtol=1e-10)


def test_girl_on_the_sphere_is_the_null_vector_of_the_gradient() -> None:
    w_true = np.array([-0.6, 0.0, -0.8])
    rng = np.random.default_rng(0)
    D = rng.standard_normal((2, 3))
    D -= np.outer(D @ w_true, w_true)  # D w_true = 0
    res = girl(D, weights="sphere")
    assert res.method == "girl_sphere" and res.gradient_norm < 1e-10
    np.testing.assert_allclose(res.weights, w_true, atol=1e-10)
    assert girl(D).method == "girl"  # the simplex default is unchanged
    with pytest.raises(ParameterError, match="weights"):
        girl(D, weights="ball")  # type: ignore[arg-type]


def test_bad_baseline_arguments_are_parameter_errors() -> None:
    train = _rows(4, 10)
    data = {
        "states": train.obs,
        "actions": train.acts,
        "next_states": train.next_obs,
        "ends": None,
        "reward_features": _squares(),
        "policy_features": _affine,
        "signed": True,
    }
    with pytest.raises(ParameterError, match="unknown baseline 'foo'"):
        baseline_arms(["foo"], gamma=GAMMA, **data)
    with pytest.raises(ParameterError, match=r"\[0, 1\)"):
        baseline_arms(["maxent"], gamma=1.0, **data)


CONFIG = """
[data]
path = "demos.npz"

[reward_features]
name = "quadratic"

[solver]
max_iter = 40
{extra}
"""


def _setup(tmp_path: Path, extra: str = "") -> Path:
    save_npz(tmp_path / "demos.npz", Trajectories(tuple(_episodes(16, 10))))
    cfg = tmp_path / "irl.toml"
    cfg.write_text(CONFIG.format(extra=extra), encoding="utf-8")
    return cfg


def _run(cfg: Path, out: Path) -> int:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    return main(parser.parse_args(["--config", str(cfg), "--out", str(out), "--no-progress"]))


def test_bad_compare_baseline_values_are_one_line_config_errors(tmp_path: Path) -> None:
    for extra, match in (
        ('[compare]\nbaselines = ["maxent", "foo"]', "unknown baseline 'foo'"),
        ('[compare]\nbaselines = "all"', 'must be "auto", "none" or a list'),
        ("[compare]\nbaselines = 3", "baselines"),
        ("[compare]\nbaseline_gamma = 1.0", "baseline_gamma: must be < 1"),
        ("[compare]\nbaseline_gamma = -0.5", "baseline_gamma: must be >= 0"),
    ):
        cfg = _setup(tmp_path, extra)
        with pytest.raises(ConfigError, match=match) as info:
            load_config(cfg)
        assert "\n" not in str(info.value)


def test_frugalrl_irl_writes_every_arm_into_results_and_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = _setup(tmp_path, "[compare]\nbaseline_gamma = 0.8")
    assert _run(cfg, tmp_path / "o") == 0
    printed = capsys.readouterr().out
    assert "compared with BC on held-out demonstrations: use " in printed
    res = json.loads((tmp_path / "o" / "results.json").read_text())
    c = res["comparison"]
    assert [a["name"] for a in c["arms"]] == ["BC", "IRL reward", *NAMES]
    assert [a["role"] for a in c["arms"]] == ["BC", "IRL", *["baseline"] * 4]
    for a in c["arms"]:
        if a["mean_action_error"] is None:
            assert a["note"].startswith("skipped: ") or a["role"] == "IRL"
        else:
            assert math.isfinite(a["mean_action_error"])
            assert a["role"] == "BC" or len(a["minus_bc"]) == 3
    assert c["arms"][2]["mean_action_error"] is not None  # MaxEnt-LQ runs on the episodes
    assert "γ = 0.8 (assumed)" in c["arms"][2]["description"]
    assert c["irl_minus_bc"] == c["arms"][1]["minus_bc"]
    assert c["recommended"] in [a["name"] for a in c["arms"]]
    assert res["config"]["compare"] == {
        "enabled": True,
        "held_out": 0.25,
        "baselines": "auto",
        "baseline_gamma": 0.8,
    }
    summary = (tmp_path / "o" / "summary.md").read_text()
    assert "minus BC, paired [95 % CI]" in summary and "**Recommendation: use" in summary
    for name in NAMES:
        assert f"| {name} |" in summary and f"- {name}: " in summary


def test_the_baselines_can_be_chosen_or_turned_off(tmp_path: Path) -> None:
    from frugalrl.irl.entry import run_config

    one = run_config(load_config(_setup(tmp_path, '[compare]\nbaselines = ["girl"]')))
    assert one.comparison is not None
    assert [a.name for a in one.comparison.arms] == ["BC", "IRL reward", "GIRL"]
    off = run_config(load_config(_setup(tmp_path, '[compare]\nbaselines = "none"')))
    assert off.comparison is not None
    assert [a.name for a in off.comparison.arms] == ["BC", "IRL reward"]
    assert off.comparison.recommendation == recommendation(off.comparison.difference)
