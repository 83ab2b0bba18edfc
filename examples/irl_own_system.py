"""Tutorial: sample-aware IRL on your own system, from your own demonstration file (docs/irl.md).

Usage::

    python examples/irl_own_system.py [--quick] [--out DIR] [--seed 0]

The steps, each a function below that you can copy:

1. ``make_demonstrations``: a 2-D linear system nobody tuned for, an expert (the LQR-optimal gain
   of a cost that the IRL never sees) acting with Gaussian action noise, recorded as raw numpy
   arrays, one row per step;
2. ``save_demonstrations``: the raw arrays as a frugalrl ``Trajectories`` file (one episode per
   ``Transitions``; no rewards: they are zeros);
3. ``write_config``: a ``frugalrl irl`` TOML file with only ``[data] path`` and
   ``[reward_features] name = "quadratic"``; everything else is the default;
4. ``solve``: the run exactly as ``frugalrl irl --config irl.toml --out DIR`` does it
   (``load_config``, ``run_config``, ``write_outputs``), printing θ*, γ*, the validation and the
   BC-or-IRL recommendation;
5. ``train_on_learned_reward``: the saved result read back (``IRLResult.load``) and a linear
   Gaussian policy trained by REINFORCE on the learned reward ``r_θ*`` with the learned ``γ*``;
6. ``score``: the trained policy, behavioural cloning (least squares on the demonstrations) and
   the expert, scored by the TRUE cost (closed form of the LQG), as a % gap to the expert's.

Everything is seeded: the same ``--seed`` prints the same numbers. ``--quick`` uses fewer
demonstrations and a smaller REINFORCE budget (a smoke test, not a result).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from frugalrl.data import Trajectories, Transitions, save_npz
from frugalrl.envs.lqg import affine_policy_value, optimal_gain
from frugalrl.envs.lqg_env import LQGEnv
from frugalrl.errors import NotStabilizableError
from frugalrl.irl import IRLResult, fit_expert_policy
from frugalrl.irl.entry import load_config, run_config, write_outputs
from frugalrl.irl.policies import LinearPolicyClass
from frugalrl.rl.policies import LinearGaussianPolicy
from frugalrl.rl.reinforce import ReinforceConfig, reinforce

# -- the system (yours goes here) ------------------------------------------------------------------
A = np.array([[1.0, 0.2], [-0.1, 0.95]])  # a lightly damped oscillator (|eigenvalues| ≈ 0.985)
B = np.array([[0.0], [0.15]])  # one actuator, on the second coordinate only
# The TRUE cost, used only to make the expert and to score at the end; the IRL never sees it.
Q_TRUE = np.array([[1.0, 0.0], [0.0, 0.3]])
R_TRUE = np.array([[0.2]])
GAMMA_EXPERT = 0.9  # the discount the expert is optimal for (and the scoring discount)
ACTION_NOISE = 0.05  # std of the expert's Gaussian action noise in the demonstrations
HORIZON = 10  # steps per demonstrated episode


@dataclass(frozen=True)
class Budget:
    """Sizes of one run."""

    episodes: int
    """Demonstrated episodes (of ``HORIZON`` steps each)."""
    reinforce_samples: int
    """Env steps of the forward learner (REINFORCE)."""


FULL = Budget(episodes=40, reinforce_samples=200_000)
QUICK = Budget(episodes=16, reinforce_samples=20_000)


def make_env() -> LQGEnv:
    """The system as a Gymnasium env: x' = A x + B u, reward -xᵀQx - uᵀRu, x₀ ~ U[-1, 1]²."""
    return LQGEnv(A=A, B=B, Q=Q_TRUE, R=R_TRUE, horizon=HORIZON, dtype=np.float64)


