"""Experiment configurations: dataclasses whose fields are the experiment's parameters.

Every experiment's parameters are the fields of one dataclass (with a docstring per field, in the
CleanRL style). This module resolves a config from its defaults, a preset (e.g. ``--quick``) and
command-line overrides (``--set field=value``), type-checks the values, and hashes the result so a
run directory can refuse to mix results of different configs.
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import itertools
import json
import math
import types
import typing
from collections.abc import Mapping, Sequence
from typing import Any, TypeVar

from frugalrl._io import to_jsonable
from frugalrl.errors import ConfigError

__all__ = [
    "coerce_value",
    "config_from_dict",
    "config_hash",
    "config_to_dict",
    "field_docs",
    "parse_overrides",
    "resolve_config",
]

C = TypeVar("C")


def coerce_value(name: str, tp: Any, value: Any) -> Any:
    """Convert ``value`` (a Python object or a string from the command line) to type ``tp``
    (``int``, ``float``, ``bool``, ``str``, ``Literal``, unions with ``None``, lists and tuples);
    a value that does not fit raises :class:`ConfigError` naming ``name``."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        is_none = value is None or (isinstance(value, str) and value.lower() in ("none", "null"))
        if is_none and type(None) in args:
            return None
        errors: list[str] = []
        for arg in args:
            if arg is type(None):
                continue
            try:
                return coerce_value(name, arg, value)
            except ConfigError as exc:
                errors.append(str(exc))
        raise ConfigError(f"{name}: {value!r} matches none of {tp}")
    if origin is typing.Literal:
        if isinstance(value, str) and value not in args:
            raise ConfigError(f"{name} must be one of {list(args)}, got {value!r}")
        if value not in args:
            raise ConfigError(f"{name} must be one of {list(args)}, got {value!r}")
        return value
    if origin in (tuple, list, Sequence):
        if isinstance(value, str):
            text = value.strip()
            if not text:
                items: list[Any] = []
            else:
                try:
                    parsed = ast.literal_eval(text if text[0] in "[(" else f"[{text}]")
                except (ValueError, SyntaxError):
                    parsed = [t.strip() for t in text.strip("[]()").split(",") if t.strip()]
                items = list(parsed) if isinstance(parsed, list | tuple) else [parsed]
        elif isinstance(value, list | tuple):
            items = list(value)
        else:
            raise ConfigError(f"{name} must be a list, got {value!r}")
        if origin is tuple and args and (len(args) != 2 or args[1] is not Ellipsis):
            if len(items) != len(args):
                raise ConfigError(f"{name} needs {len(args)} items, got {len(items)}")
            return tuple(
                coerce_value(f"{name}[{i}]", a, v)
                for i, (a, v) in enumerate(zip(args, items, strict=True))
            )
        item_tp = args[0] if args else Any
        out = [coerce_value(f"{name}[{i}]", item_tp, v) for i, v in enumerate(items)]
        return tuple(out) if origin is tuple else out
    if tp is Any:
        return value
    if tp is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("1", "true", "yes", "on"):
            return True
        if isinstance(value, str) and value.lower() in ("0", "false", "no", "off"):
            return False
        raise ConfigError(f"{name} must be true or false, got {value!r}")
    if tp is int:
        if isinstance(value, bool):
            raise ConfigError(f"{name} must be an integer, got {value!r}")
        if isinstance(value, int):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if isinstance(value, str):
            try:
                f = float(value.replace("_", ""))
            except ValueError:
                raise ConfigError(f"{name} must be an integer, got {value!r}") from None
            if f.is_integer():
                return int(f)
        raise ConfigError(f"{name} must be an integer, got {value!r}")
    if tp is float:
        if isinstance(value, bool):
            raise ConfigError(f"{name} must be a number, got {value!r}")
        if isinstance(value, int | float):
            return float(value)
        if isinstance(value, str):
            try:
                number = float(value)
            except ValueError:
                raise ConfigError(f"{name} must be a number, got {value!r}") from None
            if math.isnan(number):
                raise ConfigError(f"{name} must be a number, got NaN")
            return number
        raise ConfigError(f"{name} must be a number, got {value!r}")
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name} must be a string, got {value!r}")
        return value
    raise ConfigError(f"{name}: unsupported config field type {tp!r}")


def _field_types(cls: type) -> dict[str, Any]:
    hints = typing.get_type_hints(cls)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls) if f.init}


def parse_overrides(items: Sequence[str]) -> dict[str, str]:
    """Parse ``["field=value", ...]`` into a dict; a malformed item raises :class:`ConfigError`."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set takes field=value, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def resolve_config(
    cls: type[C],
    *,
    preset: Mapping[str, Any] | None = None,
    overrides: Mapping[str, Any] | None = None,
) -> C:
    """Build ``cls`` from its defaults, then ``preset`` values, then ``overrides`` (strings from
    the command line or Python values). Unknown fields and ill-typed values raise
    :class:`ConfigError` naming the field and the accepted fields."""
    types_ = _field_types(cls)
    values: dict[str, Any] = {}
    for source in (preset or {}), (overrides or {}):
        for key, value in source.items():
            if key not in types_:
                raise ConfigError(
                    f"unknown config field {key!r} for {cls.__name__}; fields are: "
                    + ", ".join(sorted(types_))
                )
            values[key] = coerce_value(key, types_[key], value)
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"invalid {cls.__name__}: {exc}") from None


def config_to_dict(config: Any) -> dict[str, Any]:
    """The config as a JSON-able dict (tuples become lists, inf becomes the string 'inf')."""
    return {f.name: to_jsonable(getattr(config, f.name)) for f in dataclasses.fields(config)}


def config_from_dict(cls: type[C], data: Mapping[str, Any]) -> C:
    """Inverse of :func:`config_to_dict`."""
    return resolve_config(cls, overrides=dict(data))


def config_hash(config: Any) -> str:
    """Short stable hash of the config's values (its JSON form)."""
    text = json.dumps(config_to_dict(config), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def field_docs(cls: type) -> dict[str, str]:
    """Docstrings of the fields of a dataclass (the string literal after each field), including
    fields inherited from base classes."""
    import inspect

    docs: dict[str, str] = {}
    for klass in reversed(cls.__mro__):
        if klass is object:
            continue
        try:
            source = inspect.getsource(klass)
        except (OSError, TypeError):
            continue
        tree = ast.parse(inspect.cleandoc("\n" + source) if source.startswith(" ") else source)
        node0 = tree.body[0] if tree.body else None
        body = node0.body if isinstance(node0, ast.ClassDef) else []
        for prev, node in itertools.pairwise(body):
            if (
                isinstance(prev, ast.AnnAssign)
                and isinstance(prev.target, ast.Name)
                and isinstance(node, ast.Expr)
                and isinstance(node.value, ast.Constant)
                and isinstance(node.value.value, str)
            ):
                docs[prev.target.id] = " ".join(node.value.value.split())
    return docs
