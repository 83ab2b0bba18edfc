"""Tutorial: transfer from your simulator to your machine, from your own files (docs/transfer.md).

Usage::

    python examples/transfer_own_system.py [--quick] [--out DIR] [--seed 0] [--gaan]

The setting: a simulator that you can run as much as you like (here Pendulum-v1 as shipped),
and a real machine that is the same kind of system with other physics (here a pendulum with
gravity 14 instead of 10, standing in for a heavier arm or a weaker motor), on which you logged
only ``L`` transitions. The steps, each a function below that you can copy:

1. ``simulate_source``: many rows of the simulator, as raw numpy arrays (states set uniformly
   over the state box, one uniform torque each: a simulator can be put in any state);
2. ``log_target``: a few short random-torque episodes of the machine from its own resets, as raw
   arrays with the episode ends (in your own use these come from your logs);
3. ``save_files``: the arrays as frugalrl files (``Triplets`` for the source, one
   ``Transitions`` per episode for the target, so the target is split by episode). The target's
   metadata may name a simulator of the machine with its physics (``env_id`` + ``env_kwargs``):
   for an env whose observation is its state (Mountain Car, CartPole, MuJoCo) the report then
   adds a uniform-box test, after checking the rows against that simulator; Pendulum's
   observation (cos θ, sin θ, θ̇) is not its state, so here the report says why it has none;
4. ``transfer``: the run exactly as ``frugalrl transfer --source source.npz --target target.npz
   --out DIR --method ...`` does it (:func:`frugalrl.transfer.entry.run_transfer`), printing
   each candidate's held-out error and the recommendation made on validation data alone;
5. ``box_errors``: every saved candidate scored on states uniform over the whole state box, the
   truth from the machine's exact equations (``ExactMachine``; a check you can make only with a
   simulator of the machine);
6. ``control``: the recommended model read back (``load_predictor(DIR / "model")``) and the best
   target-only model beside it, each driving CEM model-predictive control on the real machine
   (:class:`frugalrl.control.MPCPolicy`), scored by the real swing-up return, beside the same
   planner on the machine's exact equations (what a perfect model would give).

By default the cheap same-space methods run (pooling, the source model with a linear or MLP
correction, the source model fine-tuned). ``--gaan`` adds the thesis's GAAN mapping and the
mapping used as a prior (``--method auto``; about 5 more minutes on one core at Table 4.2's
settings). Everything is seeded: the same ``--seed`` prints the same numbers on one machine.
``--quick`` uses fewer rows, shorter training and one short control episode (a smoke test, not
a result).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from frugalrl.control import MPCPolicy, PlannerConfig, run_episodes, summarize_episodes
from frugalrl.data import Trajectories, Transitions, Triplets, save_npz
from frugalrl.models import load_predictor
from frugalrl.models.tasks import pendulum_task
from frugalrl.transfer.entry import run_transfer

TARGET_PHYSICS: dict[str, Any] = {"g": 14.0}
"""The machine's physics: what distinguishes it from the simulator (unknown to the models)."""
EPISODE_STEPS = 20
"""Steps per logged target episode (random torques from the machine's reset)."""
CHEAP_METHODS = ("pooling", "residual", "residual-mlp", "finetune")
"""The same-space methods: a source with the target's state and action dimensions."""


