"""Experiment configurations: dataclasses whose fields are the experiment's parameters.

Every experiment's parameters are the fields of one dataclass (with a docstring per field, in the
CleanRL style; ranges in the field annotations, see :mod:`frugalrl.config`). This module resolves
a config from its defaults, a preset (``--quick``), a TOML file (``--config FILE.toml``) and
command-line overrides (``--set field=value``) through the one validated config layer
(:func:`frugalrl.config.validate`), and hashes the result so a run directory can refuse to mix
results of different configs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Mapping
from typing import Any, TypeVar

from frugalrl._io import to_jsonable
from frugalrl.config import (
    apply_overrides,
    describe,
    field_docs,
    parse_overrides,
    read_toml,
    validate,
)
from frugalrl.errors import ConfigError

__all__ = [
    "config_from_dict",
    "config_hash",
    "config_to_dict",
    "describe_config",
    "field_docs",
    "load_config_file",
    "parse_overrides",
    "resolve_config",
]

C = TypeVar("C")


def load_config_file(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The fields of an experiment config from a TOML file (``key = value`` lines at top level).

    Raises:
        ConfigError: unreadable, too large or not TOML, or holding a table (experiment configs
            are flat).
    """
    doc = read_toml(path)
    tables = sorted(k for k, v in doc.items() if isinstance(v, dict))
    if tables:
        raise ConfigError(
            f"{path}: experiment configs are flat 'field = value' lines; remove the table "
            f"[{tables[0]}]"
        )
    return doc


def resolve_config(
    cls: type[C],
    *,
    preset: Mapping[str, Any] | None = None,
    overrides: Mapping[str, Any] | None = None,
    config_file: str | os.PathLike[str] | None = None,
    allow_large: bool = False,
) -> C:
    """Build ``cls`` from its defaults, then ``preset`` values, then the fields of
    ``config_file`` (TOML), then ``overrides`` (strings from the command line or Python values).

    Raises:
        ConfigError: an unknown field (the message lists the fields), an ill-typed value, a value
            out of range, a size above its bound without ``allow_large``.
    """
    values: dict[str, Any] = {}
    sources: list[Mapping[str, Any]] = [preset or {}]
    if config_file is not None:
        sources.append(load_config_file(config_file))
    sources.append(overrides or {})
    for source in sources:
        values = apply_overrides(cls, values, source)
    return validate(cls, values, allow_large=allow_large)


def config_to_dict(config: Any) -> dict[str, Any]:
    """The config as a JSON-able dict (tuples become lists, inf becomes the string 'inf')."""
    return {f.name: to_jsonable(getattr(config, f.name)) for f in dataclasses.fields(config)}


def config_from_dict(cls: type[C], data: Mapping[str, Any]) -> C:
    """Inverse of :func:`config_to_dict`. The size bounds are not applied again: a saved config
    was checked (with or without ``--allow-large``) when its run started."""
    return validate(cls, dict(data), allow_large=True)


def config_hash(config: Any) -> str:
    """Short stable hash of the config's values (its JSON form)."""
    text = json.dumps(config_to_dict(config), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def describe_config(config: Any) -> str:
    """The text of ``--show-config``: each field's type and range, value, default, docstring."""
    return "\n".join(describe(config))
