"""Sample-aware IRL beside behavioural cloning and the IRL baselines on the user's own
demonstrations (``frugalrl irl`` ``[compare]``; issue 18 part 2).

A user with demonstrations asks one question: use the learned reward, or just clone the
demonstrated actions? :func:`compare_arms` answers it on data no arm saw:

1. :func:`split_demonstrations` holds out ``held_out`` of the demonstrations — whole episodes
   where the data mark at least three (rows that are terminated or truncated), else the trailing
   block of the one trajectory — never random rows of a trajectory, whose neighbours would
   flatter every arm;
2. every arm is fitted on the rest: **BC**, least squares of the demonstrated actions on the
   learner's policy features (the same class the IRL learner uses); the **IRL reward**,
   ``(θ*, γ*)`` solved again on the training part with the same configuration, whose policy is
   the optimal affine policy of ``(r_θ*, γ*)`` on linear dynamics fitted to the training part
   (the closed-form validation's, :mod:`frugalrl.irl.validation`; it needs reward features that
   are quadratic forms in ``[s; a; 1]``) or, for any other features, the policy the forward
   learner trains on ``(r_θ*, γ*)`` in those dynamics (:mod:`frugalrl.irl.forward_validation`,
   ``frugalrl irl [validation] forward``); and the **baselines** of :func:`baseline_arms`
   (:data:`BASELINE_NAMES`: MaxEnt-LQ, projection and max-margin apprenticeship learning, GIRL),
   each fitted on the same training rows and features, with its assumptions stated in its
   description;
3. each arm's policy is scored on the held-out states by the per-row action error
   ``‖π(s) − a‖₂``, and every arm is compared with BC **paired** (same rows): the mean of
   ``e_arm − e_BC`` with a 95 % percentile-bootstrap CI (:func:`frugalrl.evaluation.bootstrap_ci`).

:func:`recommend`: the arm with the lowest mean held-out error among those whose paired CI
against BC lies entirely below zero; when there is none, "use BC", which needs no forward
learning at all. The held-out action error measures imitation on the demonstrations' own system;
what a reward can add — transfer to changed dynamics — is not measured by this comparison, and
the printed recommendation says so.

The baselines do not have the true model a benchmark gives them (``irl-baselines``): what they
assume instead is said by each arm. **Dynamics**: linear, ``s' = A s + B a + c``, fitted by least
squares to the training part (:func:`~frugalrl.irl.validation.fit_linear_dynamics`) — MaxEnt-LQ,
projection and max-margin are model-based (their likelihood or oracle is a Riccati solve on it),
and every baseline's held-out policy is the optimal affine policy of its learned reward on it
(:func:`~frugalrl.irl.baselines.lq_optimal_policy`). **Discount**: the baselines do not learn
γ; they assume ``gamma`` (``[compare] baseline_gamma``), while sample-aware IRL learns γ*.
**Features**: the reward features must be quadratic forms in ``[s; a; 1]``
(:func:`~frugalrl.irl.features.as_quadratic_form_features`), otherwise no baseline has a
policy. Weights on the unit ball (generic monomials, signed) are fitted signed: MaxEnt-LQ with
free weights (``maxent_irl_lq(..., signed=True)``), GIRL on the unit sphere
(``girl(..., weights="sphere")``, the sign that makes the reward concave in the action);
weights on the simplex keep the published parameterizations. **Trajectories**: projection,
max-margin and GIRL need trajectories of equal length; :func:`demonstration_windows` cuts them
from the training rows (windows of consecutive steps, see there). An arm whose assumptions do
not hold is reported with no score and a one-line reason.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np

from frugalrl._validation import FloatArray
from frugalrl.errors import FrugalError, ParameterError

__all__ = [
    "BASELINE_NAMES",
    "MIN_HELD_OUT_ROWS",
    "ArmPolicy",
    "ArmScore",
    "Comparison",
    "action_errors",
    "baseline_arms",
    "compare_arms",
    "demonstration_windows",
    "recommend",
    "recommendation",
    "split_demonstrations",
]

MIN_HELD_OUT_ROWS = 8
"""Fewest held-out demonstration rows for which the comparison is run (fewer: skipped, and the
reason recorded)."""

BASELINE_NAMES = ("maxent", "projection", "max_margin", "girl")
"""The baselines :func:`baseline_arms` fits (``[compare] baselines``)."""

_ARM_NAMES = {
    "maxent": "MaxEnt-LQ",
    "projection": "projection (Abbeel & Ng)",
    "max_margin": "max-margin (Abbeel & Ng)",
    "girl": "GIRL",
}

_CAVEAT = (
    " (held-out action error on the demonstrations' own system; what a reward adds, "
    "transfer to changed dynamics, is not measured here)"
)


def _episode_lengths(n: int, ends_flags: Any) -> list[int]:
    if ends_flags is None:
        return [n]
    ends = np.flatnonzero(np.asarray(ends_flags, dtype=bool))
    if ends.size == 0 or ends[-1] != n - 1:
        ends = np.append(ends, n - 1)
    return [int(x) for x in np.diff(np.concatenate([[-1], ends]))]


def split_demonstrations(
    n: int, ends: Any, held_out: float, *, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, int]:
    """Row indices ``(train, test)`` and the number of held-out episodes: ``held_out`` of the
    episodes (at least one, at most all but one) when ``ends`` (the rows that end an episode,
    terminated or truncated; None: one trajectory) mark three or more, else the trailing
    ``held_out`` block of the one trajectory (0 episodes)."""
    if not 0.0 < float(held_out) < 1.0:
        raise ParameterError(f"held_out must lie in (0, 1), got {held_out!r}")
    lengths = _episode_lengths(n, ends)
    if len(lengths) >= 3:
        k = min(len(lengths) - 1, max(1, round(held_out * len(lengths))))
        test_eps = set(rng.choice(len(lengths), size=k, replace=False).tolist())
        episode = np.repeat(np.arange(len(lengths)), lengths)
        mask = np.isin(episode, sorted(test_eps))
        return np.flatnonzero(~mask), np.flatnonzero(mask), k
    cut = n - max(1, round(held_out * n))
    return np.arange(cut), np.arange(cut, n), 0


def action_errors(
    policy: Callable[[FloatArray], Any], states: FloatArray, actions: FloatArray
) -> FloatArray:
    """Per-row ``‖π(s) − a‖₂`` of a policy (states → actions) on demonstrations."""
    pred = np.asarray(policy(states), dtype=np.float64).reshape(actions.shape)
    out: FloatArray = np.linalg.norm(pred - actions, axis=1)
    return out


Role = Literal["BC", "IRL", "baseline"]
"""What an arm is: the reference (BC), the method (the IRL reward) or a baseline."""


@dataclass(frozen=True)
class ArmScore:
    """One arm's held-out action error."""

    name: str
    """``"BC"``, ``"IRL reward"`` or a baseline's name (e.g. ``"MaxEnt-LQ"``)."""
    description: str
    """How the arm's policy was obtained (and what it assumes)."""
    mean: float | None
    """Mean held-out action error ``‖π(s) − a‖₂`` (None: the arm has no policy)."""
    ci: tuple[float, float] | None
    """95 % percentile-bootstrap CI of ``mean`` over held-out rows."""
    note: str | None = None
    """Why the arm has no policy, or a caveat."""
    difference: tuple[float, float, float] | None = None
    """Paired ``mean(e_arm − e_BC)`` with its 95 % CI (None: BC itself, or no policy)."""
    role: Role = "baseline"
    """``"BC"``, ``"IRL"`` or ``"baseline"``."""


