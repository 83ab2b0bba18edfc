"""``tl-physics-shift``: transfer where the target budget bites (issue 17 part 2; indicative).

Five source → target pairs (:data:`SHIFT_TITLES`). Three Pendulum pairs: the source is the
standard Pendulum-v1 (g = 10, m = 1), each target Pendulum-v1 with changed physics
(:data:`SHIFTS`: ``g11`` g = 11, a small shift; ``g14`` g = 14, a large one; ``m1.3`` mass 1.3 —
Pendulum-v1's constructor takes only g, so the mass is set on ``env.unwrapped`` after
``gymnasium.make``). One MuJoCo pair, ``ip-pole3``: InvertedPendulum-v5 with a 3× heavier pole
(set on the MuJoCo model after ``make``) from the standard one (needs the ``[mujoco]`` extra; a
clear error without it). In these four the source and target share their state and action
spaces, so no mapping is needed: the source model only has to be told how the target differs
(:mod:`frugalrl.transfer.corrections`). One cross-domain pair, ``mc-power``: continuous Mountain
Car with power 0.0025 from the standard Pendulum-v1; the source rows reach the target through
the thesis's GAAN (Algorithm 3, Table 4.2's settings, :func:`gaan_mapped_rows`) fitted on the
``L`` target rows, and the same five transfer models are made from the mapped rows
(:data:`CROSS_TRANSFER`; the thesis's mix is the pooled one); the library's two other mappings
(``mapping_priors``: the structured affine map and the Gromov–Wasserstein correspondence) are
used as the prior the same way, alone and corrected by the target rows (:data:`PRIOR_MODELS`).

A unit is (shift, seed). It fits the source Δs MLP once, on ``source_rows`` source rows from
states uniform over θ ∈ [−π, π], θ̇ ∈ [−8, 8] × uniform torques, and reuses it at every target
budget ``L``. The ``L`` target rows are the first ``L`` rows of one random-exploration pool of
the target (episodes of ``target_episode_length`` uniform torques from the env's own reset), so
the sets are nested. At each ``L`` the models are:

- target only: persistence, linear least squares, a Δs MLP (``PredictorSpec("mlp_delta")``),
  linear least squares + an MLP residual (``"linear_residual"``) and a bootstrap ensemble of
  five Δs MLPs — every target-only class of the protocol;
- transfer: the source Δs MLP alone (zero-shot), pooling (one Δs MLP on source + target rows,
  :func:`~frugalrl.transfer.fit_pooled`), the source with a linear and with an MLP correction
  (:func:`~frugalrl.transfer.fit_source_correction`), the source fine-tuned on the target rows
  (:func:`~frugalrl.transfer.fit_finetuned`);
- the ceiling: a Δs MLP on ``ceiling_rows`` target rows from the uniform box (once per unit).

Three test sets of ``test_rows`` rows each, all from the target simulator and never used for
training or for any choice: ``uniform_box`` (as the training box), ``random_exploration`` (from
the target's reset, same episode length, its own seed) and ``task_trajectories`` (the states
along real swing-up episodes in the target env of :func:`swingup_torque`, an energy-shaping
controller with a PD catch near the top that knows the target's g and m; the actions at those
states are uniform torques, not the controller's — its torques are mostly saturated at ±2, so
its own actions would test only the extremes of the action range; a swing-up spends most of its
200 steps held near the top, where sin θ ≈ 0 and a change of g or m matters little, so the
source model alone is accurate there: 0.0058 against 0.20 on the box, g = 14, seed 0). The
metric is the median Euclidean one-step error in observation units.

Control (``control_episodes`` > 0): at ``L = control_size`` only, CEM MPC (horizon 30) on the
real target env with (a) the best transfer model, (b) the best target-only model — "best"
chosen on a validation split of the ``L`` rows (the last ``validation_fraction`` of the target
episodes; :func:`validation_split`), never on a test set: the candidates are refitted on the
rest, scored on it, and the chosen class's model on all ``L`` rows plans — and (c) the ceiling
model; all three face the same seeded episodes. Planning costs 100-190 ms per control step
here with the documented settings (300 samples × 4 iterations; ``docs/control.md``), i.e.
20-40 s per 200-step episode, so the defaults plan with 100 samples × 3 iterations (≈ 4× fewer
model steps; on a Δs MLP of 10 000 g = 14 rows the same three episodes returned −118, −340,
−216 with them and −118, −342, −214 with 300 × 4) and 2 episodes per model.

Per pair, the rows: the Pendulum pairs as above; ``ip-pole3`` draws its source rows, its box
test and its ceiling rows from :data:`IP_BOX` (MuJoCo ``set_state``), its task test from
balancing episodes of an LQR controller that knows the target (:func:`lqr_gain` on 2 000 box
rows, action noise 0.5), and controls episodes of :data:`IP_CONTROL_STEPS` steps; ``mc-power``
draws its box test and ceiling rows from Mountain Car's observation box, its task test from
energy-pumping episodes, and plans with the recorded ``height`` shaping (``docs/control.md``).

Cost, measured here for the Pendulum pairs (``--seeds 1 --set shifts=…``, one core, the machine
shared with other jobs): one full unit took 171 s for m = 1.3 with the default 2 episodes per
model (119 s of fits — the source, the ceiling and six pooled ≈ 10 000-row fits dominate — and
53 s of MPC at 31 ms per control step) and 277 s for g = 14 with 3 episodes (≈ 190 s of fits on
a busier machine, ≈ 87 s of MPC: 84 ms per step on the MLP-corrected model chosen there, 31 ms
on a plain Δs MLP). The ``mc-power`` unit fits a Table-4.2 GAAN at every ``L`` and once more
for the validation split (six fits on 10 000 source rows) and maps the source by the structured
and GW mappings, so it costs many times a Pendulum unit. In the full run at the current defaults
(2 workers) a Pendulum or MuJoCo unit took 164–221 s and an ``mc-power`` unit 2 793–3 410 s;
``docs/transfer.md`` gives the breakdown.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from frugalrl.config import Count, Epochs, NonNegativeInt, Rows, UnitFraction
from frugalrl.errors import ConfigError
from frugalrl.evaluation.plotting import band_figure
from frugalrl.evaluation.stats import CurveStats, seed_ci, seed_ci_label
from frugalrl.experiments.base import (
    Aggregation,
    Experiment,
    Outcome,
    Unit,
    UnitContext,
    UnitResult,
    register,
)
from frugalrl.experiments.transfer_common import derive_seed, gaan_with_epochs, settings_note
from frugalrl.experiments.verdicts import Verdict

if TYPE_CHECKING:
    import gymnasium as gym

    from frugalrl.data.types import Triplets
    from frugalrl.models import PredictorSpec
    from frugalrl.models.predictors import Predictor

__all__ = [
    "CEILING",
    "CROSS_MODELS",
    "CROSS_TRANSFER",
    "ENSEMBLE_SIZE",
    "MAPPING_PRIORS",
    "MODELS",
    "PRIOR_MODELS",
    "PRIOR_TITLES",
    "SHIFTS",
    "TARGET_ONLY",
    "TEST_SETS",
    "TRANSFER",
    "PhysicsShiftConfig",
    "PhysicsShiftStats",
    "PhysicsShiftVerdict",
    "cross_models",
    "gaan_mapped_rows",
    "make_inverted_pendulum",
    "make_mountain_car",
    "make_pendulum",
    "mapped_rows",
    "pair",
    "physics_shift_verdict",
    "prior_labels",
    "shift_data",
    "source_rows",
    "swingup_torque",
    "validation_split",
]

ShiftName = Literal["g11", "g14", "m1.3", "ip-pole3", "mc-power"]
SHIFTS: dict[str, tuple[float, float]] = {
    "g11": (11.0, 1.0),
    "g14": (14.0, 1.0),
    "m1.3": (10.0, 1.3),
}
"""Pendulum shift name → (g, m) of the target Pendulum-v1 (the source is g = 10, m = 1)."""
IP_POLE_MASS = 3.0
"""``ip-pole3``: the target InvertedPendulum-v5's pole mass, × the standard one."""
MC_POWER = 0.0025
"""``mc-power``: the target Mountain Car's engine power (the standard one is 0.0015)."""
SHIFT_TITLES = {
    "g11": "g = 11 (small shift)",
    "g14": "g = 14 (large shift)",
    "m1.3": "m = 1.3",
    "ip-pole3": "InvertedPendulum-v5, pole mass ×3",
    "mc-power": "Pendulum → Mountain Car, power 0.0025 (cross-domain)",
}
CROSS_DOMAIN = frozenset({"mc-power"})
"""Shifts whose source lives in other spaces than the target: the source rows reach the target
through the thesis's GAAN mapping (Algorithm 3), fitted on the L target rows."""
TASK = "Pendulum-v1"
IP_ID = "InvertedPendulum-v5"
MC_ID = "MountainCarContinuous-v0"
IP_BOX = np.array([[-1.0, 1.0], [-0.2, 0.2], [-2.0, 2.0], [-4.0, 4.0]])
"""Bounds of InvertedPendulum's ``(x, θ, ẋ, θ̇)`` for its source rows and its box test (θ within
the env's termination angle; ``benchmarks/transfer_mujoco.py``'s box)."""
IP_CONTROL_STEPS = 300
"""Step limit of the InvertedPendulum control episodes (the env's own is 1000; 300 steps keep
a unit's MPC near the Pendulum's cost; the return counts the steps balanced)."""

