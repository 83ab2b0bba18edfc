"""Sample-aware IRL beside behavioural cloning on the user's own demonstrations (``frugalrl irl``
``[compare]``; issue 18 part 2).

A user with demonstrations asks one question: use the learned reward, or just clone the
demonstrated actions? :func:`compare_on_held_out` answers it on data neither arm saw:

1. :func:`split_demonstrations` holds out ``held_out`` of the demonstrations — whole episodes
   where the data mark at least three (rows that are terminated or truncated), else the trailing
   block of the one trajectory — never random rows of a trajectory, whose neighbours would
   flatter both arms;
2. both arms are fitted on the rest: **BC**, least squares of the demonstrated actions on the
   learner's policy features (the same class the IRL learner uses), and the **IRL reward**,
   ``(θ*, γ*)`` solved again on the training part with the same configuration, whose policy is
   the optimal affine policy of ``(r_θ*, γ*)`` on linear dynamics fitted to the training part
   (the closed-form validation's, :mod:`frugalrl.irl.validation`; it needs reward features that
   are quadratic forms in ``[s; a; 1]``);
3. each arm's policy is scored on the held-out states by the per-row action error
   ``‖π(s) − a‖₂``, and the two are compared **paired** (same rows): the mean of
   ``e_IRL − e_BC`` with a 95 % percentile-bootstrap CI (:func:`frugalrl.evaluation.bootstrap_ci`).

:func:`recommendation`: "use the IRL reward" only when that CI lies below zero; otherwise "use
BC", which needs no forward learning at all. The held-out action error measures imitation on the
demonstrations' own system; what a reward can add — transfer to changed dynamics — is not
measured by this comparison, and the printed recommendation says so.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from frugalrl._validation import FloatArray
from frugalrl.errors import ParameterError

__all__ = [
    "MIN_HELD_OUT_ROWS",
    "ArmScore",
    "Comparison",
    "action_errors",
    "compare_arms",
    "recommendation",
    "split_demonstrations",
]

MIN_HELD_OUT_ROWS = 8
"""Fewest held-out demonstration rows for which the comparison is run (fewer: skipped, and the
reason recorded)."""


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


@dataclass(frozen=True)
class ArmScore:
    """One arm's held-out action error."""

    name: str
    """``"BC"`` or ``"IRL reward"``."""
    description: str
    """How the arm's policy was obtained."""
    mean: float | None
    """Mean held-out action error ``‖π(s) − a‖₂`` (None: the arm has no policy)."""
    ci: tuple[float, float] | None
    """95 % percentile-bootstrap CI of ``mean`` over held-out rows."""
    note: str | None = None
    """Why the arm has no policy, or a caveat."""


@dataclass(frozen=True)
class Comparison:
    """The held-out comparison of :func:`compare_arms`."""

    train_rows: int
    """Demonstration rows both arms were fitted on."""
    test_rows: int
    """Held-out rows they were scored on."""
    test_episodes: int
    """Held-out whole episodes (0: a trailing block of one trajectory)."""
    arms: tuple[ArmScore, ...]
    """BC and the IRL reward."""
    difference: tuple[float, float, float] | None
    """Paired ``mean(e_IRL − e_BC)`` with its 95 % CI (None: no IRL policy)."""
    recommendation: str
    """One sentence (:func:`recommendation`)."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {
            "train_rows": self.train_rows,
            "test_rows": self.test_rows,
            "test_episodes": self.test_episodes,
            "arms": [
                {
                    "name": a.name,
                    "description": a.description,
                    "mean_action_error": a.mean,
                    "ci": None if a.ci is None else list(a.ci),
                    "note": a.note,
                }
                for a in self.arms
            ],
            "irl_minus_bc": None if self.difference is None else list(self.difference),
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
    BC" (with the reason)."""
    caveat = (
        " (held-out action error on the demonstrations' own system; what a reward adds, "
        "transfer to changed dynamics, is not measured here)"
    )
    if difference is None:
        return "use BC: the IRL reward has no policy to compare" + caveat
    mean, lo, hi = difference
    if hi < 0:
        return (
            f"use the IRL reward: its policy's held-out action error is lower than BC's by "
            f"{-mean:.3g} [{-hi:.3g}, {-lo:.3g}]" + caveat
        )
    if lo > 0:
        why = (
            f"its held-out action error is lower than the IRL reward's by {mean:.3g} "
            f"[{lo:.3g}, {hi:.3g}]"
        )
    else:
        why = (
            f"the IRL reward's policy is not better on held-out demonstrations (difference "
            f"{mean:.3g} [{lo:.3g}, {hi:.3g}] includes 0) and BC needs no forward learning"
        )
    return f"use BC: {why}" + caveat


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
) -> Comparison:
    """Score both arms on the held-out rows and compare them paired (module docstring)."""
    e_bc = action_errors(bc_policy, test_states, test_actions)
    m, lo, hi = _mean_ci(e_bc, seed)
    arms = [
        ArmScore(
            "BC",
            "least squares of the demonstrated actions on the learner's policy features",
            m,
            (lo, hi),
        )
    ]
    diff = None
    if irl_policy is None:
        arms.append(ArmScore("IRL reward", "(θ*, γ*) on the training part", None, None, irl_note))
    else:
        e_irl = action_errors(irl_policy, test_states, test_actions)
        m, lo, hi = _mean_ci(e_irl, seed)
        arms.append(
            ArmScore(
                "IRL reward",
                "optimal affine policy of (θ*, γ*), solved on the training part, on linear "
                "dynamics fitted to it",
                m,
                (lo, hi),
                irl_note,
            )
        )
        diff = _mean_ci(e_irl - e_bc, seed)
    return Comparison(
        train_rows, len(test_states), test_episodes, tuple(arms), diff, recommendation(diff)
    )
