"""Linear-quadratic MaxEnt IRL and LQ apprenticeship learning on the scalar LQG."""

from __future__ import annotations

import numpy as np
import pytest

from frugalrl.errors import EmptyDataError
from frugalrl.irl import scalar_lqg_irl_problem
from frugalrl.irl.baselines import (
    Demonstrations,
    LQPolicy,
    apprenticeship_learning,
    demonstrations_from_problem,
    lq_feature_expectations,
    lq_optimal_policy,
    maxent_irl_lq,
)


def _forms() -> np.ndarray:
    p = scalar_lqg_irl_problem(
        0.3, rng=np.random.default_rng(0), psi_linear=True, psi_constant=True, policy_offset=True
    )
    return np.asarray(p.reward_features.matrices)


def _maxent_demos(w: np.ndarray, n: int, h: int, seed: int) -> Demonstrations:
    H = np.tensordot(w, _forms(), axes=1)
    pol = lq_optimal_policy(1.0, 1.0, H, 0.9)
    std = float(np.sqrt(1.0 / (-2.0 * pol.M_aa[0, 0])))
    rng = np.random.default_rng(seed)
    s = rng.uniform(-1, 1, size=(n, 1))
    S, A, S2 = [], [], []
    for _ in range(h):
        a = pol.mean(s) + std * rng.standard_normal((n, 1))
        S.append(s)
        A.append(a)
        s = s + a
        S2.append(s)
    return Demonstrations(*(np.stack(x, axis=1) for x in (S, A, S2)))


def test_maxent_lq_recovers_direction_and_temperature() -> None:
    w_true = 40.0 * np.array([0.7, 0.3])
    demos = _maxent_demos(w_true, 400, 5, seed=0)
    res = maxent_irl_lq(demos, 1.0, 1.0, _forms(), 0.9)
    np.testing.assert_allclose(res.weights / res.weights.sum(), [0.7, 0.3], atol=0.05)
    np.testing.assert_allclose(res.weights.sum(), w_true.sum(), rtol=0.15)


def test_maxent_lq_bad_input() -> None:
    one = Demonstrations(np.zeros((1, 1, 1)), np.zeros((1, 1, 1)), np.zeros((1, 1, 1)))
    with pytest.raises(EmptyDataError):
        maxent_irl_lq(one, 1.0, 1.0, _forms(), 0.9)


def test_lq_apprenticeship_finds_the_expert_gain() -> None:
    p = scalar_lqg_irl_problem(
        0.0, rng=np.random.default_rng(2), psi_linear=True, psi_constant=True, policy_offset=True
    )
    H = np.asarray(p.reward_features.matrices)
    d = demonstrations_from_problem(p)
    s, a = d.flat()
    R = p.reward_features(s, a).reshape(d.n_trajectories, d.horizon, -1)
    mu_e = np.einsum("ntk,t->k", R, 0.9 ** np.arange(d.horizon)) / d.n_trajectories
    x0 = d.states[:, 0, :]

    def fe(pi: LQPolicy) -> np.ndarray:
        return lq_feature_expectations(
            1.0, 1.0, H, pi.K, pi.k, action_std=0.05, init_states=x0, horizon=5, gamma=0.9
        )

    def oracle(w: np.ndarray) -> LQPolicy:
        return lq_optimal_policy(1.0, 1.0, np.tensordot(w, H, axes=1), 0.9)

    zero = LQPolicy(np.zeros((1, 1)), np.zeros(1), -np.eye(1))
    for method in ("projection", "max_margin"):
        res = apprenticeship_learning(mu_e, oracle, fe, zero, method=method, max_iter=20)  # type: ignore[arg-type]
        gain = float(res.policies[res.best].K[0, 0])
        assert abs(gain - 0.588) < 0.05, (method, gain)