TARGET_ONLY: tuple[str, ...] = (
    "persistence",
    "linear LS",
    "Δs MLP (target)",
    "linear + residual MLP (target)",
    "Δs ensemble (target)",
)
"""Models that see only the L target rows (persistence sees none): every target-only class of
the library's protocol (``PredictorSpec`` kinds ``linear``, ``mlp_delta``, ``linear_residual``
and a bootstrap ensemble of :data:`ENSEMBLE_SIZE` Δs MLPs)."""
ENSEMBLE_SIZE = 5
"""Members of the target-only bootstrap ensemble of Δs MLPs (the protocol's)."""
TRANSFER: tuple[str, ...] = (
    "source Δs MLP alone",
    "pooling (source + target)",
    "source + linear correction",
    "source + MLP correction",
    "source fine-tuned",
)
"""Models that use the source rows (the source model alone is zero-shot transfer)."""
CROSS_TRANSFER: tuple[str, ...] = (
    "GAAN-mapped source model alone",
    "GAAN mix (target + mapped rows)",
    "GAAN mapping + linear correction",
    "GAAN mapping + MLP correction",
    "GAAN-mapped model fine-tuned",
)
"""The transfer models of a cross-domain shift, one per :data:`TRANSFER` model in the same
order, made the same way from the GAAN-mapped source rows instead of the raw ones (the mapping
as the prior, corrected by the target rows; the thesis's mix is the pooled one)."""
MappingPriorKind = Literal["structured", "gw"]
MAPPING_PRIORS: tuple[MappingPriorKind, ...] = ("structured", "gw")
"""The library's other mappings (``frugalrl transfer --method structured|gw``), used as the
prior of a cross-domain shift beside the GAAN (``mapping_priors``; :func:`mapped_rows`)."""
PRIOR_TITLES: dict[str, str] = {"structured": "structured", "gw": "GW"}
"""How a mapping kind of :data:`MAPPING_PRIORS` is named in the model labels."""
PRIOR_MODELS: tuple[str, ...] = (
    "mapped model alone",
    "mapping + linear correction",
    "mapping + MLP correction",
)
"""The models made of each prior mapping's rows: a Δs MLP fitted on them, alone and corrected
by the L target rows (the GAAN's ``CROSS_TRANSFER`` models 0, 2 and 3 with another mapping)."""


def prior_labels(kinds: Sequence[str] = MAPPING_PRIORS) -> tuple[str, ...]:
    """The model labels of the prior mappings ``kinds``: ``"structured mapped model alone"``,
    ``"GW mapping + MLP correction"``, … (kind-major, :data:`PRIOR_MODELS` order)."""
    return tuple(f"{PRIOR_TITLES[k]} {m}" for k in kinds for m in PRIOR_MODELS)


MODELS: tuple[str, ...] = TARGET_ONLY + TRANSFER
"""The models of a same-space shift, in table order."""
CROSS_MODELS: tuple[str, ...] = TARGET_ONLY + CROSS_TRANSFER + prior_labels()
"""The models of a cross-domain shift at the default ``mapping_priors``, in table order."""
CEILING = "ceiling (Δs MLP, many target rows)"
TEST_SETS: tuple[str, ...] = ("uniform_box", "random_exploration", "task_trajectories")
"""The test sets, in table order; the verdict uses ``uniform_box``."""
HALVING_RATIO = 0.5
"""The aim: the best transfer model's box error at most this × the best target-only model's."""
HALVING_MAX_L = 200
"""The aim is looked for at target budgets L ≤ this."""
CONTROL_TOLERANCE = 0.1
"""The control line: the transfer model's MPC return within this fraction of the ceiling's."""


