"""Continuous Mountain Car's equations as a batched numpy simulator (issues 16 and 17).

:class:`MountainCarSim` is ``MountainCarContinuous-v0``'s step (Gymnasium 1.x,
``gymnasium/envs/classic_control/continuous_mountain_car.py``) on whole batches, with the engine
power as a parameter. With the env's own power (:data:`MOUNTAIN_CAR_POWER`, 0.0015) it predicts
the env's next states to float32 rounding (``tests/experiments/test_control_budget.py``); with
another power it is a *wrong simulator*, the source that
:func:`frugalrl.transfer.fit_source_correction` corrects by a few real rows
(``benchmarks/control_sim_to_real.py``, the ``control-budget`` experiment). It has
``predict(obs, acts)``, so it is a :class:`frugalrl.models.Predictor` and MPC plans on it
directly.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from frugalrl._validation import FloatArray
from frugalrl.errors import ParameterError, ShapeError

__all__ = ["MOUNTAIN_CAR_POWER", "MountainCarSim"]

MOUNTAIN_CAR_POWER = 0.0015
"""``MountainCarContinuous-v0``'s engine power (``env.unwrapped.power``)."""

_MIN_X, _MAX_X, _MAX_SPEED, _GRAVITY = -1.2, 0.6, 0.07, 0.0025


class MountainCarSim:
    """``MountainCarContinuous-v0``'s equations in numpy, batched, with engine power ``power``.

    ``v' = clip(v + clip(a, −1, 1) · power − 0.0025 cos 3x, ±0.07)``, ``x' = clip(x + v', −1.2,
    0.6)``, and ``v' = 0`` where the car is at the left wall moving left — the env's step
    without its reward and termination (the task, :func:`frugalrl.models.task_for`, holds those).
    """

    def __init__(self, power: float = MOUNTAIN_CAR_POWER) -> None:
        power = float(power)
        if not np.isfinite(power) or power <= 0:
            raise ParameterError(f"power must be a positive finite number, got {power!r}")
        self.power = power

    def __repr__(self) -> str:
        return f"MountainCarSim(power={self.power!r})"

    def predict(self, obs: ArrayLike, acts: ArrayLike) -> FloatArray:
        """Next states ``(x', v')`` of (n, 2) states and (n, 1) actions."""
        o = np.asarray(obs, dtype=np.float64)
        u = np.asarray(acts, dtype=np.float64)
        if o.ndim != 2 or o.shape[1] != 2 or u.ndim != 2 or u.shape != (o.shape[0], 1):
            raise ShapeError(
                f"MountainCarSim needs (n, 2) states and (n, 1) actions, got {o.shape} and "
                f"{u.shape}"
            )
        a = np.clip(u[:, 0], -1.0, 1.0)
        x, v = o[:, 0], o[:, 1]
        v = np.clip(v + a * self.power - _GRAVITY * np.cos(3 * x), -_MAX_SPEED, _MAX_SPEED)
        x = np.clip(x + v, _MIN_X, _MAX_X)
        v = np.where((x == _MIN_X) & (v < 0), 0.0, v)
        return np.stack([x, v], axis=1)