@dataclass(frozen=True, eq=False)
class ArmPolicy:
    """An arm fitted on the training part, before it is scored (:func:`compare_arms`)."""

    name: str
    """Its name in the table."""
    description: str
    """How its policy was obtained (and what it assumes)."""
    policy: Callable[[FloatArray], Any] | None
    """States (n, d_s) → actions (n, d_a); None when the arm has no policy (``note`` says why)."""
    note: str | None = None
    """Why there is no policy, or a caveat."""
    role: Role = "baseline"
    """``"IRL"`` or ``"baseline"``."""


@dataclass(frozen=True)
class Comparison:
    """The held-out comparison of :func:`compare_arms`."""

    train_rows: int
    """Demonstration rows every arm was fitted on."""
    test_rows: int
    """Held-out rows they were scored on."""
    test_episodes: int
    """Held-out whole episodes (0: a trailing block of one trajectory)."""
    arms: tuple[ArmScore, ...]
    """BC, the IRL reward, then the baselines."""
    difference: tuple[float, float, float] | None
    """Paired ``mean(e_IRL − e_BC)`` with its 95 % CI (None: no IRL policy)."""
    recommendation: str
    """One sentence (:func:`recommend`)."""
    recommended: str = "BC"
    """Name of the recommended arm."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (``irl_minus_bc`` is the IRL arm's ``minus_bc``)."""
        return {
            "train_rows": self.train_rows,
            "test_rows": self.test_rows,
            "test_episodes": self.test_episodes,
            "arms": [
                {
                    "name": a.name,
                    "role": a.role,
                    "description": a.description,
                    "mean_action_error": a.mean,
                    "ci": None if a.ci is None else list(a.ci),
                    "minus_bc": None if a.difference is None else list(a.difference),
                    "note": a.note,
                }
                for a in self.arms
            ],
            "irl_minus_bc": None if self.difference is None else list(self.difference),
            "recommended": self.recommended,
            "recommendation": self.recommendation,
        }


