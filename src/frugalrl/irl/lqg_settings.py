"""Builders of the thesis's LQG IRL settings (§3.4.3.1 scalar LQG, Fig 3.1; §3.4.3.2 pitch control).

:func:`scalar_lqg_irl_problem` builds exactly the Fig 3.1 setting: ``A = B = Q = R = 1``, expert
``π^E(s) = -K s`` optimal at ``γ^E = 0.9`` (``K ≈ 0.588``, 3.58), ``ψ = [s², a², sa]``,
``φ = [-s² - a², Q_x̄^{π^E}(s, a)]``, ``D_LSTD`` from 40 initial states ``U[-1, 1]`` following the
expert for ``H = 5`` steps with action noise ``N(0, 0.05)`` (0.05 read as a standard deviation by
default), ``D_IRL`` = 200 states ``U[-1, 1]``,
``N = 200``, ``c = 0.01``, ``M = ∞``. :func:`lqg_irl_problem` does the same for any
:class:`~frugalrl.envs.LQGSystem` (e.g. the pitch-control system, 3.61-3.64).

``Q_x̄^{π^E}`` is the exact Q-function (:func:`frugalrl.envs.affine_policy_q`) of the expert of
the shifted problem: the policy ``u = ū - K_x̄ (s - x̄)`` optimal at ``γ^E`` for the reward
``-(s - x̄)ᵀQ(s - x̄) - (u - ū)ᵀR(u - ū)``, evaluated for that reward at ``q_feature_gamma``
(``γ^E`` by default: the expert's own Q-function in the shifted problem). For the scalar system
``ū = 0`` and ``K_x̄ = K``; the shift only adds linear and constant terms to the Q-function.

Presets (:data:`IRL_PRESETS`): the default ``"recover-expert"`` is the formulation that recovers
the expert — ψ with linear and constant terms (so it represents ``Q_x̄^{π^E}`` exactly) and an
affine learner ``π_η(s) = η [s; 1]`` — and ``"thesis-literal"`` is (3.55) as printed
(ψ = [s², a², sa], ``π_η(s) = η s``), which the reproduction experiments request explicitly. Both
use the printed sum, single slack and W₂. Explicit keyword arguments override the preset. Every
problem carries the system's dynamics, so every result is validated by the Riccati solution of
its learned reward (:mod:`frugalrl.irl.validation`).

Interpretation options (documented with their measured effect in ``docs/irl.md``):
``noise_is_variance`` (is the 0.05 of ``N(0, 0.05)`` a variance or a standard deviation),
``psi_linear`` / ``psi_constant`` (can ``ψ`` represent the linear and constant terms of
``Q_x̄^{π^E}``), ``policy_offset`` (``π_η(s) = η s`` as in the text, or ``η [s; 1]``), and the
aggregation/slack/distance fields of :class:`~frugalrl.irl.IRLProblem`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from frugalrl._validation import check_discount, check_positive
from frugalrl.data.types import Triplets
from frugalrl.envs.lqg import (
    BatchedLQG,
    LQGSystem,
    QuadraticForm,
    affine_policy_q,
    optimal_policy,
)
from frugalrl.errors import ParameterError
from frugalrl.irl.features import QuadraticFormFeatures, QuadraticQFeatures
from frugalrl.irl.policies import LinearPolicy, LinearPolicyClass
from frugalrl.irl.problem import Aggregate, Distance, InfeasibleAs, IRLProblem, SlackScaling
from frugalrl.irl.validation import LinearDynamics

__all__ = [
    "DEFAULT_PRESET",
    "IRL_PRESETS",
    "IRLPreset",
    "QFeaturePolicy",
    "expert_and_features",
    "lqg_irl_problem",
    "scalar_lqg_irl_problem",
]

QFeaturePolicy = Literal["shifted_expert", "expert"]
"""Policy whose Q-function under the shifted reward is the feature ``Q_x̄^{π^E}``."""

IRLPreset = Literal["recover-expert", "thesis-literal"]
"""Named formulations of the LQG IRL settings (:data:`IRL_PRESETS`)."""

IRL_PRESETS: dict[str, dict[str, bool]] = {
    "recover-expert": {"psi_linear": True, "psi_constant": True, "policy_offset": True},
    "thesis-literal": {"psi_linear": False, "psi_constant": False, "policy_offset": False},
}
"""``psi_linear``, ``psi_constant`` and ``policy_offset`` of each preset: ``"recover-expert"``
(default: ψ represents ``Q_x̄^{π^E}``, affine learner; recovers the expert in 20/20 data seeds at
x̄ = 0.4, docs/irl.md) and ``"thesis-literal"`` ((3.55) as printed; returns F* ≈ 0 with a wrong
reward at x̄ = 0.4 in about half the seeds — such results are flagged)."""

DEFAULT_PRESET: IRLPreset = "recover-expert"
"""Preset of :func:`lqg_irl_problem` and :func:`scalar_lqg_irl_problem` when none is named."""


def _count(name: str, v: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int | np.integer) or v < 1:
        raise ParameterError(f"{name} must be an integer >= 1, got {v!r}")
    return int(v)


def expert_and_features(
    system: LQGSystem,
    goal: Any,
    *,
    gamma_expert: float = 0.9,
    q_feature_gamma: float | None = None,
    q_feature_policy: QFeaturePolicy = "shifted_expert",
    policy_offset: bool = False,
) -> tuple[LinearPolicy, QuadraticFormFeatures, dict[str, Any]]:
    """The expert ``π^E`` of ``system`` and the reward features ``φ = [r₀, Q_x̄^{π^E}]``.

    ``π^E`` is the optimal affine policy of ``system`` at ``γ^E`` (``u = -Kx`` for a goal at the
    origin), as a :class:`LinearPolicy` in the learner's class when it fits (an offset class is
    used for the expert if it has an offset). ``r₀`` is the reward of ``system`` (3.62:
    ``-sᵀQs - aᵀRa`` at the origin) and ``Q_x̄^{π^E}`` the Q-function of the shifted problem's
    expert (3.63): with ``q_feature_policy="shifted_expert"`` (default) the policy optimal for the
    shifted reward, as the text says ("the expert is optimal with respect to r_x̄"); with
    ``"expert"`` the original expert ``π^E`` evaluated under the shifted reward. Returns
    ``(expert, φ, info)``.
    """
    if q_feature_policy not in ("shifted_expert", "expert"):
        raise ParameterError(
            f"q_feature_policy must be 'shifted_expert' or 'expert', got {q_feature_policy!r}"
        )
    g_e = check_discount(gamma_expert, name="gamma_expert")
    g_q = (
        g_e if q_feature_gamma is None else check_discount(q_feature_gamma, name="q_feature_gamma")
    )
    n, m = system.state_dim, system.action_dim
    K, k = optimal_policy(system, g_e)
    has_offset = bool(np.any(np.abs(k) > 1e-12))
    if policy_offset or has_offset:
        cls = LinearPolicyClass.identity(n, m, offset=True)
        expert = LinearPolicy(cls, np.hstack([-K, k.reshape(m, 1)]).reshape(-1))
    else:
        expert = LinearPolicy(LinearPolicyClass.identity(n, m), (-K).reshape(-1))
    shifted = system.with_goal(np.atleast_1d(np.asarray(goal, dtype=np.float64)))
    if q_feature_policy == "shifted_expert":
        Ks, ks = optimal_policy(shifted, g_e)
    else:
        Ks, ks = K, k
    q_goal = affine_policy_q(shifted, Ks, g_q, ks)
    r0 = QuadraticForm(-system.reward_matrix())
    phi = QuadraticFormFeatures.from_forms([r0, q_goal], n, names=("r0", "Q_goal"))
    info = {
        "goal": shifted.goal.tolist(),
        "goal_action": shifted.u_bar.tolist(),
        "gamma_expert": g_e,
        "q_feature_gamma": g_q,
        "q_feature_policy": q_feature_policy,
        "expert_gain": K.tolist(),
        "expert_offset": k.tolist(),
        "shifted_gain": Ks.tolist(),
        "shifted_offset": ks.tolist(),
    }
    return expert, phi, info


@dataclass(frozen=True)
class _Formulation:
    """The ψ and learner options of :func:`lqg_irl_problem` after the preset is applied."""

    psi_linear: bool
    """Whether ψ has linear terms."""
    psi_constant: bool
    """Whether ψ has a constant term."""
    policy_offset: bool
    """Whether the learner is ``π_η(s) = η [s; 1]`` (else ``η s``)."""


@dataclass(frozen=True)
class _Sampling:
    """The checked data-collection settings of :func:`lqg_irl_problem`."""

    n_starts: int
    """Initial states of ``D_LSTD``."""
    horizon: int
    """Steps followed from each initial state."""
    n_irl: int
    """States of ``D_IRL``."""
    noise: float
    """``expert_noise`` as given (a standard deviation or a variance)."""
    std: float
    """Standard deviation of the expert's action noise."""


