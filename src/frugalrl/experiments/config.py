"""Experiment configurations: dataclasses whose fields are the experiment's parameters.

Every experiment's parameters are the fields of one dataclass (with a docstring per field, in the
CleanRL style; ranges in the field annotations, see :mod:`frugalrl.config`). This module resolves
a config from its defaults, a preset (``--quick``), a TOML file (``--config FILE.toml``) and
command-line overrides (``--set field=value``) through the one validated config layer
(:func:`frugalrl.config.validate`), and hashes the result so a run directory can refuse to mix
results of different configs.

A TOML file's values are typed and checked strictly (:func:`frugalrl.config.check_file_types`:
``n = "40"`` is refused), while ``--set`` strings are parsed by the field's type. The hash is
computed on the canonical dump (:func:`config_to_dict`), so equal configs hash equal however
their values were spelled (``16000`` or ``16000.0`` for a float field).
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
    check_file_types,
    describe,
    field_docs,
    field_type,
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
    ``config_file`` (TOML, typed: its values are checked strictly and taken as they are), then
    ``overrides`` (strings from the command line, parsed by the field's type, or Python values).

    Raises:
        ConfigError: an unknown field (the message lists the fields), an ill-typed value (in the
            file: a string where a number or true/false is expected), a value out of range, a
            size above its bound without ``allow_large``, above a hard bound in any case.
    """
    values = apply_overrides(cls, {}, preset or {})
    if config_file is not None:
        doc = load_config_file(config_file)
        for key in doc:
            field_type(cls, key)  # an unknown field: the message lists the fields
        check_file_types(cls, doc, where=f"{config_file}: ")
        values.update(doc)
    values = apply_overrides(cls, values, overrides or {})
    return validate(cls, values, allow_large=allow_large)


def _field_default(f: dataclasses.Field[Any]) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def _same_value(a: Any, b: Any) -> bool:
    """``a == b`` as config values: ``16000 == 16000.0`` and ``(0, 1) == (0.0, 1.0)``, but
    ``True`` is not ``1``."""
    if isinstance(a, tuple | list) and isinstance(b, tuple | list):
        return len(a) == len(b) and all(_same_value(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, bool) != isinstance(b, bool):
        return False
    try:
        return bool(a == b)
    except (TypeError, ValueError):  # pragma: no cover - config values compare
        return False


def config_to_dict(config: Any) -> dict[str, Any]:
    """The config as a canonical JSON-able dict (tuples become lists, inf becomes the string
    'inf'): the values as :func:`~frugalrl.config.validate` gives them, so one config gives one
    dict however its values were spelled (an ``int`` in a float field becomes a float), except
    that a value equal to the field's default is written as the default is (``16000`` for
    irl-pitch's ``thesis_crossover``), which keeps the hashes of the default configs, recorded
    in ``results/records.json``, what they were.

    Raises:
        ConfigError: the config does not validate (it was built without :func:`resolve_config`
            with values out of range); the size bounds are not applied.
    """
    canonical = validate(
        type(config),
        {f.name: getattr(config, f.name) for f in dataclasses.fields(config) if f.init},
        allow_large=True,
    )
    out: dict[str, Any] = {}
    for f in dataclasses.fields(canonical):
        value = getattr(canonical, f.name)
        default = _field_default(f)
        if default is not dataclasses.MISSING and _same_value(value, default):
            value = default
        out[f.name] = to_jsonable(value)
    return out


def config_from_dict(cls: type[C], data: Mapping[str, Any]) -> C:
    """Inverse of :func:`config_to_dict`. The size bounds are not applied again: a saved config
    was checked (with or without ``--allow-large``) when its run started."""
    return validate(cls, dict(data), allow_large=True)


def config_hash(config: Any) -> str:
    """Short stable hash of the config's values: of its canonical JSON form
    (:func:`config_to_dict`), so equal configs hash equal (``--set thesis_crossover=16000``
    hashes as the default ``16000``, a TOML file or a saved ``manifest.json`` as the values they
    restate)."""
    text = json.dumps(config_to_dict(config), sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def describe_config(config: Any) -> str:
    """The text of ``--show-config``: each field's type and range, value, default, docstring."""
    return "\n".join(describe(config))