def _mean_ci(x: FloatArray, seed: int) -> tuple[float, float, float]:
    from frugalrl.evaluation.stats import bootstrap_ci

    if x.size < 2 or float(np.ptp(x)) == 0.0:
        m = float(np.mean(x))
        return m, m, m
    mean, lo, hi = bootstrap_ci(x, seed=seed)
    return float(mean), float(lo), float(hi)


def recommendation(difference: tuple[float, float, float] | None) -> str:
    """ "use the IRL reward" when the paired CI of ``e_IRL − e_BC`` lies below zero, else "use
    BC" (with the reason): :func:`recommend` with BC and the IRL reward only."""
    if difference is None:
        return "use BC: the IRL reward has no policy to compare" + _CAVEAT
    mean, lo, hi = difference
    if hi < 0:
        return (
            f"use the IRL reward: its policy's held-out action error is lower than BC's by "
            f"{-mean:.3g} [{-hi:.3g}, {-lo:.3g}]" + _CAVEAT
        )
    return f"use BC: {_bc_why(difference)}" + _CAVEAT


def _bc_why(difference: tuple[float, float, float]) -> str:
    mean, lo, hi = difference
    if lo > 0:
        return (
            f"its held-out action error is lower than the IRL reward's by {mean:.3g} "
            f"[{lo:.3g}, {hi:.3g}]"
        )
    return (
        f"the IRL reward's policy is not better on held-out demonstrations (difference "
        f"{mean:.3g} [{lo:.3g}, {hi:.3g}] includes 0) and BC needs no forward learning"
    )


def recommend(arms: Sequence[ArmScore]) -> tuple[str, str]:
    """The recommended arm's name and the sentence: among the arms whose paired CI of
    ``e_arm − e_BC`` lies entirely below zero, the one with the lowest mean held-out error;
    none: "use BC". With BC and the IRL reward only, the sentence is :func:`recommendation`'s."""
    irl = next((a for a in arms if a.role == "IRL"), None)
    scored = [
        (a, a.mean, a.difference)
        for a in arms
        if a.role != "BC" and a.mean is not None and a.difference is not None
    ]
    better = [x for x in scored if x[2][2] < 0]
    if better:
        best, _, (mean, lo, hi) = min(better, key=lambda x: x[1])
        gain = f"by {-mean:.3g} [{-hi:.3g}, {-lo:.3g}]"
        if best.role == "IRL":
            text = (
                f"use the IRL reward: its policy's held-out action error is lower than BC's {gain}"
            )
        else:
            text = (
                f"use the {best.name} reward (a baseline): its policy's held-out action error "
                f"is lower than BC's {gain}"
            )
        others = [a.name for a, _, _ in better if a is not best]
        if others:
            text += f", the lowest of the arms better than BC ({', '.join(others)} also are)"
        return best.name, text + _CAVEAT
    if irl is None or irl.difference is None:
        why = "the IRL reward has no policy to compare"
    else:
        why = _bc_why(irl.difference)
    names = [a.name for a, _, _ in scored if a.role == "baseline"]
    if names:
        why += f"; no baseline ({', '.join(names)}) is better than BC on held-out demonstrations"
    return "BC", f"use BC: {why}" + _CAVEAT


_BC_DESCRIPTION = "least squares of the demonstrated actions on the learner's policy features"
_IRL_DESCRIPTION = (
    "optimal affine policy of (θ*, γ*), solved on the training part, on linear dynamics "
    "fitted to it"
)