def _formulation(
    preset: IRLPreset,
    psi_linear: bool | None,
    psi_constant: bool | None,
    policy_offset: bool | None,
) -> _Formulation:
    """The preset's ψ and learner options, overridden by the explicit ones."""
    if preset not in IRL_PRESETS:
        raise ParameterError(f"preset must be one of {list(IRL_PRESETS)}, got {preset!r}")
    chosen = IRL_PRESETS[preset]
    return _Formulation(
        chosen["psi_linear"] if psi_linear is None else bool(psi_linear),
        chosen["psi_constant"] if psi_constant is None else bool(psi_constant),
        chosen["policy_offset"] if policy_offset is None else bool(policy_offset),
    )


def _sampling(
    n_lstd_starts: int,
    horizon: int,
    n_irl: int,
    expert_noise: float,
    noise_is_variance: bool,
    init_low: float,
    init_high: float,
) -> _Sampling:
    """Check the data-collection settings and derive the action-noise standard deviation."""
    n_starts = _count("n_lstd_starts", n_lstd_starts)
    h = _count("horizon", horizon)
    n_i = _count("n_irl", n_irl)
    noise = float(expert_noise)
    if noise != 0.0:
        check_positive("expert_noise", noise)
    std = math.sqrt(noise) if noise_is_variance else noise
    if not init_high > init_low:
        raise ParameterError(f"init_high must be > init_low, got [{init_low}, {init_high}]")
    return _Sampling(n_starts, h, n_i, noise, std)


