"""Gymnasium ids from configs and data files, checked before anything is imported.

``gymnasium.make("package.module:Env-v0")`` imports ``package.module`` first, so an env id is an
import path in disguise: a config (``--set env_id=…``) or a data file's metadata (``env_id`` in a
target ``.npz``) that names one would run that module's code. frugalrl therefore makes envs from
such ids only through :func:`make_env` / :func:`check_env_id`, which accept

- an id that is already registered with Gymnasium (the classic-control tasks, frugalrl's own
  ``frugalrl/…`` ids, anything a package the user imported registered), and
- a ``"module:Env"`` id or an unregistered one only with ``allow_import=True`` (the CLI's
  ``--allow-import``), which says the user trusts that module.

Nothing is imported by the check itself. The same check backs the :data:`EnvId` config type, so
an experiment config naming a bad id is refused at validation, before a run folder is written.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from typing import Annotated, Any

import gymnasium as gym
from pydantic import AfterValidator, ValidationInfo

from frugalrl._registration import register_envs
from frugalrl.errors import ConfigError

__all__ = ["EnvId", "check_env_id", "make_env", "make_vec_env"]


def _registered() -> list[str]:
    register_envs()
    return sorted(str(k) for k in gym.registry)


_ALLOW_HINT = "pass --allow-import (allow_import=True) if you trust that module"
_REGISTER_HINT = (
    "experiment configs take registered ids only: register your env with gymnasium.register in "
    "Python, or import the package that registers it"
)


def check_env_id(
    env_id: object, *, allow_import: bool = False, what: str = "env id", hint: str = _ALLOW_HINT
) -> str:
    """Return ``env_id`` if it is a Gymnasium id frugalrl may make without importing code.

    ``what`` names the id's origin in messages (``"--set env_id"``, ``"the target data's
    env_id"``); ``hint`` says how to get past a refusal where the caller has a way (by default
    ``--allow-import``). Nothing is imported here.

    Raises:
        ConfigError: not a non-empty string; an import path (``"module:Env"``) or an id that is
            not registered, without ``allow_import``.
    """
    if not isinstance(env_id, str) or not env_id.strip():
        raise ConfigError(f"{what} must be a Gymnasium id such as 'Pendulum-v1', got {env_id!r}")
    if allow_import:
        return env_id
    if ":" in env_id:
        raise ConfigError(
            f"{what} {env_id!r} names a module to import ('module:Env'), and importing a module "
            f"runs its code; use a registered id (frugalrl envs lists them), or {hint}"
        )
    known = _registered()
    if env_id not in known:
        close = difflib.get_close_matches(env_id, known, n=3)
        close_hint = f" (did you mean {', '.join(close)}?)" if close else ""
        raise ConfigError(f"{what} {env_id!r} is not a registered Gymnasium id{close_hint}; {hint}")
    return env_id


def make_env(env_id: str, *, allow_import: bool = False, **kwargs: Any) -> gym.Env[Any, Any]:
    """``gymnasium.make(env_id, **kwargs)`` after :func:`check_env_id`; Gymnasium's own errors
    (bad keyword arguments, a broken entry point) become one-line :class:`ConfigError`."""
    check_env_id(env_id, allow_import=allow_import)
    try:
        return gym.make(env_id, **kwargs)
    except (gym.error.Error, TypeError, ValueError, ImportError) as exc:
        raise ConfigError(f"cannot make the Gymnasium env {env_id!r}: {exc}") from None


def make_vec_env(
    env_id: str, num_envs: int, *, allow_import: bool = False, **kwargs: Any
) -> gym.vector.VectorEnv[Any, Any, Any]:
    """``gymnasium.make_vec(env_id, num_envs, vectorization_mode="sync", **kwargs)`` after
    :func:`check_env_id`, with Gymnasium's errors as :class:`ConfigError`."""
    check_env_id(env_id, allow_import=allow_import)
    try:
        return gym.make_vec(env_id, num_envs=num_envs, vectorization_mode="sync", **kwargs)
    except (gym.error.Error, TypeError, ValueError, ImportError) as exc:
        raise ConfigError(f"cannot make the Gymnasium env {env_id!r}: {exc}") from None


def _validate_env_id(value: str, info: ValidationInfo) -> str:
    context = info.context if isinstance(info.context, Mapping) else {}
    try:
        allow = bool(context.get("allow_import", False))
        return check_env_id(value, allow_import=allow, hint=_REGISTER_HINT)
    except ConfigError as exc:
        raise ValueError(str(exc)) from None


EnvId = Annotated[str, AfterValidator(_validate_env_id)]
"""A config field holding a Gymnasium id: registered ids only, unless the validation context
carries ``allow_import=True`` (see :func:`check_env_id`)."""