def compare_arms(
    bc_policy: Callable[[FloatArray], Any],
    irl_policy: Callable[[FloatArray], Any] | None,
    test_states: FloatArray,
    test_actions: FloatArray,
    *,
    train_rows: int,
    test_episodes: int,
    irl_note: str | None = None,
    seed: int = 0,
    irl_description: str | None = None,
    baselines: Sequence[ArmPolicy] = (),
) -> Comparison:
    """Score BC, the IRL reward and the ``baselines`` on the held-out rows, compare each with
    BC paired, and recommend one (module docstring)."""
    e_bc = action_errors(bc_policy, test_states, test_actions)
    m, lo, hi = _mean_ci(e_bc, seed)
    arms = [ArmScore("BC", _BC_DESCRIPTION, m, (lo, hi), role="BC")]
    irl = ArmPolicy(
        "IRL reward",
        irl_description
        or (_IRL_DESCRIPTION if irl_policy is not None else "(θ*, γ*) on the training part"),
        irl_policy,
        irl_note,
        role="IRL",
    )
    for arm in (irl, *baselines):
        if arm.policy is None:
            arms.append(ArmScore(arm.name, arm.description, None, None, arm.note, role=arm.role))
            continue
        try:
            e = action_errors(arm.policy, test_states, test_actions)
        except (FrugalError, ValueError, np.linalg.LinAlgError) as exc:
            note = f"its policy failed on the held-out states: {exc}"
            arms.append(ArmScore(arm.name, arm.description, None, None, note, role=arm.role))
            continue
        if not np.all(np.isfinite(e)):
            note = "its policy gives non-finite actions on the held-out states"
            arms.append(ArmScore(arm.name, arm.description, None, None, note, role=arm.role))
            continue
        m, lo, hi = _mean_ci(e, seed)
        diff = _mean_ci(e - e_bc, seed)
        arms.append(ArmScore(arm.name, arm.description, m, (lo, hi), arm.note, diff, arm.role))
    irl_diff = arms[1].difference
    name, text = recommend(arms)
    return Comparison(
        train_rows, len(test_states), test_episodes, tuple(arms), irl_diff, text, name
    )


# -- the baselines on the user's demonstrations ---------------------------------------------------


def _runs(states: FloatArray, next_states: FloatArray, ends: Any) -> list[np.ndarray]:
    """Row indices of the runs of consecutive steps (:func:`demonstration_windows`)."""
    n = states.shape[0]
    stop = np.zeros(n, dtype=bool) if ends is None else np.asarray(ends, dtype=bool).copy()
    succ = np.full(n, -1, dtype=np.int64)
    if n > 1:
        follows = np.all(next_states[:-1] == states[1:], axis=1)
        succ[:-1][follows] = np.flatnonzero(follows) + 1
    todo = np.flatnonzero((succ < 0) & ~stop)
    if todo.size and n > 1:
        # Rows in another order (e.g. time-major): look each next state up among the states.
        index: dict[bytes, int] = {}
        for j, row in enumerate(np.ascontiguousarray(states, dtype=np.float64)):
            key = row.tobytes()
            index[key] = -2 if key in index else j  # -2: the state occurs twice, ambiguous
        nxt = np.ascontiguousarray(next_states, dtype=np.float64)
        for i in todo:
            succ[i] = max(index.get(nxt[i].tobytes(), -1), -1)
    succ[stop] = -1
    linked = succ >= 0
    preds = np.bincount(succ[linked], minlength=n)
    succ[linked & (preds[np.maximum(succ, 0)] > 1)] = -1  # two predecessors: no link into it
    linked = succ >= 0
    rows = np.arange(n)
    if np.all(~linked | (succ == rows + 1)):  # the rows are in order: cut at the breaks
        ends_at = np.flatnonzero(~linked)
        return [r for r in np.split(rows, ends_at[:-1] + 1) if r.size]
    has_pred = np.zeros(n, dtype=bool)
    has_pred[succ[linked]] = True
    runs = []
    for head in np.flatnonzero(~has_pred):
        run = [int(head)]
        while succ[run[-1]] >= 0 and len(run) <= n:
            run.append(int(succ[run[-1]]))
        runs.append(np.asarray(run))
    return runs


