"""Aircraft pitch control as a 3-D LQG (thesis §3.4.3.2, eqs. 3.59-3.61; model of Wahid & Rahmat).

State ``s = [Δα, Δq, Δθ]`` (angle of attack, pitch rate, pitch angle; rad, rad/s, rad), input
``a = [Δδ_e]`` (elevator angle, rad); costs ``Q = diag(0, 0, 500)``, ``R = 1`` (3.60). The
continuous-time model is sampled by zero-order hold with period ``T = 1 s`` (3.61).

Reconstruction of (3.59). The continuous matrix printed in the thesis text was damaged by text
extraction: it reads ``A = [[-2.02, 0, 1], [-6.9868, 2.9476, 0], [0, 1, 0]]``, with the ``1`` of
the first row in the wrong column and the minus sign of ``-2.9476`` lost (that matrix is unstable,
and its zero-order hold does not give 3.61). The model used here,

    A_c = [[-2.02, 1, 0], [-6.9868, -2.9476, 0], [0, 1, 0]],   B_c = [0.16, 11.7304, 0]ᵀ,

(``α̇ = -2.02 α + q + 0.16 δ_e``, ``q̇ = -6.9868 α - 2.9476 q + 11.7304 δ_e``, ``θ̇ = q``)
discretized by ``scipy.signal.cont2discrete(..., method="zoh")`` with ``T = 1`` reproduces every
entry of the printed, authoritative (3.61) ``(A_d, B_d)`` to the 4 printed decimals (tested).

The shifted goal. §3.4.3.2 uses the expert of a "shifted" problem with goal
``s̄ = [0.7854, 0, 0.5236]`` (α = π/4, θ = π/6). That state is **not an equilibrium** of the
system for any elevator angle: with ``q = 0`` the first two rows ask for ``δ_e = 12.6 α`` and
``δ_e = 0.596 α`` at once, so only ``α = q = 0`` can be held still (the least-squares action
leaves a residual of norm 0.71 in ``x̄ - A_d x̄ - B_d ū``), and :class:`LQGSystem` rejects the
printed goal with :class:`~frugalrl.errors.ParameterError`. Because ``Q = diag(0, 0, 500)``
weighs only θ, the reward ``-(s - s̄)ᵀQ(s - s̄)`` is the same for the printed goal and for the
equilibrium ``[0, 0, 0.5236]`` (with ``ū = 0``). :func:`cost_equivalent_goal` computes that goal,
and ``pitch_control_system(goal=PITCH_SHIFTED_GOAL, equivalent_goal=True)`` uses it explicitly.

Process noise is not stated in the thesis; the default is ``noise=0.0`` (see
:mod:`frugalrl.envs.scalar` for why), and ``noise`` is the covariance of the *discrete-time*
noise ``v`` (a scalar variance for ``noise · I``, or a 3×3 matrix).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import scipy.linalg

from frugalrl._validation import FloatArray, as_float_array, check_positive
from frugalrl.envs.lqg import LQGSystem, equilibrium_action
from frugalrl.envs.lqg_env import LQGEnv, noise_covariance
from frugalrl.errors import ParameterError, ShapeError

__all__ = [
    "PITCH_A_D_PRINTED",
    "PITCH_B_D_PRINTED",
    "PITCH_Q",
    "PITCH_R",
    "PITCH_SAMPLING_PERIOD",
    "PITCH_SHIFTED_GOAL",
    "cost_equivalent_goal",
    "discretize_zoh",
    "make_pitch_control_env",
    "pitch_continuous",
    "pitch_control_system",
]


def _frozen(x: Any) -> FloatArray:
    arr = np.array(x, dtype=np.float64)
    arr.setflags(write=False)
    return arr


PITCH_SAMPLING_PERIOD = 1.0
"""Sampling period ``T`` in seconds used in the thesis (3.61)."""

PITCH_Q = _frozen(np.diag([0.0, 0.0, 500.0]))
"""(3, 3) state cost ``Q = diag(0, 0, 500)`` (3.60): only the pitch angle θ is penalized."""

PITCH_R = _frozen([[1.0]])
"""(1, 1) action cost ``R = 1`` (3.60)."""

PITCH_A_D_PRINTED = _frozen(
    [[-0.0639, 0.0165, 0.0], [-0.1150, -0.0792, 0.0], [-0.5565, 0.1773, 1.0]]
)
"""(3, 3) discrete ``A_d`` as printed in (3.61), 4 decimals."""

PITCH_B_D_PRINTED = _frozen([[0.9745], [1.9913], [1.9599]])
"""(3, 1) discrete ``B_d`` as printed in (3.61), 4 decimals."""

PITCH_SHIFTED_GOAL: tuple[float, float, float] = (0.7854, 0.0, 0.5236)
"""Goal ``s̄`` of the shifted pitch problem as printed in §3.4.3.2 (not an equilibrium; see the
module docstring and :func:`cost_equivalent_goal`)."""

_A_C = _frozen([[-2.02, 1.0, 0.0], [-6.9868, -2.9476, 0.0], [0.0, 1.0, 0.0]])
_B_C = _frozen([[0.16], [11.7304], [0.0]])


def pitch_continuous() -> tuple[FloatArray, FloatArray]:
    """Continuous-time pitch model ``(A_c, B_c)``, (3, 3) and (3, 1): (3.59) as reconstructed in
    the module docstring. Returns fresh, writable copies."""
    return _A_C.copy(), _B_C.copy()


def discretize_zoh(A: Any, B: Any, dt: float) -> tuple[FloatArray, FloatArray]:
    """Zero-order-hold discretization ``(A_d, B_d) = (e^{A dt}, ∫₀^dt e^{A τ} dτ B)`` of
    ``ẋ = A x + B u``, via ``scipy.signal.cont2discrete(method="zoh")``.

    ``A`` is (n, n); ``B`` is (n, m), or (n,) for one input. Returns (n, n) and (n, m) arrays.
    """
    dt = check_positive("dt", dt)
    A_arr = np.atleast_2d(as_float_array("A", A, ndim=(0, 1, 2)))
    n = A_arr.shape[0]
    if A_arr.shape != (n, n):
        raise ShapeError(f"A must be square, got shape {A_arr.shape}")
    B_arr = as_float_array("B", B, ndim=(0, 1, 2))
    if B_arr.ndim < 2:
        B_arr = B_arr.reshape(-1, 1)
    if B_arr.shape[0] != n or B_arr.shape[1] == 0:
        raise ShapeError(f"B must have shape ({n}, m) to match A, got {np.shape(B)}")
    m = B_arr.shape[1]
    import scipy.signal  # imported here: it costs ~0.6 s at start-up

    A_d, B_d, *_ = scipy.signal.cont2discrete(
        (A_arr, B_arr, np.eye(n), np.zeros((n, m))), dt, method="zoh"
    )
    return np.asarray(A_d, dtype=np.float64), np.asarray(B_d, dtype=np.float64)


def cost_equivalent_goal(A: Any, B: Any, Q: Any, goal: Any) -> FloatArray:
    """An equilibrium ``x̃`` (``x̃ = A x̃ + B ũ`` for some ``ũ``) with ``Q x̃ = Q x̄``.

    Then ``(x - x̃)ᵀQ(x - x̃) = (x - x̄)ᵀQ(x - x̄)`` for every ``x``: the state cost of the goal
    ``x̄ = goal`` is kept exactly while the goal becomes reachable. ``x̃ = x̄ + N y`` with ``N`` an
    orthonormal basis of the null space of ``Q``; among several solutions, the least-squares
    minimum-norm ``(y, ũ)`` is returned. Raises :class:`ParameterError` if there is none (e.g. a
    positive-definite ``Q`` and a goal that is not itself an equilibrium).
    """
    A_arr = np.atleast_2d(as_float_array("A", A, ndim=(0, 1, 2)))
    n = A_arr.shape[0]
    B_arr = as_float_array("B", B, ndim=(0, 1, 2))
    B_arr = B_arr.reshape(n, -1) if B_arr.ndim < 2 and B_arr.size % n == 0 else B_arr
    Q_arr = np.atleast_2d(as_float_array("Q", Q, ndim=(0, 1, 2)))
    g = np.atleast_1d(as_float_array("goal", goal, ndim=(0, 1)))
    if A_arr.shape != (n, n) or Q_arr.shape != (n, n) or B_arr.ndim != 2 or B_arr.shape[0] != n:
        raise ShapeError(
            f"A and Q must be ({n}, {n}) and B ({n}, m); got {A_arr.shape}, {Q_arr.shape}, "
            f"{B_arr.shape}"
        )
    if g.shape != (n,):
        raise ShapeError(f"goal must have shape ({n},), got {g.shape}")
    N = scipy.linalg.null_space(Q_arr)
    I_A = np.eye(n) - A_arr
    # Unknowns [y; ũ]: (I - A)(x̄ + N y) - B ũ = 0.
    M = np.hstack([I_A @ N, -B_arr])
    rhs = -I_A @ g
    sol, *_ = np.linalg.lstsq(M, rhs, rcond=None)
    residual = float(np.linalg.norm(M @ sol - rhs))
    if residual > 1e-8 * max(1.0, float(np.linalg.norm(rhs))):
        raise ParameterError(
            f"no equilibrium has the same state cost as goal {g.tolist()} (residual "
            f"{residual:.3g}): the goal must be held still in the coordinates Q weighs"
        )
    goal_eq = g + N @ sol[: N.shape[1]]
    # Clean round-off so that exact zeros stay zeros (e.g. [0, 0, θ̄] for the pitch problem).
    goal_eq[np.abs(goal_eq) < 1e-12 * max(1.0, float(np.max(np.abs(g), initial=0.0)))] = 0.0
    return np.asarray(goal_eq, dtype=np.float64)


def pitch_control_system(
    *,
    dt: float = PITCH_SAMPLING_PERIOD,
    goal: Any = None,
    noise: Any = 0.0,
    equivalent_goal: bool = False,
) -> LQGSystem:
    """Pitch-control LQG: ZOH discretization of (3.59) with period ``dt`` (3.61 for ``dt = 1``),
    ``Q = diag(0, 0, 500)``, ``R = 1`` (3.60), goal the origin unless given.

    With ``equivalent_goal=True`` the goal is replaced by :func:`cost_equivalent_goal` (same state
    cost, reachable); :data:`PITCH_SHIFTED_GOAL` needs it, because it is not an equilibrium, and
    otherwise raises :class:`ParameterError`.
    """
    A_d, B_d = discretize_zoh(_A_C, _B_C, dt)
    g = np.zeros(3) if goal is None else np.atleast_1d(as_float_array("goal", goal, ndim=(0, 1)))
    if equivalent_goal:
        g = cost_equivalent_goal(A_d, B_d, PITCH_Q, g)
    else:
        try:
            equilibrium_action(A_d, B_d, g)
        except ParameterError as exc:
            raise ParameterError(
                f"{exc}. Pass equivalent_goal=True to use the equilibrium with the same state "
                "cost (Q weighs only θ, so [0, 0, 0.5236] for PITCH_SHIFTED_GOAL)"
            ) from None
    return LQGSystem(A_d, B_d, PITCH_Q, PITCH_R, noise_covariance(noise, 3), g)


def make_pitch_control_env(
    *,
    dt: float = PITCH_SAMPLING_PERIOD,
    goal: Any = None,
    noise: Any = 0.0,
    equivalent_goal: bool = False,
    **env_kwargs: Any,
) -> LQGEnv:
    """:class:`LQGEnv` of :func:`pitch_control_system`; ``env_kwargs`` go to :class:`LQGEnv`.
    Entry point of ``frugalrl/PitchControl-v0``."""
    system = pitch_control_system(dt=dt, goal=goal, noise=noise, equivalent_goal=equivalent_goal)
    return LQGEnv(system=system, **env_kwargs)
