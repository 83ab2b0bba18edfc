"""Feature maps by name, for configuration files (SPEC §3, §5).

``make_features(name, **kwargs)`` builds a feature map from a short name or an import path:

============  ===================================================  ============================
name          builds                                               keyword arguments
============  ===================================================  ============================
linear        :class:`LinearFeatures`                              ``constant``
quadratic     :class:`QuadraticFeatures`                           ``linear``, ``constant``
polynomial    :class:`PolynomialFeatures`                          ``degree``, ``constant``
rbf           :class:`RBFFeatures`                                 ``centers``, ``widths``,
                                                                   ``constant``
rbf_grid      :meth:`RBFFeatures.grid`                             ``low``, ``high``,
                                                                   ``n_per_dim``, ``width``,
                                                                   ``constant``
concat        :class:`ConcatFeatures`                              ``parts``: list of specs
action_block  :class:`ActionBlockFeatures`                         ``state``: a spec,
                                                                   ``n_actions``
============  ===================================================  ============================

A *spec* (for ``concat`` parts and ``action_block``'s ``state``) is a dict ``{"name": ...,
**kwargs}`` (or just the name), i.e. what a JSON/TOML config holds.

``lqg_reward`` builds ``φ = [r₀, Q_x̄^{π^E}]`` of an LQG model
(:func:`frugalrl.irl.lqg_features.lqg_reward_features`: ``A``, ``B``, ``Q``, ``R``, ``goal``,
``gamma_expert``, ...). It lives in :mod:`frugalrl.irl` (it needs the IRL features), so this
package resolves it lazily through its import path when it is asked for: ``frugalrl.features``
imports nothing from ``frugalrl.irl``.

**Import paths run code.** ``"package.module:attr"`` imports a module named in the config, and
importing a module runs it (``name = "os:system"`` would run a shell command). So import paths are
refused unless the caller passes ``allow_import=True`` (the CLI's ``--allow-import``); the check
comes before anything is imported. The paths in :data:`TRUSTED_IMPORTS` (frugalrl's own feature
factories) are always allowed. With ``allow_import=True``, ``"package.module:attr"`` imports
``attr``; then:

- with ``dim=d`` in the keyword arguments, ``attr`` is a plain function ``f(*parts) -> (n, d)``,
  wrapped in :class:`CallableFeatures` (output checked on every call);
- if ``attr`` is already a feature map (callable with ``out_dim``) and no keyword arguments are
  given, it is returned;
- otherwise ``attr(**kwargs)`` (a class or factory) must return a feature map.

Anything wrong — unknown name, an import path without ``allow_import``, failed import, bad
arguments — raises :class:`ConfigError`.
"""

from __future__ import annotations

import contextvars
import importlib
import inspect
from collections.abc import Callable, Mapping
from typing import Any

from frugalrl.errors import ConfigError, FrugalError
from frugalrl.features.base import CallableFeatures, ConcatFeatures, Features, LinearFeatures
from frugalrl.features.discrete import ActionBlockFeatures
from frugalrl.features.polynomial import PolynomialFeatures, QuadraticFeatures
from frugalrl.features.rbf import RBFFeatures

__all__ = ["FEATURE_NAMES", "TRUSTED_IMPORTS", "check_import_allowed", "make_features"]

_LQG_REWARD = "frugalrl.irl.lqg_features:lqg_reward_features"

_ALIASES: dict[str, str] = {"frugalrl.irl.entry:lqg_reward_features": _LQG_REWARD}
"""Older import paths of frugalrl's own factories (configs in the wild name them), resolved to
where the factory lives now, so naming one does not import the CLI entry module."""

TRUSTED_IMPORTS: frozenset[str] = frozenset({_LQG_REWARD, *_ALIASES})
"""Import paths of frugalrl's own feature factories, allowed without ``allow_import``."""

_ALLOW_IMPORT: contextvars.ContextVar[bool] = contextvars.ContextVar(
    "frugalrl_allow_import", default=False
)


def check_import_allowed(path: str, what: str, *, allow_import: bool) -> None:
    """Refuse the import path ``path`` (``"module:attr"``, named in a config as ``what``) unless
    ``allow_import`` or it is one of :data:`TRUSTED_IMPORTS`; nothing is imported here.

    Raises:
        ConfigError: the path would be imported without permission.
    """
    if allow_import or path.strip() in TRUSTED_IMPORTS:
        return
    raise ConfigError(
        f"{what} {path!r} is an import path, and importing a module runs its code; use a "
        "frugalrl name (features: " + ", ".join(FEATURE_NAMES) + ") or pass --allow-import "
        "(allow_import=True) if you trust it"
    )


_PLAIN_HINT = "; to use a plain function f(*parts) -> (n, d) as features, pass dim=d"


