"""Demonstrations as equal-length trajectories: the common input of the IRL baselines.

Sample-aware IRL (thesis §3.4) reads its expert data as the triplets ``D_LSTD``; the baselines of
§3.2 need them as trajectories (GIRL's policy-gradient estimates, apprenticeship learning's
feature expectations, MaxEnt's likelihood). :class:`Demonstrations` holds ``n`` trajectories of
``H`` steps; :func:`demonstrations_from_problem` recovers them from an
:class:`~frugalrl.irl.IRLProblem` built by :func:`~frugalrl.irl.lqg_irl_problem`, so every method
works on the very same expert samples.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.errors import EmptyDataError, ParameterError, ShapeError

__all__ = ["Demonstrations", "demonstrations_from_problem"]


@dataclass(frozen=True, eq=False)
class Demonstrations:
    """``n`` expert trajectories of ``H`` steps (arrays stored read-only)."""

    states: FloatArray
    """(n, H, d_s) visited states ``s_t``."""
    actions: FloatArray
    """(n, H, d_a) expert actions ``a_t``."""
    next_states: FloatArray
    """(n, H, d_s) successor states ``s_{t+1}``."""

    def __post_init__(self) -> None:
        s = np.array(as_float_array("states", self.states, ndim=3))
        a = np.array(as_float_array("actions", self.actions, ndim=3))
        s2 = np.array(as_float_array("next_states", self.next_states, ndim=3))
        if s.shape[0] == 0 or s.shape[1] == 0:
            raise EmptyDataError("demonstrations need at least one trajectory of one step")
        if a.shape[:2] != s.shape[:2] or s2.shape != s.shape:
            raise ShapeError(
                f"states {s.shape}, actions {a.shape} and next_states {s2.shape} must share "
                "(n_trajectories, horizon), and next_states the shape of states"
            )
        for name, v in (("states", s), ("actions", a), ("next_states", s2)):
            v.setflags(write=False)
            object.__setattr__(self, name, v)

    @property
    def n_trajectories(self) -> int:
        """Number of trajectories ``n``."""
        return int(self.states.shape[0])

    @property
    def horizon(self) -> int:
        """Steps ``H`` per trajectory."""
        return int(self.states.shape[1])

    def flat(self) -> tuple[FloatArray, FloatArray]:
        """All (state, action) pairs as ``(n·H, d_s)`` and ``(n·H, d_a)`` arrays."""
        n, h = self.states.shape[:2]
        return self.states.reshape(n * h, -1), self.actions.reshape(n * h, -1)

    def subset(self, n: int) -> Demonstrations:
        """The first ``n`` trajectories (few-demonstration regimes)."""
        if not 1 <= int(n) <= self.n_trajectories:
            raise ParameterError(f"n must lie in [1, {self.n_trajectories}], got {n}")
        k = int(n)
        return Demonstrations(self.states[:k], self.actions[:k], self.next_states[:k])


def demonstrations_from_problem(problem: Any) -> Demonstrations:
    """The expert trajectories behind ``problem.lstd`` of an LQG IRL problem.

    :func:`~frugalrl.irl.lqg_irl_problem` stacks its ``n_lstd_starts`` trajectories of ``horizon``
    steps time-major (row ``t·n + i`` is step ``t`` of trajectory ``i``); both counts are read
    from ``problem.info``.
    """
    info = getattr(problem, "info", {}) or {}
    if "n_lstd_starts" not in info or "horizon" not in info:
        raise ParameterError(
            "problem.info has no n_lstd_starts/horizon: build the problem with lqg_irl_problem "
            "or pass Demonstrations directly"
        )
    n, h = int(info["n_lstd_starts"]), int(info["horizon"])
    lstd = problem.lstd
    obs, act, nxt = (np.asarray(x, dtype=np.float64) for x in (lstd.obs, lstd.acts, lstd.next_obs))
    if obs.shape[0] != n * h:
        raise ShapeError(f"problem.lstd has {obs.shape[0]} rows, expected n·H = {n}·{h}")

    def traj(x: FloatArray) -> FloatArray:
        return np.ascontiguousarray(x.reshape(h, n, -1).transpose(1, 0, 2))

    return Demonstrations(traj(obs), traj(act), traj(nxt))