def _expert_rollouts(
    system: LQGSystem,
    expert: LinearPolicy,
    sampling: _Sampling,
    init_low: float,
    init_high: float,
    rng: np.random.Generator,
) -> Triplets:
    """``D_LSTD``: the noisy expert followed for ``horizon`` steps from uniform initial states."""
    n_starts, m = sampling.n_starts, system.action_dim
    sim = BatchedLQG(system, init_low=init_low, init_high=init_high)
    s = sim.reset(n_starts, rng)
    obs, acts, nxt = [], [], []
    for _ in range(sampling.horizon):
        a = expert(s) + sampling.std * rng.standard_normal((n_starts, m))
        s_next, _r = sim.step(s, a, rng)
        obs.append(s)
        acts.append(a)
        nxt.append(s_next)
        s = s_next
    return Triplets(np.vstack(obs), np.vstack(acts), np.vstack(nxt))


def _setting_info(
    system: LQGSystem,
    setting_name: str,
    preset: IRLPreset,
    sampling: _Sampling,
    noise_is_variance: bool,
    init_low: float,
    init_high: float,
    form: _Formulation,
) -> dict[str, Any]:
    """The entries of ``problem.info`` describing the system, the data and the formulation."""
    return {
        "setting": str(setting_name),
        "preset": preset,
        "A": system.A.tolist(),
        "B": system.B.tolist(),
        "Q": system.Q.tolist(),
        "R": system.R.tolist(),
        "V": system.V.tolist(),
        "n_lstd_starts": sampling.n_starts,
        "horizon": sampling.horizon,
        "expert_noise": sampling.noise,
        "noise_is_variance": bool(noise_is_variance),
        "action_noise_std": sampling.std,
        "n_irl": sampling.n_irl,
        "init_range": [float(init_low), float(init_high)],
        "psi_linear": bool(form.psi_linear),
        "psi_constant": bool(form.psi_constant),
        "policy_offset": bool(form.policy_offset),
    }