def demonstration_windows(
    states: FloatArray,
    actions: FloatArray,
    next_states: FloatArray,
    ends: Any,
    *,
    max_length: int,
) -> tuple[Any, str]:
    """Equal-length trajectories cut from demonstration rows, for the baselines that need them.

    The rows are chained into runs of consecutive steps: row i is followed by the row whose
    state is exactly row i's next state (the following row, or any other when the rows are
    stored in another order, e.g. time-major; a state that occurs twice links nothing), except
    where ``ends`` marks the end of an episode (terminated or truncated). Runs shorter than two
    steps are dropped; the window length ``h`` is the shortest remaining run, capped at
    ``max_length``; each run is cut into consecutive non-overlapping windows of ``h`` steps (its
    remainder dropped). Windows therefore start at an episode's start or in its middle: a
    baseline's feature expectations or policy gradient are those of returns over ``h`` steps
    from the windows' first states.

    Returns the :class:`~frugalrl.irl.baselines.Demonstrations` (None when fewer than two
    windows) and a one-line description (or the reason there are none).
    """
    from frugalrl.irl.baselines import Demonstrations

    n = states.shape[0]
    runs = [r for r in _runs(states, next_states, ends) if r.size >= 2]
    if not runs:
        return None, (
            "the training rows hold no two consecutive steps (no row's next state is another "
            "row's state)"
        )
    h = min(min(r.size for r in runs), max(2, int(max_length)))
    idx = [r[j * h : (j + 1) * h] for r in runs for j in range(r.size // h)]
    if len(idx) < 2:
        return None, f"the training rows give {len(idx)} window of {h} consecutive steps (< 2)"
    rows = np.stack(idx)  # (windows, h)
    demos = Demonstrations(states[rows], actions[rows], next_states[rows])
    return demos, (
        f"{len(idx)} windows of {h} consecutive steps cut from {len(runs)} runs "
        f"({rows.size} of {n} training rows)"
    )


def _effective_horizon(gamma: float) -> int:
    """Steps after which ``γ^t ≤ 0.01`` (at least 2): the window cap of the baselines."""
    if gamma <= 0.0:
        return 2
    return max(2, math.ceil(math.log(0.01) / math.log(gamma)))


@dataclass(frozen=True, eq=False)
class _Affine:
    """The policy ``a = -K s + k`` (an LQ oracle's)."""

    K: FloatArray
    k: FloatArray

    def __call__(self, states: FloatArray) -> FloatArray:
        out: FloatArray = np.asarray(states, dtype=np.float64) @ -self.K.T + self.k
        return out


def _baseline_names(names: Sequence[str], gamma: float) -> list[str]:
    """Check ``names`` and ``gamma``; the requested baselines in :data:`BASELINE_NAMES` order."""
    unknown = sorted(set(names) - set(BASELINE_NAMES))
    if unknown:
        raise ParameterError(
            f"unknown baseline {unknown[0]!r}; choose from {', '.join(BASELINE_NAMES)}"
        )
    if not 0.0 <= float(gamma) < 1.0:
        raise ParameterError(f"the baselines' discount must lie in [0, 1), got {gamma!r}")
    return [b for b in BASELINE_NAMES if b in names]


def _baseline_descriptions(g: float, signed: bool) -> dict[str, str]:
    """Each baseline's description (what it does and assumes) at the assumed discount ``g``."""
    weights = "signed weights" if signed else "weights on the simplex"
    return {
        "maxent": (
            f"Ziebart et al. 2008, linear-quadratic: maximum likelihood of the demonstrated "
            f"actions under the soft-optimal policy of r_w ({weights}) at γ = {g:g} (assumed) "
            "on linear dynamics fitted to the training part (model-based)"
        ),
        "projection": (
            f"Abbeel & Ng 2004, projection: feature-expectation matching with the exact LQ "
            f"oracle on linear dynamics fitted to the training part (model-based), γ = {g:g} "
            "(assumed)"
        ),
        "max_margin": (
            f"Abbeel & Ng 2004, max-margin: feature-expectation matching with the exact LQ "
            f"oracle on linear dynamics fitted to the training part (model-based), γ = {g:g} "
            "(assumed)"
        ),
        "girl": (
            f"Pirotta & Restelli 2016: weights ({'unit sphere' if signed else 'simplex'}) under "
            f"which the BC policy's G(PO)MDP gradient vanishes, γ = {g:g} (assumed); its "
            "policy: the optimal affine policy on linear dynamics fitted to the training part"
        ),
    }


@dataclass(frozen=True, eq=False)
class _TrainingFit:
    """The training rows and what every baseline shares, fitted to them once."""

    states: FloatArray
    """(n, d_s) training states."""
    actions: FloatArray
    """(n, d_a) training actions."""
    next_states: FloatArray
    """(n, d_s) training next states."""
    dyn: Any
    """The linear dynamics ``s' = A s + B a + c`` fitted to the rows."""
    V: FloatArray
    """(d_s, d_s) covariance of that fit's residuals."""
    forms: FloatArray
    """The reward features' quadratic forms."""
    coef: FloatArray
    """(d_s + 1, d_a) affine least-squares fit of the actions on ``[s, 1]``."""
    noise: float
    """The demonstrations' action noise (the residual std of that fit)."""
    windows: Any
    """Equal-length trajectories cut from the rows (:func:`demonstration_windows`), or None."""
    window_note: str
    """How the windows were cut, or why there are none."""


def _fit_training_rows(
    states: FloatArray,
    actions: FloatArray,
    next_states: FloatArray,
    ends: Any,
    reward_features: Any,
    dyn: Any,
    d: int,
    g: float,
) -> _TrainingFit:
    """The dynamics' residual covariance, the action noise and the windows of the training rows
    (``d = d_s + d_a``)."""
    resid = next_states - (states @ dyn.A.T + actions @ dyn.B.T + dyn.c)
    dof = max(len(states) - (d + 1), 1)
    V = resid.T @ resid / dof
    forms = np.asarray(reward_features.matrices, dtype=np.float64)
    # The demonstrations' action noise: the residual of an affine least-squares fit.
    X = np.hstack([states, np.ones((len(states), 1))])
    coef, *_ = np.linalg.lstsq(X, actions, rcond=None)
    dof_a = max(len(states) - X.shape[1], 1)
    noise = float(np.sqrt(np.sum((actions - X @ coef) ** 2) / (dof_a * actions.shape[1])))
    windows, window_note = demonstration_windows(
        states, actions, next_states, ends, max_length=_effective_horizon(g)
    )
    return _TrainingFit(
        states, actions, next_states, dyn, V, forms, coef, noise, windows, window_note
    )


def _fit_baseline(
    b: str,
    fit: _TrainingFit,
    reward_features: Any,
    policy_features: Callable[[FloatArray], Any] | None,
    g: float,
    signed: bool,
    start: FloatArray | None,
) -> tuple[_Affine, str | None]:
    """Baseline ``b``'s policy and note; :class:`_SkipError` when its assumptions do not hold."""
    if b == "maxent":
        return _maxent(
            fit.states, fit.actions, fit.next_states, fit.dyn, fit.forms, g, signed, start
        )
    if fit.windows is None:
        raise _SkipError(f"no trajectories: {fit.window_note}")
    if b in ("projection", "max_margin"):
        return _apprenticeship(
            b,
            fit.windows,
            fit.window_note,
            reward_features,
            fit.dyn,
            fit.V,
            fit.forms,
            g,
            fit.coef,
            fit.noise,
        )
    if policy_features is None:
        raise _SkipError("the learner's policy class is not linear in features")
    return _girl(
        fit.windows,
        fit.window_note,
        fit.states,
        fit.actions,
        reward_features,
        policy_features,
        fit.dyn,
        fit.forms,
        g,
        signed,
    )


def _baseline_arm(
    b: str,
    description: str,
    fit: _TrainingFit,
    reward_features: Any,
    policy_features: Callable[[FloatArray], Any] | None,
    g: float,
    signed: bool,
    start: FloatArray | None,
) -> ArmPolicy:
    """Baseline ``b`` as an :class:`ArmPolicy`: its policy, or None and the one-line reason."""
    try:
        policy, note = _fit_baseline(b, fit, reward_features, policy_features, g, signed, start)
    except (_SkipError, FrugalError) as exc:
        return ArmPolicy(_ARM_NAMES[b], description, None, f"skipped: {exc}")
    except (np.linalg.LinAlgError, ValueError, ArithmeticError) as exc:
        # A numerical failure inside a baseline's optimizer: reported, never a traceback.
        why = f"skipped: {type(exc).__name__}: {' '.join(str(exc).split())}"
        return ArmPolicy(_ARM_NAMES[b], description, None, why)
    return ArmPolicy(_ARM_NAMES[b], description, policy, note)


def baseline_arms(
    names: Sequence[str],
    *,
    states: FloatArray,
    actions: FloatArray,
    next_states: FloatArray,
    ends: Any,
    reward_features: Any,
    policy_features: Callable[[FloatArray], Any] | None,
    signed: bool,
    gamma: float,
    start: FloatArray | None = None,
) -> list[ArmPolicy]:
    """Fit the baselines ``names`` (of :data:`BASELINE_NAMES`) on training rows (module
    docstring): each an :class:`ArmPolicy` whose policy is the optimal affine policy of its
    learned reward on linear dynamics fitted to the rows, or None and the reason.

    Args:
        states, actions, next_states: the training rows (in the order of the data).
        ends: (n,) rows that end an episode, or None.
        reward_features: φ; the baselines need :class:`~frugalrl.irl.QuadraticFormFeatures`.
        policy_features: the learner's state features ``x(s)`` (GIRL's BC policy
            ``a ~ N(W x(s), diag(σ²))``); None: GIRL is skipped.
        signed: weights on the unit ball (True; generic features) or the simplex (False).
        gamma: the discount the baselines assume.
        start: MaxEnt-LQ's starting weights with ``signed`` (e.g. a concave cost direction).
    """
    from frugalrl.data.types import Triplets
    from frugalrl.irl.features import QuadraticFormFeatures
    from frugalrl.irl.validation import fit_linear_dynamics

    names = _baseline_names(names, gamma)
    if not names:
        return []
    g = float(gamma)
    desc = _baseline_descriptions(g, signed)

    def skipped(reason: str) -> list[ArmPolicy]:
        return [ArmPolicy(_ARM_NAMES[b], desc[b], None, "skipped: " + reason) for b in names]

    if not isinstance(reward_features, QuadraticFormFeatures):
        return skipped(
            "the reward features are not quadratic forms in [s; a; 1], which the LQ closed "
            "forms of the baselines need"
        )
    d_s, d_a = states.shape[1], actions.shape[1]
    train = Triplets(states, actions, next_states)
    try:
        dyn = fit_linear_dynamics(train)
    except FrugalError as exc:
        return skipped(f"linear dynamics cannot be fitted to the training part: {exc}")
    fit = _fit_training_rows(states, actions, next_states, ends, reward_features, dyn, d_s + d_a, g)
    return [
        _baseline_arm(b, desc[b], fit, reward_features, policy_features, g, signed, start)
        for b in names
    ]


class _SkipError(Exception):
    """A baseline whose assumptions do not hold (the message is the one-line reason)."""


def _lq_policy(dyn: Any, forms: FloatArray, w: FloatArray, gamma: float) -> _Affine:
    from frugalrl.irl.baselines import lq_optimal_policy

    pol = lq_optimal_policy(dyn.A, dyn.B, np.tensordot(w, forms, axes=1), gamma, c=dyn.c)
    return _Affine(pol.K, pol.k)


def _maxent(
    states: FloatArray,
    actions: FloatArray,
    next_states: FloatArray,
    dyn: Any,
    forms: FloatArray,
    gamma: float,
    signed: bool,
    start: FloatArray | None,
) -> tuple[_Affine, str | None]:
    from frugalrl.irl.baselines import Demonstrations, maxent_irl_lq

    if len(states) < 2:
        raise _SkipError("fewer than two training rows")
    # Every training row enters the likelihood: one pseudo-trajectory (no trajectories needed).
    demos = Demonstrations(states[None], actions[None], next_states[None])
    w0 = start if signed and start is not None else None
    res = maxent_irl_lq(demos, dyn.A, dyn.B, forms, gamma, w0=w0, signed=signed, c=dyn.c)
    policy = _lq_policy(dyn, forms, res.weights, gamma)
    note = None if res.converged else "Nelder-Mead did not report convergence"
    return policy, note


def _apprenticeship(
    method: str,
    demos: Any,
    window_note: str,
    phi: Any,
    dyn: Any,
    V: FloatArray,
    forms: FloatArray,
    gamma: float,
    affine_coef: FloatArray,
    noise: float,
) -> tuple[_Affine, str | None]:
    from frugalrl.irl.baselines import (
        LQPolicy,
        apprenticeship_learning,
        lq_feature_expectations,
        lq_optimal_policy,
    )

    n, h = demos.n_trajectories, demos.horizon
    s, a = demos.flat()
    R = np.asarray(phi(s, a), dtype=np.float64).reshape(n, h, -1)
    mu_e = np.einsum("ntk,t->k", R, gamma ** np.arange(h)) / n
    x0 = demos.states[:, 0, :]
    d_s = s.shape[1]
    # π⁽⁰⁾: the affine least-squares fit of the demonstrated actions with an exploration noise
    # as large as the actions themselves, so that its feature expectations exceed the expert's
    # along every concave direction and the first reward μ_E − μ⁽⁰⁾ is concave (a zero-action
    # π⁽⁰⁾ would make the first reward prefer large actions: convex, no optimal policy).
    sigma0 = float(np.sqrt(noise**2 + np.mean(a**2)))
    init = LQPolicy(-affine_coef[:d_s].T, affine_coef[d_s], -np.eye(a.shape[1]))

    def fe(pi: LQPolicy) -> FloatArray:
        return lq_feature_expectations(
            dyn.A,
            dyn.B,
            forms,
            pi.K,
            pi.k,
            action_std=sigma0 if pi is init else noise,
            init_states=x0,
            horizon=h,
            gamma=gamma,
            V=V,
            c=dyn.c,
        )

    def oracle(w: FloatArray) -> LQPolicy:
        return lq_optimal_policy(dyn.A, dyn.B, np.tensordot(w, forms, axes=1), gamma, c=dyn.c)

    kind: Literal["projection", "max_margin"] = (
        "projection" if method == "projection" else "max_margin"
    )
    res = apprenticeship_learning(mu_e, oracle, fe, init, method=kind, max_iter=20)
    calls = len(res.policies) - 1
    if calls == 0:
        raise _SkipError(
            "the first reward μ_E − μ(π⁽⁰⁾) has no optimal policy on the fitted dynamics"
        )
    # The closest oracle policy to μ_E (π⁽⁰⁾ is no reward's policy, so it is never the answer).
    dist = np.linalg.norm(res.feature_expectations[1:] - mu_e, axis=1)
    best = res.policies[1 + int(np.argmin(dist))]
    stopped = res.stopped
    if stopped.startswith("oracle_failed"):
        stopped = f"the reward of step {calls + 1} has no optimal policy"
    note = f"{window_note}; {calls} oracle call{'s' if calls != 1 else ''}, stopped: {stopped}"
    if res.best == 0:
        note += "; no oracle policy came closer to μ_E than π⁽⁰⁾, the closest one is scored"
    return _Affine(best.K, best.k), note + _truncation(gamma, h)


def _truncation(gamma: float, h: int) -> str:
    """The caveat of windows shorter than the discount's effective horizon, or ``""``."""
    tail = gamma**h
    if tail <= 0.05:
        return ""
    return f"; the {h}-step windows truncate the discounted returns (γ^h = {tail:.2g})"


def _girl(
    demos: Any,
    window_note: str,
    states: FloatArray,
    actions: FloatArray,
    phi: Any,
    policy_features: Callable[[FloatArray], Any],
    dyn: Any,
    forms: FloatArray,
    gamma: float,
    signed: bool,
) -> tuple[_Affine, str | None]:
    from frugalrl.irl.baselines import behavioural_cloning, girl, policy_gradient_jacobians

    bc = behavioural_cloning(states, actions, features=policy_features)
    pol = bc.to_policy()
    jac = policy_gradient_jacobians(demos, pol.grad_log_prob, phi, gamma)
    d_eta, k = jac.shape[1], jac.shape[2]
    h = demos.horizon
    if signed:
        if k > d_eta + 1:
            raise _SkipError(
                f"{k} reward features > {d_eta} policy parameters + 1: the expert's policy "
                f"gradient vanishes on a {k - d_eta}-dimensional set of unit weights, GIRL "
                "does not identify the reward"
            )
        res = girl(jac, weights="sphere")
        for w in (res.weights, -res.weights):
            try:
                return _lq_policy(dyn, forms, w, gamma), window_note + _truncation(gamma, h)
            except FrugalError:
                continue
        raise _SkipError(
            f"neither sign of GIRL's weights {np.round(res.weights, 3).tolist()} gives a reward "
            "with an optimal policy on the fitted dynamics"
        )
    res = girl(jac)
    return _lq_policy(dyn, forms, res.weights, gamma), window_note + _truncation(gamma, h)