# -- 1. demonstrations as raw arrays ---------------------------------------------------------------
def make_demonstrations(
    env: LQGEnv, episodes: int, seed: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Roll out the noisy expert: raw arrays ``obs (E, H, 2)``, ``acts (E, H, 1)``,
    ``next_obs (E, H, 2)``. In your own use these come from your logs."""
    K = optimal_gain(env.system, GAMMA_EXPERT)  # Riccati (scipy), the expert u = -K x
    rng = np.random.default_rng(seed)
    obs = np.zeros((episodes, HORIZON, 2))
    acts = np.zeros((episodes, HORIZON, 1))
    next_obs = np.zeros((episodes, HORIZON, 2))
    for e in range(episodes):
        x, _ = env.reset(seed=seed * 10_000 + e)
        for t in range(HORIZON):
            u = -K @ x + ACTION_NOISE * rng.standard_normal(1)
            x_next, _, _, _, _ = env.step(u)
            obs[e, t], acts[e, t], next_obs[e, t] = x, u, x_next
            x = x_next
    return obs, acts, next_obs


# -- 2. the demonstration file ---------------------------------------------------------------------
def save_demonstrations(
    path: Path, obs: np.ndarray, acts: np.ndarray, next_obs: np.ndarray
) -> Trajectories:
    """One ``Transitions`` per episode: no rewards (zeros), never terminated, truncated (time
    limit) at the last step."""
    episodes = []
    for o, a, o2 in zip(obs, acts, next_obs, strict=True):
        h = len(o)
        truncated = np.zeros(h, dtype=bool)
        truncated[-1] = True
        episodes.append(Transitions(o, a, np.zeros(h), o2, np.zeros(h, dtype=bool), truncated))
    data = Trajectories(tuple(episodes))
    save_npz(path, data, metadata={"source": "examples/irl_own_system.py", "horizon": HORIZON})
    return data


# -- 3. the configuration --------------------------------------------------------------------------
CONFIG = """\
[data]
path = "demos.npz"          # relative to this file

[reward_features]           # φ(s, a): every quadratic monomial of [s; a]
name = "quadratic"
"""


def write_config(folder: Path) -> Path:
    """``irl.toml`` next to ``demos.npz``: all else default (θ on the unit ball, the gradient
    outer loop from a concave cost, ψ quadratic with linear and constant terms, affine learner,
    the held-out comparison with BC)."""
    path = folder / "irl.toml"
    path.write_text(CONFIG, encoding="utf-8")
    return path


# -- 4. solve, as `frugalrl irl --config irl.toml --out DIR` ---------------------------------------
def solve(config: Path, out_dir: Path) -> float:
    """Load, solve, write and print the result line; returns the wall time of the solve (s)."""
    cfg = load_config(config)
    t0 = time.perf_counter()
    out = run_config(cfg, progress=True)  # the solve, then the held-out solve of [compare]
    seconds = time.perf_counter() - t0
    write_outputs(cfg, out, out_dir)
    r = out.result
    print(f"theta* = {np.round(r.theta, 4).tolist()}")
    print(f"  reward features: {list(r.reward_features.names) if r.reward_features else None}")
    print(f"gamma* = {r.gamma:.4g}, eta* = {np.round(r.eta, 4).tolist()}, F* = {r.value:.4g}")
    print(f"outer loop: converged = {r.converged} ({r.stop_reason})")
    print(f"validation: {'not validated' if r.validation is None else r.validation.message}")
    if out.comparison is not None:
        print(f"[compare] recommendation: {out.comparison.recommendation}")
    else:
        print(f"[compare] {out.comparison_note}")
    print(f"solve wall time (both solves): {seconds:.1f} s")
    return seconds


# -- 5. train a policy on the learned reward -------------------------------------------------------
def train_on_learned_reward(
    env: LQGEnv, result: IRLResult, samples: int, seed: int
) -> LinearGaussianPolicy:
    """REINFORCE (a linear Gaussian policy u ~ N(W x, 0.3²)) on ``r_θ*`` with ``γ*``.

    The env's own reward is not used for learning; ``reward_fn`` replaces it. (For a Gymnasium
    learner instead, ``learned_reward_wrapper(env, result)`` returns the env with this reward.)
    """
    reward = result.reward_function()  # r_θ*(s, a) = φ(s, a)ᵀθ*, batched; reward.gamma = γ*
    # Trajectories as long as the learned discount's effective horizon 1/(1 - γ*) (at most 20):
    # with γ* = 0 the return is the first reward, and one step per trajectory is all it uses.
    horizon = min(20, max(1, round(1.0 / (1.0 - result.gamma))))
    config = ReinforceConfig(
        sample_budget=samples,
        horizon=horizon,
        trajectories_per_update=50,
        gamma=result.gamma,
        learning_rate=0.02,
        optimizer="adam",
        estimator="gpomdp",
        eval_gamma=GAMMA_EXPERT,
    )
    policy = LinearGaussianPolicy(n_features=2, action_dim=1, std=np.full(1, 0.3))
    run = reinforce(
        env.simulator,  # the vectorized twin of the env (same system and initial box)
        policy,
        config,
        seed=seed,
        reward_fn=lambda s, a, s_next: reward(s, a),
    )
    return run.policy


# -- 6. score by the true cost ---------------------------------------------------------------------
def true_cost(env: LQGEnv, K: np.ndarray, k: np.ndarray | None = None) -> float:
    """Expected discounted TRUE cost ``E[Σ γᵗ (xᵀQx + uᵀRu)]`` of ``u = -K x + k`` from
    ``x₀ ~ U[-1, 1]²`` (closed form, γ = GAMMA_EXPERT); inf if it does not stabilize."""
    try:
        H = affine_policy_value(env.system, K, GAMMA_EXPERT, k).H
    except NotStabilizableError:
        return float("inf")
    # E[x x^T] = I/3 and E[x] = 0 under U[-1, 1]²
    return float(-(np.trace(H[:2, :2]) / 3.0 + H[2, 2]))


def score(env: LQGEnv, demos: Trajectories, trained: LinearGaussianPolicy) -> dict[str, float]:
    """True costs of the expert, BC and the IRL-trained policy; prints each as a % gap."""
    flat = demos.flatten()
    bc = fit_expert_policy(flat.obs, flat.acts, LinearPolicyClass.identity(2, 1, offset=True))
    M = bc.policy_class.matrix(bc.eta)  # u = M [x; 1]
    costs = {
        "expert": true_cost(env, optimal_gain(env.system, GAMMA_EXPERT)),
        "BC": true_cost(env, -M[:, :2], M[:, 2]),
        "IRL + REINFORCE": true_cost(env, -trained.gain),
    }
    for name, c in costs.items():
        gap = 100.0 * (c / costs["expert"] - 1.0)
        print(f"true cost {name:>15}: {c:.5f} ({gap:+.2f} % vs the expert)")
    return costs


def main(argv: list[str] | None = None) -> dict[str, float]:
    """Entry point; returns the true costs."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small budget (a smoke test)")
    ap.add_argument("--out", default="irl-own-system", help="output folder")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    budget = QUICK if args.quick else FULL
    folder = Path(args.out)
    folder.mkdir(parents=True, exist_ok=True)
    env = make_env()
    t0 = time.perf_counter()
    obs, acts, next_obs = make_demonstrations(env, budget.episodes, args.seed)
    demos = save_demonstrations(folder / "demos.npz", obs, acts, next_obs)
    print(f"wrote {folder / 'demos.npz'}: {len(demos)} episodes, {len(demos.flatten())} steps")
    config = write_config(folder)
    solve(config, folder / "irl-out")
    result = IRLResult.load(folder / "irl-out" / "irl_result")
    trained = train_on_learned_reward(env, result, budget.reinforce_samples, args.seed)
    print(f"trained gain W = {np.round(trained.gain, 4).tolist()} (u = W x)")
    print(f"expert  gain   = {np.round(-optimal_gain(env.system, GAMMA_EXPERT), 4).tolist()}")
    costs = score(env, demos, trained)
    print(f"total wall time: {time.perf_counter() - t0:.1f} s")
    return costs


if __name__ == "__main__":
    main()