def lqg_irl_problem(
    system: LQGSystem,
    goal: Any,
    *,
    rng: np.random.Generator,
    gamma_expert: float = 0.9,
    q_feature_gamma: float | None = None,
    q_feature_policy: QFeaturePolicy = "shifted_expert",
    n_lstd_starts: int = 40,
    horizon: int = 5,
    expert_noise: float = 0.05,
    noise_is_variance: bool = False,
    n_irl: int = 200,
    init_low: float = -1.0,
    init_high: float = 1.0,
    preset: IRLPreset = DEFAULT_PRESET,
    psi_linear: bool | None = None,
    psi_constant: bool | None = None,
    policy_offset: bool | None = None,
    c1: float = 0.01,
    c2: float | None = None,
    M: float = math.inf,
    N: int | None = None,
    gamma_max: float = 0.99,
    aggregate: Aggregate = "sum",
    slack: SlackScaling = "once",
    distance: Distance = "w2",
    infeasible_as: InfeasibleAs = "exclude",
    lstd_ridge: float = 0.0,
    setting_name: str = "lqg",
) -> IRLProblem:
    """The §3.4.3 IRL setting for an LQG ``system`` and a shifted goal ``x̄`` (Fig 3.1, 3.62-3.64).

    Args:
        system: the LQG (its goal, usually the origin, is the expert's; its noise ``V`` is the
            process noise of ``D_LSTD``).
        goal: the shifted goal ``x̄`` of the feature ``Q_x̄^{π^E}``; must be an equilibrium of
            ``system`` (for pitch control pass the cost-equivalent goal, see
            :mod:`frugalrl.envs.pitch`).
        rng: source of all randomness (initial states, action noise, process noise, D_IRL).
        gamma_expert: ``γ^E`` the expert (and the shifted expert) are optimal for.
        q_feature_gamma: discount of ``Q_x̄^{π^E}``; ``gamma_expert`` when omitted.
        q_feature_policy: policy of ``Q_x̄^{π^E}`` (see :func:`expert_and_features`).
        n_lstd_starts: initial states of ``D_LSTD``, uniform in ``[init_low, init_high]^n``.
        horizon: steps ``H`` followed from each initial state (``n_lstd_starts·H`` transitions).
        expert_noise: the 0.05 of the action noise ``N(0, 0.05)`` added to the expert's actions.
        noise_is_variance: read ``expert_noise`` as a variance (std ≈ 0.224) instead of a
            standard deviation. The default (False: std 0.05, as ``np.random.normal(0, 0.05)``
            would draw) is the reading under which Fig 3.1's claimed drift of the argmin towards
            ``(γ^E, r^E)`` appears (measured in ``docs/irl.md``).
        n_irl: states of ``D_IRL``, uniform in ``[init_low, init_high]^n``.
        preset: ``"recover-expert"`` (default) or ``"thesis-literal"`` (:data:`IRL_PRESETS`):
            the defaults of the next three arguments.
        psi_linear: add linear terms to ``ψ`` (needed to represent ``Q_x̄^{π^E}`` for ``x̄ ≠ 0``);
            from the preset when None.
        psi_constant: add a constant to ``ψ`` (needed for ``x̄ ≠ 0`` or process noise); from the
            preset when None.
        policy_offset: learner ``π_η(s) = η [s; 1]`` instead of ``η s``; from the preset when
            None.
        c1, c2, M, N, gamma_max, aggregate, slack, distance, infeasible_as, lstd_ridge: the
            :class:`~frugalrl.irl.IRLProblem` fields.
        setting_name: label stored as ``problem.info["setting"]``.
    """
    form = _formulation(preset, psi_linear, psi_constant, policy_offset)
    sampling = _sampling(
        n_lstd_starts, horizon, n_irl, expert_noise, noise_is_variance, init_low, init_high
    )
    expert, phi, info = expert_and_features(
        system,
        goal,
        gamma_expert=gamma_expert,
        q_feature_gamma=q_feature_gamma,
        q_feature_policy=q_feature_policy,
        policy_offset=form.policy_offset,
    )
    n, m = system.state_dim, system.action_dim
    lstd = _expert_rollouts(system, expert, sampling, init_low, init_high, rng)
    irl_states = rng.uniform(init_low, init_high, size=(sampling.n_irl, n))
    info.update(
        _setting_info(
            system, setting_name, preset, sampling, noise_is_variance, init_low, init_high, form
        )
    )
    return IRLProblem(
        expert=expert,
        lstd=lstd,
        irl_states=irl_states,
        reward_features=phi,
        q_features=QuadraticQFeatures(linear=form.psi_linear, constant=form.psi_constant),
        policy=LinearPolicyClass.identity(n, m, offset=form.policy_offset),
        N=N,
        M=M,
        c1=c1,
        c2=c2,
        theta_set="simplex",
        gamma_max=gamma_max,
        aggregate=aggregate,
        slack=slack,
        distance=distance,
        infeasible_as=infeasible_as,
        lstd_ridge=lstd_ridge,
        info=info,
        dynamics=LinearDynamics(system.A, system.B, np.zeros(n)),
    )


def scalar_lqg_irl_problem(
    goal: float,
    *,
    rng: np.random.Generator,
    process_noise: float = 0.0,
    **kwargs: Any,
) -> IRLProblem:
    """The Fig 3.1 setting (§3.4.3.1): scalar ``A = B = Q = R = 1`` with shifted goal ``x̄``.

    ``process_noise`` is the variance of ``v`` in ``s' = s + a + v`` (0: the thesis states none,
    and ``ψ = [s², a², sa]`` has no constant to absorb it). Every other keyword is passed to
    :func:`lqg_irl_problem` (defaults: ``preset="recover-expert"``, ``n_lstd_starts=40,
    horizon=5, expert_noise=0.05, noise_is_variance=False, n_irl=200, c1=0.01, M=inf,
    gamma_expert=0.9``; the Fig 3.1 text as printed is ``preset="thesis-literal"``).
    """
    pn = float(process_noise)
    if pn < 0 or not math.isfinite(pn):
        raise ParameterError(f"process_noise must be a variance >= 0, got {process_noise!r}")
    one = np.ones((1, 1))
    system = LQGSystem(one, one, one, one, V=np.full((1, 1), pn))
    kwargs.setdefault("setting_name", "scalar_lqg")
    return lqg_irl_problem(system, goal, rng=rng, **kwargs)
