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

**Saving and loading.** :func:`save_ddpg` / :func:`load_ddpg` use SB3's own ``.zip`` format,
which stores the model's settings with ``cloudpickle``: loading such a file **runs code chosen by
whoever wrote it**, so :func:`load_ddpg` refuses unless called with ``trusted=True`` (only for
files you or someone you trust wrote). To share or deploy a trained policy, use
:func:`save_ddpg_policy` / :func:`load_ddpg_policy` instead: they store only the actor's weights
(a ``state_dict``) and plain numbers describing the spaces and layers, and load them with
``torch.load(weights_only=True)``, which never runs code from the file. The loaded actor is
SB3's own TD3/DDPG ``Actor``, so ``predict`` gives the same actions as the trained model.

**TensorBoard.** ``make_ddpg(..., tensorboard_log=DIR)`` / ``train_ddpg(..., tensorboard_log=DIR)``
switch on SB3's TensorBoard logging of the training curves (``rollout/ep_rew_mean``,
``train/actor_loss``, ...), as ``DDPG(..., tensorboard_log=DIR)`` does; it needs the optional
``tensorboard`` package (``pip install 'frugalrl[tensorboard]'``).

**Threads.** :func:`make_ddpg` calls ``torch.set_num_threads(config.torch_threads)`` (default 1):
the networks are tiny, and one intra-op thread per run is fastest when runs go in parallel. This is
process-wide torch state.
"""

from __future__ import annotations

import importlib.util
import io
import itertools
import pickle
import re
import zipfile
from collections.abc import Callable
from dataclasses import asdict, dataclass
from os import PathLike
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, cast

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

from frugalrl._io import atomic_open, read_bounded
from frugalrl._validation import FloatArray, check_discount, check_positive
from frugalrl.data.minari_io import MissingDependencyError
from frugalrl.errors import ConfigError, DataFormatError, ParameterError

if TYPE_CHECKING:
    from stable_baselines3.td3.policies import Actor

__all__ = [
    "THESIS_DDPG",
    "AnnealedActionNoise",
    "DDPGConfig",
    "DDPGTrainingCurve",
    "load_ddpg",
    "load_ddpg_policy",
    "make_ddpg",
    "save_ddpg",
    "save_ddpg_policy",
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


def _check_tensorboard(tensorboard_log: str | PathLike[str] | None) -> str | None:
    if tensorboard_log is None:
        return None
    if importlib.util.find_spec("tensorboard") is None:
        raise MissingDependencyError(
            "tensorboard_log needs the optional package 'tensorboard'; install it with: "
            "pip install 'frugalrl[tensorboard]'"
        )
    folder = Path(tensorboard_log)
    if folder.exists() and not folder.is_dir():
        raise ConfigError(f"tensorboard_log {folder} is a file; pass a folder for the event files")
    return str(folder)


def make_ddpg(
    env: Any,
    config: DDPGConfig = THESIS_DDPG,
    *,
    seed: int,
    tensorboard_log: str | PathLike[str] | None = None,
) -> DDPG:
    """A stable-baselines3 ``DDPG`` on ``env`` (a Gymnasium env or SB3 VecEnv) set up by ``config``.

    Sets ``torch.set_num_threads(config.torch_threads)``. Same ``seed``, same training.
    ``tensorboard_log`` is SB3's: a folder where ``learn`` writes TensorBoard event files (needs
    ``pip install 'frugalrl[tensorboard]'``, else :class:`MissingDependencyError`).
    Raises :class:`ConfigError` unless the action space is a ``Box``.
    """
    if not isinstance(env.action_space, gym.spaces.Box):
        raise ConfigError(f"DDPG needs a continuous (Box) action space, got {env.action_space}")
    tb_folder = _check_tensorboard(tensorboard_log)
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
        tensorboard_log=tb_folder,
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


class _IterationHook(BaseCallback):
    """Calls ``fn(model, k)`` once the env steps of iteration ``k`` and their gradient steps are
    done: at the start of the next rollout (SB3 trains between rollouts) or at the end of
    training. With ``train_freq`` dividing ``steps_per_iteration`` that is exactly after
    ``k · steps_per_iteration`` steps; otherwise at the first training-phase boundary after it."""

    def __init__(self, fn: Callable[[DDPG, int], None], steps_per_iteration: int) -> None:
        super().__init__()
        self.fn = fn
        self.steps_per_iteration = int(steps_per_iteration)
        self.done = 0

    def _fire(self) -> None:
        k = int(self.num_timesteps) // self.steps_per_iteration
        if k > self.done:
            self.done = k
            self.fn(cast(DDPG, self.model), k)

    def _on_rollout_start(self) -> None:
        self._fire()

    def _on_step(self) -> bool:
        return True

    def _on_training_end(self) -> None:
        self._fire()


class _TqdmProgress(BaseCallback):
    """A tqdm bar over env steps. SB3's own ``progress_bar=True`` needs ``rich`` as well, which
    frugalrl does not depend on (a serial ``tl-control`` run crashed on it)."""

    def __init__(self, total: int) -> None:
        super().__init__()
        self.total = int(total)
        self.bar: Any = None

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        self.bar = tqdm(total=self.total, desc="DDPG", unit="step", leave=False)

    def _on_step(self) -> bool:
        if self.bar is not None:
            self.bar.update(int(self.training_env.num_envs))
        return True

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def train_ddpg(
    env: Any,
    config: DDPGConfig = THESIS_DDPG,
    *,
    seed: int,
    callback: BaseCallback | None = None,
    progress: bool = False,
    total_timesteps: int | None = None,
    tensorboard_log: str | PathLike[str] | None = None,
    tb_log_name: str = "DDPG",
    on_iteration: Callable[[DDPG, int], None] | None = None,
) -> tuple[DDPG, DDPGTrainingCurve]:
    """Build (:func:`make_ddpg`) and train DDPG; return the model and its episode curve.

    Args:
        env: a Gymnasium env with a Box action space (or an SB3 VecEnv).
        config: hyperparameters; the default is the thesis preset.
        seed: seed of the run.
        callback: an extra SB3 callback, run after the episode recorder.
        progress: show a tqdm progress bar over env steps.
        total_timesteps: override ``config.total_timesteps`` (e.g. for a smoke run).
        tensorboard_log: folder for TensorBoard event files (SB3's ``tensorboard_log``); None
            logs nothing.
        tb_log_name: name of the run's sub-folder (SB3's ``tb_log_name``, numbered ``_1``,
            ``_2``, ... as SB3 does).
        on_iteration: if given, called as ``on_iteration(model, k)`` with ``k = 0`` before any
            training (the untrained actor) and ``k = 1, 2, ...`` after each iteration of
            ``config.steps_per_iteration`` env steps and their gradient steps (e.g. to evaluate
            the policy elsewhere: it must not step ``env``). None (the default) adds nothing to
            the training.
    """
    steps = config.total_timesteps if total_timesteps is None else int(total_timesteps)
    if steps < 1:
        raise ParameterError(f"total_timesteps must be >= 1, got {total_timesteps}")
    model = make_ddpg(env, config, seed=seed, tensorboard_log=tensorboard_log)
    recorder = _EpisodeRecorder()
    extra = [] if callback is None else [callback]
    if on_iteration is not None:
        on_iteration(model, 0)
        extra.append(_IterationHook(on_iteration, config.steps_per_iteration))
    if progress:
        extra.append(_TqdmProgress(steps))
    cb: BaseCallback = recorder if not extra else CallbackList([recorder, *extra])
    model.learn(total_timesteps=steps, callback=cb, tb_log_name=tb_log_name)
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


def load_ddpg(
    path: str | PathLike[str],
    env: Any | None = None,
    *,
    device: str = "cpu",
    trusted: bool = False,
) -> DDPG:
    """Load a whole SB3 model saved by :func:`save_ddpg` or ``DDPG.save``: trusted files only.

    SB3's ``.zip`` stores settings with ``cloudpickle``, and loading it runs whatever code the
    file's author put there. Pass ``trusted=True`` to confirm the file comes from you or someone
    you trust; without it this raises :class:`ConfigError`. To load only a policy, without
    running code from the file, use :func:`load_ddpg_policy`.

    Raises :class:`DataFormatError` if the file is not a readable SB3 DDPG archive.
    """
    p = Path(path)
    if trusted is not True:
        raise ConfigError(
            f"load_ddpg({str(p)!r}) would unpickle the file, which runs any code it holds; pass "
            "trusted=True only for files you trust, or save/load the policy weights with "
            "save_ddpg_policy/load_ddpg_policy (no code is run)"
        )
    if not p.exists() and Path(f"{p}.zip").is_file():
        p = Path(f"{p}.zip")  # DDPG.save appends .zip, and DDPG.load looks for it too
    _check_readable_file(p)
    try:
        return DDPG.load(p, env=env, device=device)
    except (
        zipfile.BadZipFile,
        EOFError,
        KeyError,
        ValueError,
        RuntimeError,
        OSError,
        pickle.UnpicklingError,
    ) as exc:
        raise DataFormatError(
            f"{path} is not a readable stable-baselines3 DDPG file ({type(exc).__name__}: {exc})"
        ) from None


# -- pickle-free policy weights -------------------------------------------------------------------

_POLICY_FORMAT = "frugalrl.ddpg_policy"
_POLICY_FORMAT_VERSION = 1
_ACTIVATIONS = ("ReLU", "Tanh", "ELU", "LeakyReLU", "SiLU", "GELU")
POLICY_MAX_BYTES = 256 * 2**20
"""Size limit of a policy file read by :func:`load_ddpg_policy`."""
POLICY_MAX_PARAMS = 2**24
"""Largest actor (in parameters, ~16.8 million) :func:`load_ddpg_policy` builds; the thesis
actor [32, 64] has a few thousand."""


def _check_readable_file(p: Path) -> None:
    if p.is_dir():
        raise DataFormatError(f"{p} is a folder, not a saved model; pass the file inside it")
    if not p.exists():
        raise DataFormatError(f"{p}: no such file")


def _box_dict(name: str, space: Any) -> dict[str, Any]:
    if not isinstance(space, gym.spaces.Box):
        raise ConfigError(f"save_ddpg_policy needs a Box {name} space, got {space}")
    return {
        "low": torch.as_tensor(np.asarray(space.low, dtype=np.float64)),
        "high": torch.as_tensor(np.asarray(space.high, dtype=np.float64)),
        "dtype": str(np.dtype(space.dtype)),
    }


def _box_from(name: str, d: Any, path: Path) -> gym.spaces.Box:
    try:
        low = np.asarray(d["low"].numpy(), dtype=np.float64)
        high = np.asarray(d["high"].numpy(), dtype=np.float64)
        dtype = np.dtype(str(d["dtype"]))
        if dtype.kind != "f" or low.shape != high.shape or low.ndim != 1 or low.size == 0:
            raise ValueError(f"a 1-D float box is required, got {dtype} {low.shape}/{high.shape}")
        if np.any(np.isnan(low)) or np.any(np.isnan(high)) or np.any(low > high):
            raise ValueError("its bounds are NaN or low > high")
        return gym.spaces.Box(low.astype(dtype), high.astype(dtype), dtype=dtype)
    except (KeyError, TypeError, ValueError, AttributeError) as exc:
        raise DataFormatError(f"{path}: the saved {name} space is malformed ({exc})") from None


def save_ddpg_policy(model: DDPG, path: str | PathLike[str]) -> None:
    """Save the actor of a trained DDPG for :func:`load_ddpg_policy`, atomically.

    The file holds the actor's ``state_dict``, the observation and action boxes and the layer
    sizes: tensors and plain numbers only, read back with ``torch.load(weights_only=True)``.
    Only the policy is saved (not the critic, replay buffer or optimizer): enough to act and to
    evaluate, not to resume training (use :func:`save_ddpg` for that).
    """
    if not isinstance(model, DDPG):
        raise ParameterError(
            f"save_ddpg_policy saves an SB3 DDPG model, got {type(model).__name__}"
        )
    actor = model.actor
    activation = getattr(actor.activation_fn, "__name__", repr(actor.activation_fn))
    if activation not in _ACTIVATIONS:
        raise ConfigError(
            f"the actor's activation {activation} cannot be saved without pickle; use one of "
            f"{list(_ACTIVATIONS)}"
        )
    payload = {
        "format": _POLICY_FORMAT,
        "format_version": _POLICY_FORMAT_VERSION,
        "frugalrl_version": _version(),
        "net_arch": [int(u) for u in actor.net_arch],
        "activation": activation,
        "observation_space": _box_dict("observation", model.observation_space),
        "action_space": _box_dict("action", model.action_space),
        "actor": {k: v.detach().cpu() for k, v in actor.state_dict().items()},
    }
    with atomic_open(path, "wb") as fh:
        torch.save(payload, fh)


def _tensors(obj: Any) -> list[torch.Tensor]:
    """Every tensor inside ``obj`` (nested dicts and lists of a loaded payload)."""
    if isinstance(obj, torch.Tensor):
        return [obj]
    if isinstance(obj, dict):
        return [t for v in obj.values() for t in _tensors(v)]
    if isinstance(obj, list | tuple):
        return [t for v in obj for t in _tensors(v)]
    return []


def _actor_size(features_dim: int, net_arch: list[int], action_dim: int) -> int:
    """Parameters of SB3's actor MLP ``features_dim → *net_arch → action_dim`` (weights and
    biases of each linear layer)."""
    sizes = [features_dim, *net_arch, action_dim]
    return sum((a + 1) * b for a, b in itertools.pairwise(sizes))


def _check_actor_weights(weights: Any, n_params: int, p: Path) -> dict[str, torch.Tensor]:
    """The saved actor weights, checked: a dict of tensors with as many values as the saved
    layers need, all finite, and at most :data:`POLICY_MAX_PARAMS` of them."""
    if n_params > POLICY_MAX_PARAMS:
        raise DataFormatError(
            f"{p}: the saved layers describe an actor of {n_params} parameters, more than the "
            f"{POLICY_MAX_PARAMS} limit; the file is damaged or was not written by frugalrl"
        )
    if not isinstance(weights, dict) or not all(
        isinstance(k, str) and isinstance(v, torch.Tensor) for k, v in weights.items()
    ):
        raise DataFormatError(f"{p}: the saved actor weights are not a state_dict of tensors")
    saved = sum(v.numel() for v in weights.values())
    if saved != n_params:
        raise DataFormatError(
            f"{p}: the saved weights do not fit the saved layers ({saved} values for "
            f"{n_params} parameters)"
        )
    bad = sorted(
        k for k, v in weights.items() if v.is_floating_point() and not bool(v.isfinite().all())
    )
    if bad:
        raise DataFormatError(
            f"{p} holds NaN or infinite actor weights ({', '.join(bad[:3])}); the training "
            "diverged or the file was altered"
        )
    return weights


def _version() -> str:
    from frugalrl import __version__

    return __version__


def load_ddpg_policy(path: str | PathLike[str], *, device: str = "cpu") -> Actor:
    """Load a policy saved by :func:`save_ddpg_policy`, without running code from the file.

    Returns SB3's TD3/DDPG ``Actor`` in evaluation mode: ``actor.predict(obs,
    deterministic=True)`` gives the actions of the saved model, so it works with
    :func:`frugalrl.evaluation.evaluate_policy` and SB3's ``evaluate_policy``.

    Raises :class:`DataFormatError` for a missing, non-regular (``/dev/zero``), oversized
    (:data:`POLICY_MAX_BYTES`), corrupt or foreign file, one holding anything but tensors and
    plain values (``torch.load(weights_only=True)`` refuses it), layer sizes describing more than
    :data:`POLICY_MAX_PARAMS` parameters (checked before any network is built), or NaN or
    infinite weights.
    """
    from stable_baselines3.common.torch_layers import FlattenExtractor
    from stable_baselines3.td3.policies import Actor

    p = Path(path)
    _check_readable_file(p)
    data = read_bounded(p, max_bytes=POLICY_MAX_BYTES, what="DDPG policy file")
    try:
        payload = torch.load(io.BytesIO(data), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        found = re.search(r"Unsupported global: GLOBAL (\S+)", str(exc))
        if found is None:
            raise DataFormatError(
                f"{p} is not a readable frugalrl DDPG policy file (not a torch file of tensors)"
            ) from None
        raise DataFormatError(
            f"{p} holds objects other than tensors and plain values ({found.group(1)}); "
            "refusing to load it (no code from the file was run)"
        ) from None
    except Exception as exc:  # a damaged archive or pickle raises many types (IndexError, ...)
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DataFormatError(
            f"{p} is not a readable frugalrl DDPG policy file ({type(exc).__name__}: {first})"
        ) from None
    if not isinstance(payload, dict) or payload.get("format") != _POLICY_FORMAT:
        raise DataFormatError(f"{p} is not a frugalrl DDPG policy file (no format tag)")
    if payload.get("format_version") != _POLICY_FORMAT_VERSION:
        raise DataFormatError(
            f"{p} has policy format version {payload.get('format_version')!r}, this frugalrl "
            f"reads {_POLICY_FORMAT_VERSION}"
        )
    if sum(t.numel() for t in _tensors(payload)) > len(data):
        raise DataFormatError(
            f"{p} holds tensors with more values than its {len(data)} bytes can store "
            "(expanded or overlapping views): it was not written by frugalrl"
        )
    obs_space = _box_from("observation", payload.get("observation_space"), p)
    act_space = _box_from("action", payload.get("action_space"), p)
    net_arch = payload.get("net_arch")
    activation = payload.get("activation")
    if (
        not isinstance(net_arch, list)
        or not all(isinstance(u, int) and not isinstance(u, bool) and u >= 1 for u in net_arch)
        or activation not in _ACTIVATIONS
    ):
        raise DataFormatError(f"{p}: the saved layer sizes or activation are malformed")
    n_params = _actor_size(
        int(np.prod(obs_space.shape)), list(net_arch), int(np.prod(act_space.shape))
    )
    weights = _check_actor_weights(payload.get("actor"), n_params, p)
    extractor = FlattenExtractor(obs_space)
    actor = Actor(
        obs_space,
        act_space,
        net_arch=list(net_arch),
        features_extractor=extractor,
        features_dim=extractor.features_dim,
        activation_fn=getattr(torch.nn, str(activation)),
    )
    try:
        actor.load_state_dict(weights)
    except (RuntimeError, TypeError, AttributeError) as exc:
        first = str(exc).strip().splitlines()[0]
        raise DataFormatError(
            f"{p}: the saved weights do not fit the saved layers ({first})"
        ) from None
    actor.set_training_mode(False)
    return actor.to(device)
