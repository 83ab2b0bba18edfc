"""Fixtures shared by the environment tests: random stabilizable LQG systems."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from frugalrl.envs import LQGSystem


def random_system(
    rng: np.random.Generator, n: int, m: int, *, noise: float = 0.0, goal: bool = False
) -> LQGSystem:
    """A random LQG with an open-loop unstable ``A`` (generically controllable with random ``B``),
    positive-definite costs, isotropic noise ``noise · I`` and, optionally, a random goal (made an
    equilibrium by choosing it in the range where ``(I - A) x̄ ∈ range(B)``)."""
    A = rng.normal(size=(n, n))
    A *= 1.2 / np.max(np.abs(np.linalg.eigvals(A)))
    B = rng.normal(size=(n, m))
    M = rng.normal(size=(n, n))
    N = rng.normal(size=(m, m))
    Q = M @ M.T + 0.1 * np.eye(n)
    R = N @ N.T + 0.5 * np.eye(m)
    # x̄ = (I - A)⁻¹ B w is an equilibrium with ū = w.
    goal_vec = np.linalg.solve(np.eye(n) - A, B @ rng.normal(size=m)) if goal else np.zeros(n)
    return LQGSystem(A, B, Q, R, noise * np.eye(n), goal_vec)


@pytest.fixture
def make_system() -> Callable[..., LQGSystem]:
    """:func:`random_system` as a fixture (test modules do not import conftest)."""
    return random_system