@dataclass(frozen=True)
class PhysicsShiftConfig:
    """Settings of ``tl-physics-shift`` (issue 17 part 2; no thesis figure)."""

    shifts: tuple[ShiftName, ...] = ("g11", "g14", "m1.3", "ip-pole3", "mc-power")
    """Source → target pairs (:data:`SHIFT_TITLES`): Pendulum-v1 with ``g11`` (g = 11),
    ``g14`` (g = 14), ``m1.3`` (m = 1.3) from the standard one; ``ip-pole3``: MuJoCo
    InvertedPendulum-v5 with a 3× heavier pole from the standard one (needs ``[mujoco]``);
    ``mc-power``: continuous Mountain Car with power 0.0025 from the standard Pendulum-v1
    (cross-domain, through the GAAN mapping)."""
    source_rows: Rows = 10_000
    """Rows of the standard Pendulum-v1 from the uniform box (θ ∈ [−π, π], θ̇ ∈ [−8, 8],
    uniform torques), for the source model and pooling."""
    target_sizes: tuple[Rows, ...] = (20, 50, 100, 200, 300)
    """Target budgets ``L`` (x axis), strictly increasing; the first ``L`` rows of one
    random-exploration pool of the target."""
    target_episode_length: Count = 20
    """Steps per random-exploration episode of the target rows and of the ``random_exploration``
    test set (uniform torques from the env's own reset)."""
    ceiling_rows: Rows = 10_000
    """Target rows from the uniform box of the ceiling Δs MLP."""
    test_rows: Rows = 5000
    """Rows of each of the three test sets (from the target simulator, own seeds)."""
    transition_epochs: Epochs = 100
    """Training epochs of every Δs MLP (source, target, pooling, ceiling, MLP correction,
    fine-tuning); the rest is Table 4.2's (lr 0.001, batch 100)."""
    validation_fraction: UnitFraction = 0.2
    """Fraction of the target episodes (the last ones) held out to choose the best transfer and
    the best target-only model for control; with one episode, the last rows."""
    control_episodes: NonNegativeInt = 2
    """Real target-env MPC episodes per model at ``L = control_size`` (the same seeded resets for
    every model); 0 disables control. Two keep a full run near an hour (module docstring)."""
    control_size: Rows = 200
    """The target budget ``L`` of the control comparison (one of ``target_sizes``)."""
    control_horizon: Count = 30
    """CEM planning horizon (``docs/control.md``'s Pendulum setting)."""
    control_samples: Count = 100
    """CEM candidate sequences per iteration (``PlannerConfig``'s default is 300; fewer keep a
    full run near an hour)."""
    control_iterations: Count = 3
    """CEM refinements per control step (``PlannerConfig``'s default is 4)."""
    disc_pretrain_epochs: Epochs = 23
    """``mc-power``'s GAAN: discriminator pre-training epochs (Table 4.2: 23)."""
    disc_adversarial_epochs: Epochs = 18
    """``mc-power``'s GAAN: discriminator epochs per adversarial iteration (Table 4.2: 18)."""
    autoencoder_epochs: Epochs = 68
    """``mc-power``'s GAAN: autoencoder epochs per adversarial iteration (Table 4.2: 68)."""
    adversarial_iterations: Count = 20
    """``mc-power``'s GAAN: iterations of Algorithm 3's loop (Table 4.2: 20); its transition
    model ``T̂_T`` trains ``transition_epochs`` epochs."""
    mapping_priors: tuple[MappingPriorKind, ...] = MAPPING_PRIORS
    """``mc-power``'s other mappings used as the prior beside the GAAN (:data:`MAPPING_PRIORS`:
    ``structured``, ``gw``; each adds :data:`PRIOR_MODELS`' three models, a mapping fit per L;
    empty: the GAAN alone)."""

    def __post_init__(self) -> None:
        if not self.shifts:
            raise ConfigError("shifts must name at least one shift")
        for name in ("shifts", "mapping_priors"):
            values = getattr(self, name)
            if len(set(values)) != len(values):
                raise ConfigError(f"{name} must not repeat: {values!r}")
        sizes = list(self.target_sizes)
        if not sizes or sizes != sorted(set(sizes)):
            raise ConfigError(f"target_sizes must be strictly increasing: {self.target_sizes!r}")
        if self.control_episodes > 0:
            if self.control_size not in self.target_sizes:
                raise ConfigError(
                    f"control_size {self.control_size} must be one of target_sizes "
                    f"{self.target_sizes!r} (or set control_episodes=0)"
                )
            if self.control_size < 4:
                raise ConfigError("control_size must be >= 4 (a validation split needs rows)")

    def planner(self) -> Any:
        """The :class:`~frugalrl.control.PlannerConfig` of the control comparison (CEM)."""
        from frugalrl.control import PlannerConfig

        return PlannerConfig(
            planner="cem",
            horizon=self.control_horizon,
            samples=self.control_samples,
            iterations=self.control_iterations,
            elites=max(1, self.control_samples // 10),
        )


# --------------------------------------------------------------------------------------------
# the pendulum: envs, rows, the swing-up controller


def make_pendulum(g: float, m: float) -> gym.Env[Any, Any]:
    """``gymnasium.make("Pendulum-v1", g=g)`` with the mass set to ``m`` (the constructor takes
    only g)."""
    import gymnasium as gym

    env = gym.make(TASK, g=float(g))
    env.unwrapped.m = float(m)  # type: ignore[attr-defined]
    return env


def _rows_at(
    env: gym.Env[Any, Any], th: np.ndarray, thdot: np.ndarray, acts: np.ndarray
) -> Triplets:
    """One simulator step of ``env`` from each state (θ, θ̇) with each torque."""
    from frugalrl.data.types import Triplets

    env.reset(seed=0)
    base = env.unwrapped
    nxt = np.empty((len(th), 3))
    for i in range(len(th)):
        base.state = np.array([th[i], thdot[i]])  # type: ignore[attr-defined]
        o, *_ = base.step(acts[i].astype(np.float32))
        nxt[i] = o
    obs = np.stack([np.cos(th), np.sin(th), thdot], axis=1)
    return Triplets(obs, np.asarray(acts, dtype=np.float64), nxt)


def uniform_box_rows(env: gym.Env[Any, Any], n: int, rng: np.random.Generator) -> Triplets:
    """``n`` rows from states uniform over θ ∈ [−π, π], θ̇ ∈ [−8, 8] and uniform torques."""
    th = rng.uniform(-np.pi, np.pi, n)
    thdot = rng.uniform(-8.0, 8.0, n)
    acts = rng.uniform(-2.0, 2.0, (n, 1))
    return _rows_at(env, th, thdot, acts)


def swingup_torque(
    obs: Sequence[float] | np.ndarray,
    *,
    g: float = 10.0,
    m: float = 1.0,
    length: float = 1.0,
    max_torque: float = 2.0,
    catch_cos: float = 0.9,
) -> float:
    """Torque of a simple Pendulum-v1 swing-up: energy shaping far from the top, a PD catch near
    it (``cos θ > catch_cos``; θ = 0 is upright).

    Pendulum-v1's dynamics are ``I θ̈ = (m g l / 2) sin θ + u`` with ``I = m l² / 3``, so the
    energy ``E = I θ̇² / 2 + (m g l / 2)(cos θ − 1)`` is 0 at rest upright and ``dE/dt = θ̇ u``:
    far from the top the torque pumps ``E`` toward 0 (``u = clip(10 (−E) θ̇)``, a push when
    ``θ̇ = 0``); near it a PD law places both poles of the linearized ``θ̈ = a θ + b u``
    (``a = 3 g / 2 l``, ``b = 3 / m l²``) at −4: ``u = −((a + 16) θ + 8 θ̇) / b``; the torque
    is clipped to ±``max_torque``. With the target's own g and m it swings up and holds every
    target here (mean return over resets with seeds 0-4: −143 for g = 10, −140 g = 11,
    −182 g = 14, −168 m = 1.3; upright at the end of every episode).
    """
    c, s, thdot = (float(v) for v in obs)
    th = math.atan2(s, c)
    a, b = 1.5 * g / length, 3.0 / (m * length**2)
    if c > catch_cos:
        u = -((a + 16.0) * th + 8.0 * thdot) / b
    else:
        energy = m * length**2 * thdot**2 / 6.0 + 0.5 * m * g * length * (c - 1.0)
        u = max_torque if abs(thdot) < 1e-6 else 10.0 * (-energy) * thdot
    return float(np.clip(u, -max_torque, max_torque))


def task_trajectory_rows(
    env: gym.Env[Any, Any], g: float, m: float, n: int, rng: np.random.Generator
) -> Triplets:
    """``n`` rows at the states of :func:`swingup_torque` episodes in ``env`` (from its own
    reset, 200 steps each), with uniform torques at those states."""
    seeds = rng.integers(0, 2**31 - 1, size=max(1, math.ceil(n / 200)))
    base = env.unwrapped
    states: list[np.ndarray] = []
    for sd in seeds:
        obs, _ = env.reset(seed=int(sd))
        for _ in range(200):
            states.append(np.array(base.state, dtype=np.float64))  # type: ignore[attr-defined]
            u = swingup_torque(obs, g=g, m=m)
            obs, *_ = base.step(np.array([u], dtype=np.float32))
    pick = np.stack(states)[rng.permutation(len(states))[:n]]
    acts = rng.uniform(-2.0, 2.0, (n, 1))
    return _rows_at(env, pick[:, 0], pick[:, 1], acts)


def validation_split(n_rows: int, episode_length: int, fraction: float) -> int:
    """Rows of the training part of a validation split of ``n_rows`` rows made of episodes of
    ``episode_length`` steps: the last ``max(1, round(fraction × episodes))`` episodes are held
    out, or with a single episode its last ``round(fraction × n_rows)`` rows (at least one row
    on each side)."""
    if n_rows < 2:
        raise ConfigError(f"a validation split needs at least 2 rows, got {n_rows}")
    n_ep = math.ceil(n_rows / episode_length)
    if n_ep >= 2:
        held = min(n_ep - 1, max(1, round(fraction * n_ep)))
        return (n_ep - held) * episode_length
    return max(1, min(n_rows - 1, round((1.0 - fraction) * n_rows)))


# --------------------------------------------------------------------------------------------
# the other pairs: MuJoCo InvertedPendulum and the cross-domain Mountain Car


def make_inverted_pendulum(
    pole_mass: float = 1.0, *, max_episode_steps: int | None = None
) -> gym.Env[Any, Any]:
    """``gymnasium.make("InvertedPendulum-v5")`` with the pole's mass × ``pole_mass`` (set on
    the MuJoCo model after ``make``: the id takes no mass argument)."""
    import gymnasium as gym

    steps = None if max_episode_steps is None else int(max_episode_steps)
    try:
        env = gym.make(IP_ID, max_episode_steps=steps)
    except (ImportError, gym.error.DependencyNotInstalled) as exc:
        raise ConfigError(
            f"the ip-pole3 shift needs MuJoCo ({exc}); pip install -e '.[mujoco]' or leave "
            "ip-pole3 out of shifts"
        ) from None
    model: Any = env.unwrapped.model  # type: ignore[attr-defined]
    model.body_mass[model.body("pole").id] *= float(pole_mass)
    return env


def make_mountain_car(power: float = 0.0015) -> gym.Env[Any, Any]:
    """``gymnasium.make("MountainCarContinuous-v0")`` with its engine ``power`` changed (set on
    the unwrapped env: the id takes no power argument)."""
    import gymnasium as gym

    env = gym.make(MC_ID)
    env.unwrapped.power = float(power)  # type: ignore[attr-defined]
    return env


def ip_box_rows(env: gym.Env[Any, Any], n: int, rng: np.random.Generator) -> Triplets:
    """``n`` rows from states uniform over :data:`IP_BOX` × uniform forces (MuJoCo
    ``set_state``, one step each)."""
    from frugalrl.models.testsets import box_triplets_of

    return box_triplets_of(env, n, rng=rng, low=IP_BOX[:, 0], high=IP_BOX[:, 1])


def mc_box_rows(env: gym.Env[Any, Any], n: int, rng: np.random.Generator) -> Triplets:
    """``n`` rows from states uniform over Mountain Car's observation box × uniform actions."""
    from frugalrl.models.testsets import box_triplets_of

    return box_triplets_of(env, n, rng=rng)


def lqr_gain(rows: Triplets, *, action_weight: float = 0.1) -> np.ndarray:
    """The discrete LQR gain ``K`` (``u = −K s``, cost ``sᵀs + action_weight uᵀu``) of the
    linear least-squares fit ``s′ ≈ A s + B u + c`` of ``rows`` (scipy's DARE solver)."""
    from scipy.linalg import solve_discrete_are

    from frugalrl.models import fit_linear_model

    lin = fit_linear_model(rows)
    d_s = rows.obs.shape[1]
    w = np.asarray(lin.weights, dtype=np.float64)  # rows [s, a, 1] → s′
    a_mat, b_mat = w[:d_s].T, w[d_s:-1].T
    q, r = np.eye(d_s), action_weight * np.eye(b_mat.shape[1])
    p = solve_discrete_are(a_mat, b_mat, q, r)
    return np.asarray(np.linalg.solve(r + b_mat.T @ p @ b_mat, b_mat.T @ p @ a_mat))


def controller_state_rows(
    env: gym.Env[Any, Any],
    controller: Any,
    n: int,
    rng: np.random.Generator,
    *,
    noise_std: float = 0.0,
    max_steps: int = 200,
) -> Triplets:
    """``n`` rows at the states of ``controller`` episodes in ``env`` (from its own reset, at most
    ``max_steps`` steps, Gaussian action noise of ``noise_std`` × the action range's half-width),
    with uniform actions at those states (one step of ``env`` from each; observation = state)."""
    from frugalrl.models.testsets import step_from_states

    low, high = env.action_space.low, env.action_space.high  # type: ignore[attr-defined]
    half = (np.asarray(high, dtype=np.float64) - low) / 2.0
    states: list[np.ndarray] = []
    while len(states) < n:
        obs, _ = env.reset(seed=int(rng.integers(2**31 - 1)))
        for _ in range(max_steps):
            states.append(np.asarray(obs, dtype=np.float64).reshape(-1))
            u = np.asarray(controller(obs), dtype=np.float64) + noise_std * half * rng.normal(
                size=half.shape
            )
            obs, _, terminated, truncated, _ = env.step(np.clip(u, low, high).astype(np.float32))
            if terminated or truncated:
                break
    pick = np.stack(states)[rng.permutation(len(states))[:n]]
    acts = rng.uniform(low, high, size=(n, half.size))
    env.reset(seed=int(rng.integers(2**31 - 1)))
    return step_from_states(env, pick, acts)


def _ip_task_rows(env: gym.Env[Any, Any], n: int, rng: np.random.Generator) -> Triplets:
    """States along balancing episodes of an LQR controller that knows the target (its gain from
    a linear fit of 2 000 box rows of the target), with action noise 0.5 (× 3 N) so that the
    states spread over the task; uniform forces at those states."""
    k = lqr_gain(ip_box_rows(env, 2000, rng))
    return controller_state_rows(
        env, lambda o: -k @ np.asarray(o, dtype=np.float64), n, rng, noise_std=0.5, max_steps=200
    )


def _mc_task_rows(env: gym.Env[Any, Any], n: int, rng: np.random.Generator) -> Triplets:
    """States along energy-pumping episodes (``a = sign(v)``, which reaches the goal) in the
    target Mountain Car; uniform actions at those states."""
    from frugalrl.models.testsets import energy_pumping_action

    return controller_state_rows(env, energy_pumping_action, n, rng, max_steps=999)


@dataclass(frozen=True)
class _Pair:
    """How one shift builds its systems and test rows (:func:`pair`)."""

    source_env: Any
    """() → the source simulator."""
    target_env: Any
    """() → the target simulator."""
    control_env: Any
    """() → the real target env of the control episodes."""
    source_box: Any
    """(env, n, rng) → source rows from the source's state box."""
    target_box: Any
    """(env, n, rng) → rows from the target's state box (the box test and the ceiling)."""
    task_rows: Any
    """(env, n, rng) → rows at the states of a controller's episodes in the target."""
    task: str
    """Gymnasium id of the target's task (the MPC objective; recorded in the bundles)."""
    shaping: str
    """Planning shaping of the task (:func:`frugalrl.models.task_for`)."""
    source_key: str
    """Seed role of the source rows: pairs with the same source share them within a seed."""
    parameters: dict[str, Any]
    """What ``results.json`` records about the shift."""


def pair(shift: str) -> _Pair:
    """The systems and samplers of ``shift`` (:data:`SHIFT_TITLES`)."""
    from functools import partial

    if shift in SHIFTS:
        g, m = SHIFTS[shift]
        return _Pair(
            source_env=partial(make_pendulum, 10.0, 1.0),
            target_env=partial(make_pendulum, g, m),
            control_env=partial(make_pendulum, g, m),
            source_box=uniform_box_rows,
            target_box=uniform_box_rows,
            task_rows=lambda env, n, rng: task_trajectory_rows(env, g, m, n, rng),
            task=TASK,
            shaping="none",
            source_key="source",
            parameters={"g": g, "m": m},
        )
    if shift == "ip-pole3":
        return _Pair(
            source_env=make_inverted_pendulum,
            target_env=partial(make_inverted_pendulum, IP_POLE_MASS),
            control_env=partial(
                make_inverted_pendulum, IP_POLE_MASS, max_episode_steps=IP_CONTROL_STEPS
            ),
            source_box=ip_box_rows,
            target_box=ip_box_rows,
            task_rows=_ip_task_rows,
            task=IP_ID,
            shaping="none",
            source_key="source-ip",
            parameters={"env": IP_ID, "pole_mass_factor": IP_POLE_MASS},
        )
    if shift == "mc-power":
        return _Pair(
            source_env=partial(make_pendulum, 10.0, 1.0),
            target_env=partial(make_mountain_car, MC_POWER),
            control_env=partial(make_mountain_car, MC_POWER),
            source_box=uniform_box_rows,
            target_box=mc_box_rows,
            task_rows=_mc_task_rows,
            task=MC_ID,
            shaping="height",
            source_key="source",
            parameters={"source": TASK, "env": MC_ID, "power": MC_POWER},
        )
    raise ConfigError(f"unknown shift {shift!r}; use one of {list(SHIFT_TITLES)}")


# --------------------------------------------------------------------------------------------
# one unit


def _units(config: PhysicsShiftConfig, seeds: Sequence[int]) -> list[Unit]:
    """One unit per (shift, seed); the cross-domain shifts (a GAAN fit per ``L``, the longest
    units) come first so that a pool of workers does not end on them."""
    order = sorted(config.shifts, key=lambda sh: sh not in CROSS_DOMAIN)
    return [
        Unit(key=f"shift={sh}/seed={s}", seed=s, params={"shift": sh})
        for sh in order
        for s in seeds
    ]


def _delta_spec(config: PhysicsShiftConfig) -> PredictorSpec:
    from dataclasses import replace

    from frugalrl.models import PredictorSpec, TransitionModelConfig

    base = TransitionModelConfig()
    cfg = replace(
        base,
        train=replace(base.train, epochs=config.transition_epochs),
        predict_delta=True,
        torch_threads=1,
    )
    return PredictorSpec("mlp_delta", transition=cfg)


def median_error(model: Predictor, test: Triplets) -> float:
    """Median Euclidean one-step error of ``model`` on ``test`` (observation units)."""
    pred = np.asarray(model.predict(test.obs, test.acts), dtype=np.float64)
    return float(np.median(np.linalg.norm(pred - test.next_obs, axis=1)))


def _fit_models(
    spec: PredictorSpec,
    f_source: Any,
    source: Triplets,
    rows: Triplets,
    seed: int,
    task: str = TASK,
) -> dict[str, Predictor]:
    """Every model of :data:`MODELS` on the target ``rows`` (the source model is given)."""
    from dataclasses import replace

    from frugalrl.models import PersistencePredictor, fit_linear_model, fit_predictor
    from frugalrl.transfer import fit_finetuned, fit_pooled, fit_source_correction

    t = spec.transition
    return {
        "persistence": PersistencePredictor(),
        "linear LS": fit_linear_model(rows),
        "Δs MLP (target)": fit_predictor(
            spec, rows, seed=derive_seed(seed, "target-mlp"), task=task
        ),
        "linear + residual MLP (target)": fit_predictor(
            replace(spec, kind="linear_residual"),
            rows,
            seed=derive_seed(seed, "target-linear-residual"),
            task=task,
        ),
        "Δs ensemble (target)": fit_predictor(
            replace(spec, ensemble_size=ENSEMBLE_SIZE),
            rows,
            seed=derive_seed(seed, "target-ensemble"),
            task=task,
        ),
        "source Δs MLP alone": f_source,
        "pooling (source + target)": fit_pooled(
            spec, source, rows, seed=derive_seed(seed, "pooled"), task=task
        ),
        "source + linear correction": fit_source_correction(f_source, rows, residual="linear"),
        "source + MLP correction": fit_source_correction(
            f_source, rows, residual="mlp", transition=t, seed=derive_seed(seed, "correction")
        ),
        "source fine-tuned": fit_finetuned(
            f_source, rows, transition=t, seed=derive_seed(seed, "finetune")
        ),
    }


def _map_in_zscore_units(source: Triplets, rows: Triplets, fit_map: Any) -> Triplets:
    """``fit_map(z_source, z_rows) -> z_mapped`` applied with each domain z-scored on its own
    rows, the result brought back to the target's env units."""
    from frugalrl.data.normalize import TripletNormalizer

    s_norm = TripletNormalizer.from_data(source, kind="zscore")
    t_norm = TripletNormalizer.from_data(rows, kind="zscore")
    mapped: Triplets = t_norm.inverse_transform(
        fit_map(s_norm.transform(source), t_norm.transform(rows))
    )
    return mapped


def gaan_mapped_rows(
    config: PhysicsShiftConfig, source: Triplets, rows: Triplets, seed: int
) -> Triplets:
    """The source rows mapped into the target by Algorithm 3's GAAN fitted on the target
    ``rows``: each domain z-scored on its own rows, the mapping learned and applied in those
    units, the result brought back to the target's env units."""
    from frugalrl.transfer import fit_gaan

    def fit_map(z_source: Triplets, z_rows: Triplets) -> Triplets:
        fit = fit_gaan(z_source, z_rows, gaan_with_epochs(config), seed=seed)
        return fit.mapping.to_target(z_source)

    return _map_in_zscore_units(source, rows, fit_map)


def mapped_rows(
    kind: MappingPriorKind,
    config: PhysicsShiftConfig,
    source: Triplets,
    rows: Triplets,
    seed: int,
) -> Triplets:
    """The source rows mapped into the target by ``kind`` (``"structured"``: the
    dynamics-consistent affine map; ``"gw"``: the Gromov–Wasserstein correspondence — the
    mappings of ``frugalrl transfer --method structured|gw``, their default settings and the
    experiment's GAAN training for ``T̂_T``), fitted on the target ``rows`` in z-scored units as
    :func:`gaan_mapped_rows` does, brought back to the target's env units."""
    from frugalrl.transfer.methods import MAPPING_KINDS
    from frugalrl.transfer.structured import MappingConfig, fit_mapping

    if kind not in MAPPING_PRIORS:
        raise ConfigError(f"mapping kind must be one of {list(MAPPING_PRIORS)}, got {kind!r}")

    def fit_map(z_source: Triplets, z_rows: Triplets) -> Triplets:
        fitted = fit_mapping(
            MAPPING_KINDS[kind],  # type: ignore[arg-type]
            z_source,
            z_rows,
            MappingConfig(gaan=gaan_with_epochs(config)),
            np.random.default_rng(seed),
        )
        return fitted.to_target(z_source)

    return _map_in_zscore_units(source, rows, fit_map)


def _prior_models(
    kind: MappingPriorKind,
    config: PhysicsShiftConfig,
    spec: PredictorSpec,
    source: Triplets,
    rows: Triplets,
    seed: int,
    task: str,
) -> dict[str, Predictor]:
    """The :data:`PRIOR_MODELS` of mapping ``kind`` on the target ``rows``: the source mapped
    on them (:func:`mapped_rows`), a Δs MLP fitted on the mapped rows, alone and corrected by
    the rows (linear and MLP residual), labelled as :func:`prior_labels`."""
    from frugalrl.models import fit_predictor
    from frugalrl.transfer import fit_source_correction

    mapped = mapped_rows(kind, config, source, rows, derive_seed(seed, kind))
    prior = fit_predictor(spec, mapped, seed=derive_seed(seed, kind, "model"), task=task)
    models = (
        prior,
        fit_source_correction(prior, rows, residual="linear"),
        fit_source_correction(
            prior,
            rows,
            residual="mlp",
            transition=spec.transition,
            seed=derive_seed(seed, kind, "correction"),
        ),
    )
    return dict(zip(prior_labels([kind]), models, strict=True))


def _cross_models(
    config: PhysicsShiftConfig,
    spec: PredictorSpec,
    source: Triplets,
    rows: Triplets,
    seed: int,
    task: str,
) -> dict[str, Predictor]:
    """Every model of :func:`cross_models` on the target ``rows``: the GAAN maps the source
    into the target on these rows, and its transfer models are :data:`TRANSFER`'s made from the
    mapped rows and a Δs MLP fitted on them (the mapping as the prior); each mapping of
    ``config.mapping_priors`` adds its :data:`PRIOR_MODELS`."""
    from frugalrl.models import fit_predictor

    mapped = gaan_mapped_rows(config, source, rows, derive_seed(seed, "gaan"))
    f_mapped = fit_predictor(spec, mapped, seed=derive_seed(seed, "mapped-model"), task=task)
    models = _fit_models(spec, f_mapped, mapped, rows, seed, task)
    rename = dict(zip(TRANSFER, CROSS_TRANSFER, strict=True))
    out = {rename.get(k, k): v for k, v in models.items()}
    for kind in config.mapping_priors:
        out.update(_prior_models(kind, config, spec, source, rows, seed, task))
    return out


def cross_models(config: PhysicsShiftConfig) -> tuple[str, ...]:
    """The models of a cross-domain shift under ``config``, in table order: the target-only
    ones, the GAAN's (:data:`CROSS_TRANSFER`) and those of ``config.mapping_priors``."""
    return TARGET_ONLY + CROSS_TRANSFER + prior_labels(config.mapping_priors)


def source_rows(config: PhysicsShiftConfig, shift: str, seed: int) -> Triplets:
    """The ``source_rows`` source rows of unit ``(shift, seed)``, from the source's state box
    (pairs with the same source share them within a seed)."""
    systems = pair(shift)
    return systems.source_box(  # type: ignore[no-any-return]
        systems.source_env(),
        config.source_rows,
        np.random.default_rng(derive_seed(seed, systems.source_key)),
    )


def shift_data(
    config: PhysicsShiftConfig, shift: str, seed: int, env: gym.Env[Any, Any] | None = None
) -> tuple[Triplets, dict[str, Triplets]]:
    """The target rows and test sets of unit ``(shift, seed)``: the random-exploration pool
    whose first ``L`` rows are the target budget ``L`` (``max(target_sizes)`` rows, episodes of
    ``target_episode_length``) and the three test sets of :data:`TEST_SETS` (``test_rows``
    each), drawn from ``env`` (a new target simulator of ``shift`` when None). Each draw has its
    own seed, so the rows are the same whoever asks for them."""
    from frugalrl.data.collect import random_exploration_triplets

    systems = pair(shift)
    if env is None:
        env = systems.target_env()

    def rng(role: str) -> np.random.Generator:
        return np.random.default_rng(derive_seed(seed, shift, role))

    ep = config.target_episode_length
    pool = random_exploration_triplets(
        env, max(config.target_sizes), rng=rng("target"), episode_length=ep
    )
    n = config.test_rows
    tests = {
        "uniform_box": systems.target_box(env, n, rng("test-box")),
        "random_exploration": random_exploration_triplets(
            env, n, rng=rng("test-exploration"), episode_length=ep
        ),
        "task_trajectories": systems.task_rows(env, n, rng("test-task")),
    }
    return pool, tests


def _run_unit(config: PhysicsShiftConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    # torch loads when a unit runs, not on `frugalrl list`
    from frugalrl.models import fit_predictor

    t0 = time.perf_counter()
    seed, shift = unit.seed, str(unit.params["shift"])
    systems = pair(shift)
    spec = _delta_spec(config)
    task = systems.task

    def rng(*role: str) -> np.random.Generator:
        return np.random.default_rng(derive_seed(seed, shift, *role))

    source = source_rows(config, shift, seed)
    cross = shift in CROSS_DOMAIN
    labels = cross_models(config) if cross else MODELS
    if cross:

        def fit_at(rows: Triplets, s: int) -> dict[str, Predictor]:
            return _cross_models(config, spec, source, rows, s, task)

    else:
        # the same source model for every Pendulum shift of a run seed
        f_source = fit_predictor(
            spec, source, seed=derive_seed(seed, f"{systems.source_key}-model"), task=task
        )

        def fit_at(rows: Triplets, s: int) -> dict[str, Predictor]:
            return _fit_models(spec, f_source, source, rows, s, task)

    env = systems.target_env()
    sizes = list(config.target_sizes)
    pool, tests = shift_data(config, shift, seed, env)
    ceiling = fit_predictor(
        spec,
        systems.target_box(env, config.ceiling_rows, rng("ceiling-rows")),
        seed=derive_seed(seed, shift, "ceiling"),
        task=task,
    )
    errors = np.empty((len(labels), len(sizes), len(TEST_SETS)))
    at_control: dict[str, Predictor] = {}
    for j, L in enumerate(sizes):
        models = fit_at(pool[:L], derive_seed(seed, shift, L))
        for i, lab in enumerate(labels):
            for k, name in enumerate(TEST_SETS):
                errors[i, j, k] = median_error(models[lab], tests[name])
        if config.control_size == L:
            at_control = models
    out: UnitResult = {
        "shift": shift,
        "target_sizes": sizes,
        "models": list(labels),
        "test_sets": list(TEST_SETS),
        "errors": errors,
        "ceiling_errors": np.asarray([median_error(ceiling, tests[k]) for k in TEST_SETS]),
    }
    out["fit_seconds"] = time.perf_counter() - t0
    if config.control_episodes > 0:
        out["control"] = _control(
            config,
            fit_at,
            labels,
            pool[: config.control_size],
            at_control,
            ceiling,
            derive_seed(seed, shift, "control"),
            systems,
        )
    out["seconds"] = time.perf_counter() - t0
    return out


def _control(
    config: PhysicsShiftConfig,
    fit_at: Any,
    labels: Sequence[str],
    rows: Triplets,
    full: Mapping[str, Predictor],
    ceiling: Predictor,
    seed: int,
    systems: _Pair,
) -> dict[str, Any]:
    """Choose the best transfer and target-only models on the validation split (``fit_at``
    refits every model of ``labels`` on its training part), then run MPC with them and with the
    ceiling on the real target env (same episode seeds)."""
    from frugalrl.control import MPCPolicy, run_episodes, summarize_episodes
    from frugalrl.models import task_for

    n_train = validation_split(len(rows), config.target_episode_length, config.validation_fraction)
    val_models = fit_at(rows[:n_train], derive_seed(seed, "val"))
    held = rows[n_train:]
    val = {lab: median_error(val_models[lab], held) for lab in labels if lab != "persistence"}
    transfer = [k for k in labels if k not in TARGET_ONLY]
    chosen = {
        "transfer": min(transfer, key=lambda k: val[k]),
        "target_only": min((k for k in TARGET_ONLY if k != "persistence"), key=lambda k: val[k]),
    }
    task = task_for(systems.task, shaping=systems.shaping)
    planner = config.planner()
    out: dict[str, Any] = {
        "validation_error": val,
        "validation_rows": len(held),
        "objective": task.objective,
    }
    env = systems.control_env()
    for role, model in (
        ("transfer", full[chosen["transfer"]]),
        ("target_only", full[chosen["target_only"]]),
        ("ceiling", ceiling),
    ):
        policy = MPCPolicy(model, task, planner, seed=derive_seed(seed, "mpc", role))
        batch = run_episodes(
            policy, env, config.control_episodes, seed=derive_seed(seed, "episodes")
        )
        s = summarize_episodes(batch, can_terminate=task.terminates)
        out[role] = {
            "model": chosen.get(role, CEILING),
            "mean_return": s["mean_return"],
            "returns": s["returns"],
            "plan_ms_median": s["plan_ms_median"],
        }
    return out


# --------------------------------------------------------------------------------------------
# the verdict

CI = tuple[float, float | None, float | None]
"""(mean over seeds, 95 % bootstrap CI low, high); no interval (None) with one seed."""


@dataclass(frozen=True)
class PhysicsShiftStats:
    """What :func:`physics_shift_verdict` uses."""

    target_sizes: tuple[int, ...]
    """The target budgets L, increasing."""
    box_error: Mapping[str, Mapping[str, Sequence[CI]]]
    """Shift → model → per L, the uniform-box median error: mean over seeds with its CI."""
    transfer_models: tuple[str, ...] = TRANSFER + CROSS_TRANSFER + prior_labels()
    """The models that count as transfer (a shift's results hold one of the two groups)."""
    target_only_models: tuple[str, ...] = TARGET_ONLY
    """The models that count as target only."""
    control_return: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    """Shift → ``{"transfer": R, "ceiling": R}``, mean MPC episode returns (empty: no control)."""


@dataclass(frozen=True)
class PhysicsShiftVerdict(Verdict):
    """A :class:`Verdict` with the per-shift conditions of the rule."""

    halves: Mapping[str, bool] = field(default_factory=dict)
    """Shift → transfer halves the error at some L ≤ :data:`HALVING_MAX_L`."""
    halves_at: Mapping[str, list[int]] = field(default_factory=dict)
    """Shift → the L at which it does."""
    best: Mapping[str, Mapping[int, tuple[str, str, float]]] = field(default_factory=dict)
    """Shift → L → (best transfer model, best target-only model, ratio of their mean errors)."""
    control_within: Mapping[str, bool] = field(default_factory=dict)
    """Shift → the transfer model's MPC return is within :data:`CONTROL_TOLERANCE` of the
    ceiling's (only shifts with control data)."""


def _separated(low: CI, high: CI) -> bool:
    """``low``'s interval lies strictly below ``high``'s (no interval: not separated)."""
    hi_of_low, lo_of_high = low[2], high[1]
    return hi_of_low is not None and lo_of_high is not None and hi_of_low < lo_of_high


def physics_shift_verdict(stats: PhysicsShiftStats) -> PhysicsShiftVerdict:
    """Whether transfer halves the one-step error where the target budget bites (issue 17).

    Rule, per shift and per L ≤ :data:`HALVING_MAX_L` (200): the best transfer model and the
    best target-only model are those with the lowest mean uniform-box error over seeds (the same
    rule on both sides); transfer *halves the error* at L iff the best transfer mean ≤ 0.5 × the
    best target-only mean and their 95 % bootstrap CIs over seeds do not overlap (the transfer
    interval's top below the target-only interval's bottom; one seed, no interval, never
    counts). A shift is *halved* iff that holds at some such L. ``aim_met`` iff every shift is
    halved. Control line, per shift with MPC returns: the transfer model is *within 10 %* of the
    ceiling iff ``|R_transfer − R_ceiling| ≤ 0.1 |R_ceiling|`` (reported in ``control_within``
    and ``checks["control_within_10pct"]``, which need every shift). ``reproduced`` is None:
    the thesis does not make this claim.
    """
    halves: dict[str, bool] = {}
    halves_at: dict[str, list[int]] = {}
    best: dict[str, dict[int, tuple[str, str, float]]] = {}
    for shift, by_model in stats.box_error.items():
        halves_at[shift] = []
        best[shift] = {}
        for j, L in enumerate(stats.target_sizes):
            trans = {k: by_model[k][j] for k in stats.transfer_models if k in by_model}
            only = {k: by_model[k][j] for k in stats.target_only_models if k in by_model}
            if not trans or not only:
                continue
            bt = min(trans, key=lambda k: trans[k][0])
            bo = min(only, key=lambda k: only[k][0])
            ratio = trans[bt][0] / only[bo][0] if only[bo][0] > 0 else math.inf
            best[shift][int(L)] = (bt, bo, float(ratio))
            if (
                L <= HALVING_MAX_L
                and trans[bt][0] <= HALVING_RATIO * only[bo][0]
                and _separated(trans[bt], only[bo])
            ):
                halves_at[shift].append(int(L))
        halves[shift] = bool(halves_at[shift])
    within: dict[str, bool] = {}
    for shift, r in stats.control_return.items():
        rt, rc = float(r["transfer"]), float(r["ceiling"])
        within[shift] = bool(abs(rt - rc) <= CONTROL_TOLERANCE * abs(rc))
    checks = {"every_shift_halved": bool(halves) and all(halves.values())}
    if within:
        checks["control_within_10pct"] = len(within) == len(halves) and all(within.values())
    return PhysicsShiftVerdict(
        reproduced=None,
        aim_met=checks["every_shift_halved"],
        reason=f"transfer halves the box error at some L ≤ {HALVING_MAX_L} for "
        f"{sum(halves.values())}/{len(halves)} shifts",
        checks=checks,
        halves=halves,
        halves_at=halves_at,
        best=best,
        control_within=within,
    )


# --------------------------------------------------------------------------------------------
# aggregation and rendering


def _ci(values: ArrayLike) -> CI:
    return seed_ci(np.asarray(values, dtype=np.float64))


def _fmt_ci(c: CI) -> str:
    if c[1] is None or c[2] is None:
        return f"{c[0]:.3g}"
    return f"{c[0]:.3g} [{c[1]:.3g}, {c[2]:.3g}]"


CONTROL_ROLES = ("transfer", "target_only", "ceiling")
"""The MPC models of the control comparison, in table order."""


@dataclass(frozen=True)
class PhysicsShiftSummary:
    """What :func:`summarize` computes from the unit results: the statistics the verdict and the
    rendering use."""

    target_sizes: tuple[int, ...]
    """The target budgets L, increasing (the config's)."""
    shifts: tuple[str, ...]
    """The shifts with results, in the config's order."""
    n_runs: int
    """The fewest seeds of any shift."""
    box_error: Mapping[str, Mapping[str, Sequence[CI]]]
    """Shift → model → per L, the uniform-box median error: mean over seeds with its CI."""
    curves: Mapping[str, Mapping[str, CurveStats]]
    """Shift → model → the uniform-box median error over L (the figure's curves)."""
    ceiling: Mapping[str, CI]
    """Shift → the ceiling's uniform-box median error: mean over seeds with its CI."""
    box_rows: Sequence[tuple[Any, ...]]
    """Rows of the ``box_error`` table: shift, L, model, mean, lo, hi (the ceiling last)."""
    set_rows: Sequence[tuple[Any, ...]]
    """Rows of the ``test_sets`` table: shift, L, model, test set, mean over seeds."""
    control: Mapping[str, Mapping[str, CI]]
    """Shift → role (:data:`CONTROL_ROLES`) → mean MPC episode return over seeds with its CI
    (only shifts with control data)."""
    control_choice: Mapping[str, Mapping[str, list[str]]]
    """Shift → ``"transfer"`` / ``"target_only"`` → the model chosen in each seed."""
    unit_seconds: Mapping[str, Any]
    """Unit key → its run time in seconds."""

    def verdict_stats(self) -> PhysicsShiftStats:
        """The numbers :func:`physics_shift_verdict` decides on."""
        return PhysicsShiftStats(
            target_sizes=self.target_sizes,
            box_error=self.box_error,
            control_return={
                sh: {"transfer": c["transfer"][0], "ceiling": c["ceiling"][0]}
                for sh, c in self.control.items()
            },
        )


@dataclass
class _Errors:
    """The error statistics of every shift, filled shift by shift by :func:`_add_shift`."""

    box_error: dict[str, dict[str, list[CI]]] = field(default_factory=dict)
    """As :attr:`PhysicsShiftSummary.box_error`."""
    curves: dict[str, dict[str, CurveStats]] = field(default_factory=dict)
    """As :attr:`PhysicsShiftSummary.curves`."""
    ceiling: dict[str, CI] = field(default_factory=dict)
    """As :attr:`PhysicsShiftSummary.ceiling`."""
    rows: list[tuple[Any, ...]] = field(default_factory=list)
    """As :attr:`PhysicsShiftSummary.box_rows`."""
    set_rows: list[tuple[Any, ...]] = field(default_factory=list)
    """As :attr:`PhysicsShiftSummary.set_rows`."""


def _add_shift(
    acc: _Errors, config: PhysicsShiftConfig, sh: str, runs: Sequence[UnitResult]
) -> None:
    """One shift's errors over seeds: per model and L, and the ceiling's."""
    sizes = [int(L) for L in config.target_sizes]
    xs = np.asarray(sizes, dtype=np.float64)
    box = TEST_SETS.index("uniform_box")
    err = np.stack([np.asarray(r["errors"], dtype=np.float64) for r in runs])  # seed, M, L, T
    ceil = np.stack([np.asarray(r["ceiling_errors"], dtype=np.float64) for r in runs])
    acc.ceiling[sh] = _ci(ceil[:, box])
    acc.box_error[sh] = {}
    acc.curves[sh] = {}
    for i, lab in enumerate(runs[0].get("models", MODELS)):
        acc.box_error[sh][lab] = [_ci(err[:, i, j, box]) for j in range(len(sizes))]
        acc.curves[sh][lab] = CurveStats.from_runs(
            [xs] * len(runs), list(err[:, i, :, box]), allow_single=True
        )
        for j, L in enumerate(sizes):
            m, lo, hi = acc.box_error[sh][lab][j]
            acc.rows.append((sh, L, lab, m, lo, hi))
            for k, name in enumerate(TEST_SETS):
                acc.set_rows.append((sh, L, lab, name, float(np.mean(err[:, i, j, k]))))
    acc.rows.append((sh, config.ceiling_rows, CEILING, *acc.ceiling[sh]))
    for k, name in enumerate(TEST_SETS):
        acc.set_rows.append((sh, config.ceiling_rows, CEILING, name, float(np.mean(ceil[:, k]))))


def summarize(config: PhysicsShiftConfig, results: Mapping[str, UnitResult]) -> PhysicsShiftSummary:
    """Errors over seeds per (shift, model, L) and of the ceiling, and the MPC returns."""
    by_shift: dict[str, list[UnitResult]] = {}
    for r in results.values():
        by_shift.setdefault(str(r["shift"]), []).append(r)
    shifts = [s for s in config.shifts if s in by_shift]
    acc = _Errors()
    for sh in shifts:
        _add_shift(acc, config, sh, by_shift[sh])
    control: dict[str, dict[str, CI]] = {}
    control_choice: dict[str, dict[str, list[str]]] = {}
    for sh in shifts:
        runs = [r["control"] for r in by_shift[sh] if "control" in r]
        if runs:
            control[sh] = {
                role: _ci([c[role]["mean_return"] for c in runs]) for role in CONTROL_ROLES
            }
            control_choice[sh] = {
                role: [c[role]["model"] for c in runs] for role in ("transfer", "target_only")
            }
    return PhysicsShiftSummary(
        target_sizes=tuple(int(L) for L in config.target_sizes),
        shifts=tuple(shifts),
        n_runs=min(len(v) for v in by_shift.values()),
        box_error=acc.box_error,
        curves=acc.curves,
        ceiling=acc.ceiling,
        box_rows=acc.rows,
        set_rows=acc.set_rows,
        control=control,
        control_choice=control_choice,
        unit_seconds={k: r.get("seconds") for k, r in results.items()},
    )


def decide(config: PhysicsShiftConfig, summary: PhysicsShiftSummary) -> PhysicsShiftVerdict:
    """:func:`physics_shift_verdict` on the summary's numbers."""
    return physics_shift_verdict(summary.verdict_stats())


_MEASURED = (
    "Uniform-box median one-step error, mean over {n_runs} seed(s) [{ci}]: {shifts}. {reason}."
)
"""The measured prose; :func:`render` fills it (``shifts``: the per-shift sentences)."""

_SHIFT_SENTENCE = (
    "{shift}: lowest ratio at L = {L}: {best_transfer} {transfer_error} vs {best_target_only} "
    "{target_only_error} (ratio {ratio:.3g}; ceiling {ceiling:.3g}); transfer {halving}"
)
"""One shift's sentence of the measured prose, at the L ≤ 200 of its lowest ratio."""

_HALVES = "halves it at L = {at}"
_NOT_HALVES = "does not halve it (ratio > 0.5 or overlapping CIs) at any L ≤ 200"

_CONTROL_SENTENCE = (
    "; MPC at L = {L}: transfer {transfer:.1f}, target only {target_only:.1f}, ceiling "
    "{ceiling:.1f} ({within} 10 % of the ceiling)"
)
"""The control clause of a shift's sentence (shifts with MPC returns)."""

_NOTES = (
    "Errors are per-seed medians of ‖ŝ′ − s′‖ (observation units) on test sets from the "
    "target simulator; tables give the mean over seeds with 95 % percentile-bootstrap CIs "
    "over seeds. `best` in the ratio table is the lowest mean box error within each group "
    "(the same rule on both sides); the MPC models are chosen on the validation split of "
    "the L = {control_size} target rows only. The planner is CEM with horizon "
    "{control_horizon}, {control_samples} samples × "
    "{control_iterations} iterations, {control_episodes} episode(s) per "
    "model. The cross-domain shift's transfer models are made from the source rows mapped "
    "into the target by the GAAN (Algorithm 3) fitted on the same L target rows "
    "({gaan} epochs of autoencoder / discriminator pre-training / adversarial discriminator × "
    "iterations), and by each of the other mappings ({priors}) used as the prior the same "
    "way; its errors are in the target's units like every other shift's."
)
"""The notes; :func:`render` fills them and puts :func:`settings_note`'s caveat first."""


def _shift_sentence(
    config: PhysicsShiftConfig, summary: PhysicsShiftSummary, v: PhysicsShiftVerdict, sh: str
) -> str | None:
    """The measured sentence of shift ``sh`` (None: no L ≤ 200 with both groups)."""
    best_l = min(
        (L for L in v.best[sh] if L <= HALVING_MAX_L),
        key=lambda L: v.best[sh][L][2],
        default=None,
    )
    if best_l is None:
        return None
    bt, bo, ratio = v.best[sh][best_l]
    j = summary.target_sizes.index(best_l)
    text = _SHIFT_SENTENCE.format(
        shift=sh,
        L=best_l,
        best_transfer=bt,
        transfer_error=_fmt_ci(summary.box_error[sh][bt][j]),
        best_target_only=bo,
        target_only_error=_fmt_ci(summary.box_error[sh][bo][j]),
        ratio=ratio,
        ceiling=summary.ceiling[sh][0],
        halving=_HALVES.format(at=", ".join(map(str, v.halves_at[sh])))
        if v.halves[sh]
        else _NOT_HALVES,
    )
    if sh in summary.control:
        c = summary.control[sh]
        text += _CONTROL_SENTENCE.format(
            L=config.control_size,
            transfer=c["transfer"][0],
            target_only=c["target_only"][0],
            ceiling=c["ceiling"][0],
            within="within" if v.control_within[sh] else "not within",
        )
    return text


def _measured(
    config: PhysicsShiftConfig, summary: PhysicsShiftSummary, v: PhysicsShiftVerdict
) -> str:
    """The measured prose: one sentence per shift, then the verdict's reason."""
    sentences = [_shift_sentence(config, summary, v, sh) for sh in summary.shifts]
    n = summary.n_runs
    return _MEASURED.format(
        n_runs=n,
        ci=seed_ci_label(n) if n > 1 else "one seed: no CI",
        shifts="; ".join(s for s in sentences if s is not None),
        reason=v.reason,
    )


def _figure(config: PhysicsShiftConfig, summary: PhysicsShiftSummary) -> Any:
    """Error against L per shift, log-log, with the ceiling as a line: target-only classes
    dashed, transfer models solid, each model in one colour in every panel, and one legend per
    model set (same-space, cross-domain) below its first panel."""
    import matplotlib as mpl
    from matplotlib.ticker import NullFormatter

    sizes = list(summary.target_sizes)
    # target-only classes in tab10's first five colours, dashed; each model set's transfer
    # models (never in one panel with the other set's) in the next thirteen, solid
    tab10 = [mpl.colormaps["tab10"](i) for i in range(10)]
    dark2 = [mpl.colormaps["Dark2"](i) for i in range(8)]
    styles: dict[str, dict[str, Any]] = {
        lab: {"color": tab10[i], "ls": "--"} for i, lab in enumerate(TARGET_ONLY)
    }
    palette = (*tab10[5:], *dark2)
    for model_set in (MODELS, CROSS_MODELS):
        transfer = [lab for lab in model_set if lab not in TARGET_ONLY]
        styles |= {lab: {"color": palette[i % len(palette)]} for i, lab in enumerate(transfer)}
    fig = band_figure(
        [
            (
                f"{SHIFT_TITLES[sh]}; ceiling {summary.ceiling[sh][0]:.3g}",
                summary.curves[sh],
                "target rows L",
                "median one-step error (box)",
            )
            for sh in summary.shifts
        ],
        hlines=[
            {f"ceiling: Δs MLP on {config.ceiling_rows} rows": summary.ceiling[sh][0]}
            for sh in summary.shifts
        ],
        suptitle="Physics shifts: error vs target rows (log-log; dashed: target only, "
        "solid: transfer)",
        styles=styles,
    )
    shown: set[bool] = set()  # one legend per model set: same-space, cross-domain
    for i, ax in enumerate(getattr(fig, "axes", [])):
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xticks(sizes, [str(L) for L in sizes])
        ax.xaxis.set_minor_formatter(NullFormatter())
        legend = ax.get_legend()
        if legend is None:
            continue
        legend.remove()
        kind = i < len(summary.shifts) and summary.shifts[i] in CROSS_DOMAIN
        if kind not in shown:
            shown.add(kind)
            ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(0.0, -0.16), ncol=2)
    return fig


def _tables(
    summary: PhysicsShiftSummary, v: PhysicsShiftVerdict
) -> dict[str, tuple[Sequence[str], Sequence[Sequence[Any]]]]:
    """The box-error, test-set, ratio and control tables."""
    ratio_rows = [
        (sh, L, bt, bo, ratio, L in v.halves_at[sh])
        for sh in summary.shifts
        for L, (bt, bo, ratio) in v.best[sh].items()
    ]
    control_rows = [
        (sh, role, ", ".join(summary.control_choice[sh].get(role, [CEILING])), *c[role])
        for sh, c in summary.control.items()
        for role in CONTROL_ROLES
    ]
    return {
        "box_error": (
            ("shift", "target_size", "model", "mean", "lo", "hi"),
            list(summary.box_rows),
        ),
        "test_sets": (
            ("shift", "target_size", "model", "test_set", "mean"),
            list(summary.set_rows),
        ),
        "ratio": (
            ("shift", "target_size", "best_transfer", "best_target_only", "ratio", "halves"),
            ratio_rows,
        ),
        "control": (("shift", "role", "model", "mean_return", "lo", "hi"), control_rows),
    }


def _key_numbers(summary: PhysicsShiftSummary, v: PhysicsShiftVerdict) -> dict[str, Any]:
    """Per shift: the ratios at L = 50 and 200, whether it is halved, the MPC returns."""
    key_numbers: dict[str, Any] = {}
    for sh in summary.shifts:
        for L in (50, 200):
            if L in v.best[sh]:
                key_numbers[f"{sh}: best transfer / best target-only at L={L}"] = round(
                    v.best[sh][L][2], 4
                )
        key_numbers[f"{sh}: transfer halves the error"] = v.halves[sh]
        if sh in summary.control:
            key_numbers[f"{sh}: MPC return transfer / ceiling"] = (
                round(summary.control[sh]["transfer"][0], 1),
                round(summary.control[sh]["ceiling"][0], 1),
            )
    return key_numbers


def _test_set_error(summary: PhysicsShiftSummary) -> dict[str, Any]:
    """Shift → test set → model → {L: mean median error over seeds} (the ceiling at its rows)."""
    out: dict[str, Any] = {}
    for sh, L, model, test_set, mean in summary.set_rows:
        out.setdefault(sh, {}).setdefault(test_set, {}).setdefault(model, {})[str(L)] = mean
    return out


def _results(summary: PhysicsShiftSummary, v: PhysicsShiftVerdict) -> dict[str, Any]:
    """The machine-readable results (``results.json``)."""
    return {
        "target_sizes": list(summary.target_sizes),
        "shifts": {sh: pair(sh).parameters for sh in summary.shifts},
        "box_error": {
            sh: {lab: [list(c) for c in by_l] for lab, by_l in by.items()}
            for sh, by in summary.box_error.items()
        },
        "ceiling_box_error": {sh: list(c) for sh, c in summary.ceiling.items()},
        "test_set_error": _test_set_error(summary),
        "best": {sh: {str(L): list(b) for L, b in best.items()} for sh, best in v.best.items()},
        "halves": dict(v.halves),
        "halves_at": dict(v.halves_at),
        "control": {sh: {k: list(c) for k, c in by.items()} for sh, by in summary.control.items()},
        "control_choice": dict(summary.control_choice),
        "control_within_10pct": dict(v.control_within),
        "aim_met": v.aim_met,
        "unit_seconds": dict(summary.unit_seconds),
    }


def render(
    config: PhysicsShiftConfig, summary: PhysicsShiftSummary, verdict: PhysicsShiftVerdict
) -> Outcome:
    """The error-vs-L figure, the four tables, key numbers, the measured prose and the notes."""
    notes = _NOTES.format(
        control_size=config.control_size,
        control_horizon=config.control_horizon,
        control_samples=config.control_samples,
        control_iterations=config.control_iterations,
        control_episodes=config.control_episodes,
        gaan=f"{config.autoencoder_epochs} / {config.disc_pretrain_epochs} / "
        f"{config.disc_adversarial_epochs} × {config.adversarial_iterations}",
        priors=", ".join(PRIOR_TITLES[k] for k in config.mapping_priors) or "none",
    )
    caveat = settings_note(config)
    if caveat:
        notes = caveat + " " + notes
    return Outcome(
        results=_results(summary, verdict),
        measured=_measured(config, summary, verdict),
        figures={"physics_shift": _figure(config, summary)},
        tables=_tables(summary, verdict),
        key_numbers=_key_numbers(summary, verdict),
        reproduced=verdict.reproduced,
        notes=notes,
    )


register(
    Experiment(
        name="tl-physics-shift",
        title="Transfer where the budget bites: targets with changed physics",
        thesis_ref="issue 17, not in the thesis",
        claim="With only the physics changed (Pendulum-v1 with g = 11 or 14 or m = 1.3, "
        "MuJoCo InvertedPendulum-v5 with a 3× heavier pole) or another domain as the source "
        "(Pendulum → Mountain Car with power 0.0025, through the GAAN mapping), a source model "
        "corrected, fine-tuned or pooled with L ≤ 200 target rows has at most half the "
        "one-step error of the best target-only model on the uniform state box, and MPC on it "
        "returns within 10 % of MPC on a model of 10 000 target rows.",
        config_cls=PhysicsShiftConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={
            "source_rows": 1000,
            "target_sizes": (20, 100, 200),
            "ceiling_rows": 1000,
            "test_rows": 500,
            "transition_epochs": 5,
            "control_episodes": 1,
            "control_horizon": 10,
            "control_samples": 20,
            "control_iterations": 1,
            "disc_pretrain_epochs": 1,
            "disc_adversarial_epochs": 1,
            "autoencoder_epochs": 1,
            "adversarial_iterations": 1,
        },
        default_seeds=5,
        quick_seeds=2,
    )
)