def _spec(spec: Any, where: str) -> Features:
    allow = _ALLOW_IMPORT.get()
    if isinstance(spec, str):
        return make_features(spec, allow_import=allow)
    if isinstance(spec, Mapping) and "name" in spec:
        kwargs = {k: v for k, v in spec.items() if k != "name"}
        return make_features(str(spec["name"]), allow_import=allow, **kwargs)
    if isinstance(spec, Features):
        return spec
    raise ConfigError(f"{where} must be a feature name or a dict with a 'name' key, got {spec!r}")


def _concat(parts: Any = None) -> Features:
    if not isinstance(parts, list | tuple) or not parts:
        raise ConfigError("'concat' needs parts=[spec, ...], a non-empty list of feature specs")
    return ConcatFeatures(*(_spec(p, f"concat part {i}") for i, p in enumerate(parts)))


def _action_block(state: Any = None, n_actions: Any = None) -> Features:
    if state is None or n_actions is None:
        raise ConfigError("'action_block' needs state=<feature spec> and n_actions=<int>")
    return ActionBlockFeatures(_spec(state, "action_block state"), n_actions)


_BUILDERS: dict[str, Callable[..., Features] | str] = {
    "linear": LinearFeatures,
    "quadratic": QuadraticFeatures,
    "polynomial": PolynomialFeatures,
    "rbf": RBFFeatures,
    "rbf_grid": RBFFeatures.grid,
    "concat": _concat,
    "action_block": _action_block,
    "lqg_reward": _LQG_REWARD,  # an import path: resolved (imported) only when asked for
}

#: The short names :func:`make_features` knows.
FEATURE_NAMES: tuple[str, ...] = tuple(sorted(_BUILDERS))


def _import(path: str) -> Any:
    path = _ALIASES.get(path.strip(), path)
    module_name, _, attr = path.partition(":")
    if not module_name or not attr:
        raise ConfigError(f"import path {path!r} must look like 'package.module:function'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ConfigError(
            f"cannot import module {module_name!r} for features {path!r}: {exc}"
        ) from None
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ConfigError(f"module {module_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    return obj


def _call(builder: Callable[..., Any], kwargs: dict[str, Any], what: str, hint: str = "") -> Any:
    try:
        inspect.signature(builder).bind(**kwargs)
    except TypeError as exc:
        raise ConfigError(f"bad arguments for features {what!r}: {exc}{hint}") from None
    except ValueError:  # no signature available (some builtins): let the call decide
        pass
    try:
        return builder(**kwargs)
    except ConfigError:
        raise
    except (FrugalError, TypeError) as exc:
        raise ConfigError(f"cannot build features {what!r} from {kwargs}: {exc}") from exc


def make_features(name: str, *, allow_import: bool = False, **kwargs: Any) -> Features:
    """A feature map from a short name (see the module docstring) or, with ``allow_import``
    (which runs the named module's code), ``"module:attr"``. ``allow_import`` also covers the
    nested specs of ``concat`` and ``action_block``."""
    if not isinstance(name, str):
        raise ConfigError(f"feature name must be a string, got {type(name).__name__}")
    token = _ALLOW_IMPORT.set(allow_import)
    try:
        return _make(name, allow_import, kwargs)
    finally:
        _ALLOW_IMPORT.reset(token)


def _make(name: str, allow_import: bool, kwargs: dict[str, Any]) -> Features:
    if ":" not in name:
        if name not in _BUILDERS:
            raise ConfigError(
                f"unknown features {name!r}; known: {', '.join(FEATURE_NAMES)}, "
                "or an import path 'package.module:function' (with --allow-import)"
            )
        builder = _BUILDERS[name]
        if isinstance(builder, str):
            builder = _import(builder)
        return _checked(_call(builder, kwargs, name), name)
    check_import_allowed(name, "features", allow_import=allow_import)
    obj = _import(name)
    if "dim" in kwargs and not inspect.isclass(obj) and not isinstance(obj, Features):
        if set(kwargs) - {"dim"}:
            raise ConfigError(
                f"a plain feature function {name!r} takes only dim=..., got {sorted(kwargs)}"
            )
        try:
            return CallableFeatures(obj, kwargs["dim"], name=name)
        except FrugalError as exc:
            raise ConfigError(f"cannot wrap {name!r}: {exc}") from exc
    if isinstance(obj, Features) and not inspect.isclass(obj):
        if kwargs:
            raise ConfigError(f"{name!r} is already a feature map; it takes no arguments")
        return obj
    if not callable(obj):
        raise ConfigError(f"{name!r} is a {type(obj).__name__}, not a feature map or factory")
    hint = "" if inspect.isclass(obj) else _PLAIN_HINT
    return _checked(_call(obj, kwargs, name, hint), name)


def _checked(result: Any, name: str) -> Features:
    if not isinstance(result, Features):
        raise ConfigError(
            f"{name!r} built a {type(result).__name__}, not a feature map (callable with "
            f".out_dim){_PLAIN_HINT}"
        )
    return result
