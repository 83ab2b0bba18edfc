"""DDPG through stable-baselines3 with the thesis preset (thesis §2.2.2.3, §4.3.2.2, Table 4.3).

The thesis trains DDPG (Lillicrap et al. 2016) with the parameters of Table 4.3 "along with the
default ones from Ray's library RLlib 2.2.0", for 20 iterations of 600 transitions (§4.3.2.2).
This module builds the equivalent stable-baselines3 ``DDPG`` (wrapped, not subclassed):

===============================  ==========  ================================================
setting                          value       source
===============================  ==========  ================================================
discount γ                       0.99        Table 4.3
learning rate (actor, critic)    1e-3        Table 4.3
actor hidden units               [32, 64]    Table 4.3
critic hidden units              [64, 64]    Table 4.3
batch size                       64          Table 4.3
gradient steps per env step      3           Table 4.3 "Q-learning steps" (read as in SPEC §4)
training steps                   20 × 600    §4.3.2.2
target update τ                  0.002       RLlib 2.2.0 DDPG default
replay buffer                    50 000      RLlib 2.2.0 default capacity (uniform, not
                                             prioritized: SB3 has no prioritized buffer)
uniform random warm-up steps     1 000       RLlib ``random_timesteps``; SB3's
                                             ``learning_starts`` also delays training (RLlib
                                             starts at 1 500)
exploration noise                OU          RLlib's ``OrnsteinUhlenbeckNoise``, below
hidden activation                ReLU        RLlib and SB3 default
===============================  ==========  ================================================

**Exploration noise.** The thesis does not state it, so the preset reproduces RLlib 2.2.0's
default: Ornstein-Uhlenbeck noise ``x_{t+1} = x_t - θ x_t + σ ε_t`` (θ = 0.15, unit time step)
added to the actor's action, scaled by ``ou_base_scale · (high − low) = 0.1 · (high − low)`` and
by a factor annealed linearly from 1.0 to 0.02 over 10 000 steps after the warm-up. SB3 adds noise
in the normalized action space ``[-1, 1]`` (half-range units), so RLlib's ``ou_sigma = 0.2`` becomes
``σ = 0.2 · 0.1 · 2 = 0.04`` there (:attr:`DDPGConfig.noise_sigma`).

**Ambiguity.** "Q-learning steps" could also be RLlib's ``n_step`` ("N-step Q learning"); SPEC §4
reads it as 3 gradient steps, which the preset follows. ``DDPGConfig(n_steps=3, gradient_steps=1)``
gives the other reading (n-step returns need stable-baselines3 >= 2.7).

Not reproduced: RLlib's L2 regularization (``l2_reg = 1e-6``) of the networks.

**Threads.** :func:`make_ddpg` calls ``torch.set_num_threads(config.torch_threads)`` (default 1):
the networks are tiny, and one intra-op thread per run is fastest when runs go in parallel. This is
process-wide torch state.
"""

from __future__ import annotations

import io
import zipfile
from dataclasses import asdict, dataclass
from os import PathLike
from pathlib import Path
from typing import Any, Literal, cast

import gymnasium as gym
import numpy as np
import torch
from numpy.typing import NDArray
from stable_baselines3 import DDPG
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.noise import (
    ActionNoise,
    NormalActionNoise,
    OrnsteinUhlenbeckActionNoise,
)

from frugalrl._io import atomic_open
from frugalrl._validation import FloatArray, check_discount, check_positive
from frugalrl.errors import ConfigError, DataFormatError, ParameterError

__all__ = [
    "THESIS_DDPG",
    "AnnealedActionNoise",
    "DDPGConfig",
    "DDPGTrainingCurve",
    "load_ddpg",
    "make_ddpg",
    "save_ddpg",
    "train_ddpg",
]


