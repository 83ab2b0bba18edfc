"""Expert demonstrations of the shipped IRL example (``examples/irl_scalar_lqg.toml``).

:func:`write_scalar_lqg_demo` writes the ``D_LSTD`` of Fig 3.1 (thesis §3.4.3.1): expert
transitions of the scalar LQG ``A = B = Q = R = 1``, without rewards, as a frugalrl ``.npz``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from frugalrl.data.io import save_npz
from frugalrl.data.types import Triplets
from frugalrl.envs.lqg import BatchedLQG, LQGSystem, optimal_gain

__all__ = ["write_scalar_lqg_demo"]


def write_scalar_lqg_demo(
    path: str | Path,
    *,
    seed: int = 0,
    n_starts: int = 40,
    horizon: int = 5,
    noise_std: float = 0.05,
    gamma_expert: float = 0.9,
) -> Path:
    """Write expert demonstrations of the scalar LQG ``A = B = Q = R = 1`` (§3.4.3.1) to ``path``
    (a frugalrl ``.npz`` of :class:`Triplets`, no rewards): ``n_starts`` initial states U[-1, 1],
    each followed for ``horizon`` steps by the expert ``u = -K s`` optimal at ``gamma_expert``
    with action noise N(0, noise_std²) — the ``D_LSTD`` of Fig 3.1."""
    one = np.ones((1, 1))
    system = LQGSystem(one, one, one, one)
    K = optimal_gain(system, gamma_expert)
    rng = np.random.default_rng(seed)
    sim = BatchedLQG(system)
    s = sim.reset(int(n_starts), rng)
    obs, acts, nxt = [], [], []
    for _ in range(int(horizon)):
        a = -s @ K.T + float(noise_std) * rng.standard_normal((s.shape[0], 1))
        s_next, _ = sim.step(s, a, rng)
        obs.append(s)
        acts.append(a)
        nxt.append(s_next)
        s = s_next
    p = Path(path)
    save_npz(
        p,
        Triplets(np.vstack(obs), np.vstack(acts), np.vstack(nxt)),
        metadata={
            "what": "expert demonstrations of the scalar LQG A = B = Q = R = 1 (thesis §3.4.3.1)",
            "expert_gain": float(K[0, 0]),
            "gamma_expert": float(gamma_expert),
            "n_starts": int(n_starts),
            "horizon": int(horizon),
            "action_noise_std": float(noise_std),
            "seed": int(seed),
        },
    )
    return p