# -- 1. the simulator's rows -----------------------------------------------------------------------
def simulate_source(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``n`` simulator rows: states uniform over θ ∈ [−π, π], θ̇ ∈ [−8, 8], uniform torques in
    [−2, 2], one step each. Raw arrays ``obs (n, 3)``, ``acts (n, 1)``, ``next_obs (n, 3)``."""
    rng = np.random.default_rng(seed)
    env = gym.make("Pendulum-v1")
    env.reset(seed=seed)
    pendulum: Any = env.unwrapped
    obs, acts, next_obs = np.zeros((n, 3)), rng.uniform(-2.0, 2.0, (n, 1)), np.zeros((n, 3))
    for i in range(n):
        pendulum.state = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-8.0, 8.0)])
        obs[i] = pendulum._get_obs()
        next_obs[i] = env.step(acts[i])[0]
    env.close()
    return obs, acts, next_obs


# -- 2. the machine's log --------------------------------------------------------------------------
def log_target(rows: int, seed: int) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Episodes of ``EPISODE_STEPS`` uniform torques from the machine's own reset, at least
    three (the split needs whole episodes for training, validation and the held-out report):
    one ``(obs, acts, next_obs)`` triple of raw arrays per episode."""
    rng = np.random.default_rng(seed)
    env = gym.make("Pendulum-v1", **TARGET_PHYSICS)
    episodes = []
    for e in range(max(3, rows // EPISODE_STEPS)):
        o, _ = env.reset(seed=seed * 1_000 + e)
        obs, acts, next_obs = [], [], []
        for _ in range(EPISODE_STEPS):
            a = rng.uniform(-2.0, 2.0, 1)
            o2 = env.step(a)[0]
            obs.append(o)
            acts.append(a)
            next_obs.append(o2)
            o = o2
        episodes.append((np.array(obs), np.array(acts), np.array(next_obs)))
    env.close()
    return episodes


# -- 3. the files ----------------------------------------------------------------------------------
def save_files(
    folder: Path,
    source: tuple[np.ndarray, np.ndarray, np.ndarray],
    target: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
) -> tuple[Path, Path]:
    """``source.npz`` (``Triplets``: no rewards, no episodes) and ``target.npz`` (one
    ``Transitions`` per episode: rewards are not used, zeros; truncated at the last step)."""
    folder.mkdir(parents=True, exist_ok=True)
    src, tgt = folder / "source.npz", folder / "target.npz"
    save_npz(src, Triplets(*source), metadata={"env_id": "Pendulum-v1"})
    episodes = []
    for o, a, o2 in target:
        h = len(o)
        truncated = np.zeros(h, dtype=bool)
        truncated[-1] = True
        episodes.append(Transitions(o, a, np.zeros(h), o2, np.zeros(h, dtype=bool), truncated))
    save_npz(
        tgt,
        Trajectories(tuple(episodes)),
        metadata={"env_id": "Pendulum-v1", "env_kwargs": TARGET_PHYSICS},
    )
    return src, tgt


# -- 4. transfer, as `frugalrl transfer --source ... --target ... --out DIR --method ...` ----------
def transfer(
    src: Path, tgt: Path, out: Path, *, methods: tuple[str, ...], seed: int, quick: bool
) -> dict[str, Any]:
    """Run the transfer and print the held-out table and the recommendation; returns the
    report (``out/results.json``)."""
    overrides = {"autoencoder.epochs": "3", "adversarial_iterations": "1"} if quick else None
    t0 = time.perf_counter()
    report = run_transfer([src], tgt, out, methods=methods, seed=seed, overrides=overrides)
    split = report["target"]
    print(
        f"transfer: {time.perf_counter() - t0:.1f} s; target rows train / validation / held-out "
        f"= {split['train_rows']} / {split['validation_rows']} / {split['held_out_rows']}"
    )
    for label, err in sorted(report["errors"].items(), key=lambda kv: kv[1]["median"]):
        mark = "  <- recommended" if label == report["recommended_model"] else ""
        print(f"  {label:42s} held-out median squared error (normalized) {err['median']:.3g}{mark}")
    for warning in report["warnings"]:
        print(f"  warning: {warning}")
    return report


# -- 5. control the real machine with the models ---------------------------------------------------
class ExactMachine:
    """The machine's own equations (Pendulum-v1's step with ``TARGET_PHYSICS``), batched: a
    reference that shows what the planner reaches with a perfect model. You will not have it
    for a real machine; here it separates the model's share of a poor return from the
    planner's."""

    def predict(self, obs: np.ndarray, acts: np.ndarray) -> np.ndarray:
        o, u = np.asarray(obs, dtype=np.float64), np.clip(np.asarray(acts)[:, 0], -2.0, 2.0)
        th, thdot = np.arctan2(o[:, 1], o[:, 0]), o[:, 2]
        g, m, length, dt = TARGET_PHYSICS["g"], 1.0, 1.0, 0.05
        accel = 3 * g / (2 * length) * np.sin(th) + 3.0 / (m * length**2) * u
        new_thdot = np.clip(thdot + accel * dt, -8.0, 8.0)
        new_th = th + new_thdot * dt
        return np.stack([np.cos(new_th), np.sin(new_th), new_thdot], axis=1)


def box_errors(out: Path, report: dict[str, Any], *, seed: int) -> dict[str, float]:
    """Every saved candidate on 20 000 states uniform over θ ∈ [−π, π], θ̇ ∈ [−8, 8] × uniform
    torques, the truth from the exact equations: median one-step Euclidean error in observation
    units, printed. Data the run never saw, far beyond the logged rows' range."""
    rng = np.random.default_rng(10_000 + seed)
    th, thdot = rng.uniform(-np.pi, np.pi, 20_000), rng.uniform(-8.0, 8.0, 20_000)
    obs = np.stack([np.cos(th), np.sin(th), thdot], axis=1)
    acts = rng.uniform(-2.0, 2.0, (20_000, 1))
    truth = ExactMachine().predict(obs, acts)
    errors = {}
    for label, folder in report["outputs"]["candidates"].items():
        pred = load_predictor(out / folder).predict(obs, acts)
        errors[label] = float(np.median(np.linalg.norm(pred - truth, axis=1)))
    print("uniform-box one-step error (observation units; truth from the exact equations):")
    for label, err in sorted(errors.items(), key=lambda kv: kv[1]):
        mark = "  <- recommended" if label == report["recommended_model"] else ""
        print(f"  {label:42s} {err:.4f}{mark}")
    return errors


def control(out: Path, report: dict[str, Any], *, seed: int, quick: bool) -> dict[str, float]:
    """CEM MPC on the recommended model, on the best target-only model and on the exact
    equations, the same seeded resets of the real machine for all three; returns each one's
    mean real return."""
    steps = 40 if quick else 200
    episodes = 1 if quick else 3
    planner = PlannerConfig(horizon=30, samples=100, iterations=3, elites=10)
    task = pendulum_task(max_episode_steps=steps)
    candidates = report["outputs"]["candidates"]
    models: dict[str, Any] = {
        "recommended": load_predictor(out / "model"),
        "best target-only": load_predictor(out / candidates[report["best_target_only"]]),
        "exact equations (reference)": ExactMachine(),
    }
    returns = {}
    for role, model in models.items():
        policy = MPCPolicy(model, task, planner, seed=seed)
        env = gym.make("Pendulum-v1", max_episode_steps=steps, **TARGET_PHYSICS)
        batch = run_episodes(policy, env, episodes, seed=seed)
        env.close()
        summary = summarize_episodes(batch, can_terminate=False)
        returns[role] = float(summary["mean_return"])
        each = ", ".join(f"{r:.1f}" for r in summary["returns"])
        print(f"  MPC on the {role} model: mean real return {returns[role]:.1f} ({each})")
    return returns


def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true", help="a smoke test, not a result")
    p.add_argument("--out", type=Path, default=Path("transfer-own-system"))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--gaan", action="store_true", help="also the GAAN (--method auto)")
    p.add_argument("--target-rows", type=int, default=200, help="L, the machine's budget")
    a = p.parse_args(argv)
    source_rows, target_rows = (1_000, 80) if a.quick else (10_000, a.target_rows)
    source = simulate_source(source_rows, a.seed)
    target = log_target(target_rows, a.seed + 1)
    src, tgt = save_files(a.out, source, target)
    methods = ("auto",) if a.gaan else CHEAP_METHODS
    report = transfer(src, tgt, a.out / "run", methods=methods, seed=a.seed, quick=a.quick)
    box = box_errors(a.out / "run", report, seed=a.seed)
    returns = control(a.out / "run", report, seed=a.seed, quick=a.quick)
    return {"report": report, "box_errors": box, "returns": returns}


if __name__ == "__main__":
    main()