@dataclass(frozen=True)
class DDPGConfig:
    """Hyperparameters of :func:`make_ddpg` / :func:`train_ddpg`; defaults are the thesis preset."""

    gamma: float = 0.99
    """Discount γ (Table 4.3)."""
    learning_rate: float = 1e-3
    """Adam learning rate of actor and critic (Table 4.3)."""
    actor_layers: tuple[int, ...] = (32, 64)
    """Hidden units of the actor (Table 4.3)."""
    critic_layers: tuple[int, ...] = (64, 64)
    """Hidden units of the critic (Table 4.3)."""
    batch_size: int = 64
    """Minibatch size of each gradient step (Table 4.3)."""
    gradient_steps: int = 3
    """Gradient steps per ``train_freq`` env steps (Table 4.3 "Q-learning steps", SPEC §4)."""
    n_iterations: int = 20
    """Training iterations (§4.3.2.2); the total is ``n_iterations · steps_per_iteration``."""
    steps_per_iteration: int = 600
    """Env steps (transitions) per iteration (§4.3.2.2)."""
    train_freq: int = 1
    """Env steps between training phases (RLlib ``rollout_fragment_length = 1``)."""
    n_steps: int = 1
    """n-step return of the critic target (RLlib ``n_step``); > 1 needs stable-baselines3 >= 2.7."""
    tau: float = 0.002
    """Soft target-update coefficient (RLlib 2.2.0 default)."""
    buffer_size: int = 50_000
    """Replay buffer capacity (RLlib 2.2.0 default)."""
    learning_starts: int = 1_000
    """Uniform random actions, and no training, for this many initial steps (RLlib
    ``random_timesteps``)."""
    noise: Literal["ornstein_uhlenbeck", "normal", "none"] = "ornstein_uhlenbeck"
    """Exploration noise added to the actor's (normalized) action."""
    noise_sigma: float = 0.04
    """Noise scale σ in normalized action units (``[-1, 1]``); 0.04 is RLlib's default
    (module docstring)."""
    noise_theta: float = 0.15
    """Mean reversion θ of the Ornstein-Uhlenbeck noise (unit time step)."""
    noise_initial_scale: float = 1.0
    """Noise multiplier at the start of the annealing (RLlib ``initial_scale``)."""
    noise_final_scale: float = 0.02
    """Noise multiplier after the annealing (RLlib ``final_scale``)."""
    noise_anneal_steps: int = 10_000
    """Steps over which the multiplier goes linearly from initial to final, starting after
    ``learning_starts`` (RLlib ``scale_timesteps``); 0 keeps it at the initial value."""
    torch_threads: int = 1
    """``torch.set_num_threads`` value set by :func:`make_ddpg`."""
    device: str = "cpu"
    """Torch device of the networks."""

    def __post_init__(self) -> None:
        check_discount(self.gamma)
        check_positive("learning_rate", self.learning_rate)
        check_positive("tau", self.tau)
        if self.tau > 1:
            raise ParameterError(f"tau must lie in (0, 1], got {self.tau}")
        for name in ("actor_layers", "critic_layers"):
            layers = getattr(self, name)
            if isinstance(layers, list):  # e.g. read back from JSON
                layers = tuple(layers)
                object.__setattr__(self, name, layers)
            if (
                not isinstance(layers, tuple)
                or not layers
                or not all(
                    isinstance(u, int) and not isinstance(u, bool) and u >= 1 for u in layers
                )
            ):
                raise ConfigError(f"{name} must be a tuple of positive ints, got {layers!r}")
        for name in (
            "batch_size",
            "gradient_steps",
            "n_iterations",
            "steps_per_iteration",
            "train_freq",
            "n_steps",
            "buffer_size",
            "torch_threads",
        ):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ParameterError(f"{name} must be an integer >= 1, got {value!r}")
        for name in ("learning_starts", "noise_anneal_steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ParameterError(f"{name} must be an integer >= 0, got {value!r}")
        if self.noise not in ("ornstein_uhlenbeck", "normal", "none"):
            raise ConfigError(
                f"noise must be 'ornstein_uhlenbeck', 'normal' or 'none', got {self.noise!r}"
            )
        check_positive("noise_sigma", self.noise_sigma, strict=False)
        check_positive("noise_theta", self.noise_theta, strict=False)
        check_positive("noise_initial_scale", self.noise_initial_scale, strict=False)
        check_positive("noise_final_scale", self.noise_final_scale, strict=False)

    @property
    def total_timesteps(self) -> int:
        """Env steps of a full training run: ``n_iterations · steps_per_iteration``."""
        return self.n_iterations * self.steps_per_iteration

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary of the fields."""
        d = asdict(self)
        d["actor_layers"] = list(self.actor_layers)
        d["critic_layers"] = list(self.critic_layers)
        return d


THESIS_DDPG = DDPGConfig(
    gamma=0.99,
    learning_rate=1e-3,
    actor_layers=(32, 64),
    critic_layers=(64, 64),
    batch_size=64,
    gradient_steps=3,
    n_iterations=20,
    steps_per_iteration=600,
)
"""The DDPG preset of thesis Table 4.3 and §4.3.2.2 (RLlib 2.2.0 defaults elsewhere)."""


class AnnealedActionNoise(ActionNoise):
    """An SB3 action noise multiplied by a factor annealed linearly over the calls.

    The factor is ``initial`` for the first ``start`` calls, then goes linearly to ``final`` over
    ``duration`` calls, then stays at ``final``. SB3 calls the noise once per env step (also during
    the random warm-up), so calls count env steps, as RLlib's schedule does.
    """

    def __init__(
        self, base: ActionNoise, *, initial: float, final: float, start: int, duration: int
    ) -> None:
        super().__init__()
        self.base = base
        self.initial = float(initial)
        self.final = float(final)
        self.start = int(start)
        self.duration = int(duration)
        self.calls = 0

    def scale(self) -> float:
        """Current multiplier."""
        if self.duration <= 0 or self.calls <= self.start:
            return self.initial
        frac = min(1.0, (self.calls - self.start) / self.duration)
        return self.initial + frac * (self.final - self.initial)

    def __call__(self) -> NDArray[Any]:
        out = self.scale() * self.base()
        self.calls += 1
        return np.asarray(out, dtype=np.float32)

    def reset(self) -> None:
        """Reset the base noise at an episode end (the schedule keeps going)."""
        self.base.reset()

    def __repr__(self) -> str:
        return f"AnnealedActionNoise({self.base!r}, scale={self.scale():.4g})"


def _action_noise(config: DDPGConfig, action_dim: int) -> ActionNoise | None:
    if config.noise == "none":
        return None
    mean = np.zeros(action_dim)
    sigma = config.noise_sigma * np.ones(action_dim)
    base: ActionNoise
    if config.noise == "normal":
        base = NormalActionNoise(mean, sigma)
    else:
        base = OrnsteinUhlenbeckActionNoise(mean, sigma, theta=config.noise_theta, dt=1.0)
    return AnnealedActionNoise(
        base,
        initial=config.noise_initial_scale,
        final=config.noise_final_scale,
        start=config.learning_starts,
        duration=config.noise_anneal_steps,
    )


def make_ddpg(env: Any, config: DDPGConfig = THESIS_DDPG, *, seed: int) -> DDPG:
    """A stable-baselines3 ``DDPG`` on ``env`` (a Gymnasium env or SB3 VecEnv) set up by ``config``.

    Sets ``torch.set_num_threads(config.torch_threads)``. Same ``seed``, same training.
    Raises :class:`ConfigError` unless the action space is a ``Box``.
    """
    if not isinstance(env.action_space, gym.spaces.Box):
        raise ConfigError(f"DDPG needs a continuous (Box) action space, got {env.action_space}")
    torch.set_num_threads(config.torch_threads)
    action_dim = int(np.prod(env.action_space.shape))
    kwargs: dict[str, Any] = {}
    if config.n_steps > 1:
        kwargs["n_steps"] = config.n_steps
    return DDPG(
        "MlpPolicy",
        env,
        learning_rate=config.learning_rate,
        buffer_size=config.buffer_size,
        learning_starts=config.learning_starts,
        batch_size=config.batch_size,
        tau=config.tau,
        gamma=config.gamma,
        train_freq=config.train_freq,
        gradient_steps=config.gradient_steps,
        action_noise=_action_noise(config, action_dim),
        policy_kwargs={
            "net_arch": {"pi": list(config.actor_layers), "qf": list(config.critic_layers)}
        },
        seed=int(seed),
        device=config.device,
        verbose=0,
        **kwargs,
    )


@dataclass(frozen=True, eq=False)
class DDPGTrainingCurve:
    """Episodes completed during training, in order (the data behind Fig 4.6)."""

    timesteps: NDArray[np.int64]
    """(k,) env steps done when each episode ended."""
    returns: FloatArray
    """(k,) undiscounted return of each episode (under the training env's reward)."""
    lengths: NDArray[np.int64]
    """(k,) length of each episode."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dictionary."""
        return {
            "timesteps": self.timesteps.tolist(),
            "returns": self.returns.tolist(),
            "lengths": self.lengths.tolist(),
        }


class _EpisodeRecorder(BaseCallback):
    """Collects the ``info["episode"]`` entries SB3's ``Monitor`` writes at episode ends."""

    def __init__(self) -> None:
        super().__init__()
        self.timesteps: list[int] = []
        self.returns: list[float] = []
        self.lengths: list[int] = []

    def _on_step(self) -> bool:
        for info in self.locals.get("infos", []):
            episode = info.get("episode")
            if episode is not None:
                self.timesteps.append(int(self.num_timesteps))
                self.returns.append(float(episode["r"]))
                self.lengths.append(int(episode["l"]))
        return True


def train_ddpg(
    env: Any,
    config: DDPGConfig = THESIS_DDPG,
    *,
    seed: int,
    callback: BaseCallback | None = None,
    progress: bool = False,
    total_timesteps: int | None = None,
) -> tuple[DDPG, DDPGTrainingCurve]:
    """Build (:func:`make_ddpg`) and train DDPG; return the model and its episode curve.

    Args:
        env: a Gymnasium env with a Box action space (or an SB3 VecEnv).
        config: hyperparameters; the default is the thesis preset.
        seed: seed of the run.
        callback: an extra SB3 callback, run after the episode recorder.
        progress: show SB3's progress bar.
        total_timesteps: override ``config.total_timesteps`` (e.g. for a smoke run).
    """
    steps = config.total_timesteps if total_timesteps is None else int(total_timesteps)
    if steps < 1:
        raise ParameterError(f"total_timesteps must be >= 1, got {total_timesteps}")
    model = make_ddpg(env, config, seed=seed)
    recorder = _EpisodeRecorder()
    cb: BaseCallback = recorder if callback is None else CallbackList([recorder, callback])
    model.learn(total_timesteps=steps, callback=cb, progress_bar=progress)
    curve = DDPGTrainingCurve(
        np.asarray(recorder.timesteps, dtype=np.int64),
        np.asarray(recorder.returns, dtype=np.float64),
        np.asarray(recorder.lengths, dtype=np.int64),
    )
    return model, curve


def save_ddpg(model: DDPG, path: str | PathLike[str]) -> None:
    """Save an SB3 model to ``path`` (a ``.zip``) atomically: a partial file is never left."""
    with atomic_open(path, "wb") as fh:
        # atomic_open yields a BufferedWriter, the file-like type SB3 accepts.
        model.save(cast(io.BufferedIOBase, fh))


def load_ddpg(path: str | PathLike[str], env: Any | None = None, *, device: str = "cpu") -> DDPG:
    """Load a model saved by :func:`save_ddpg` (or ``DDPG.save``).

    Raises :class:`DataFormatError` if the file is not a readable SB3 DDPG archive.
    """
    try:
        return DDPG.load(Path(path), env=env, device=device)
    except FileNotFoundError:
        raise
    except (zipfile.BadZipFile, EOFError, KeyError, ValueError, RuntimeError, OSError) as exc:
        raise DataFormatError(
            f"{path} is not a readable stable-baselines3 DDPG file ({type(exc).__name__}: {exc})"
        ) from None
