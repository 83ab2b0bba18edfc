"""Config resolution: defaults, presets, --set overrides, type errors, hashing, field docs."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import pytest

from frugalrl.errors import ConfigError
from frugalrl.experiments.config import (
    config_from_dict,
    config_hash,
    config_to_dict,
    field_docs,
    parse_overrides,
    resolve_config,
)


@dataclass(frozen=True)
class Cfg:
    """A test config."""

    n: int = 3
    """Number of things."""
    lr: float = 0.1
    """Learning rate."""
    flag: bool = False
    """A switch."""
    goals: tuple[float, ...] = (0.0, 0.1)
    """Goals."""
    mode: Literal["sum", "mean"] = "sum"
    """Aggregation."""
    budget: float = math.inf
    """Budget (inf allowed)."""
    name: str | None = None
    """Optional name."""


def test_defaults_preset_and_overrides_apply_in_order() -> None:
    cfg = resolve_config(Cfg, preset={"n": 5, "lr": 0.5}, overrides={"n": "7", "flag": "true"})
    assert (cfg.n, cfg.lr, cfg.flag) == (7, 0.5, True)


@pytest.mark.parametrize(
    ("field", "text", "expected"),
    [
        ("goals", "0,0.2,0.4", (0.0, 0.2, 0.4)),
        ("goals", "[0.3]", (0.3,)),
        ("n", "1e3", 1000),
        ("budget", "inf", math.inf),
        ("mode", "mean", "mean"),
        ("name", "none", None),
        ("name", "abc", "abc"),
    ],
)
def test_string_values_are_coerced(field: str, text: str, expected: object) -> None:
    assert getattr(resolve_config(Cfg, overrides={field: text}), field) == expected


@pytest.mark.parametrize(
    ("field", "text", "match"),
    [
        ("n", "abc", "integer"),
        ("n", "2.5", "integer"),
        ("lr", "fast", "number"),
        ("lr", "nan", "NaN"),
        ("flag", "maybe", "true or false"),
        ("mode", "median", "one of"),
        ("goals", "a,b", "number"),
        ("nope", "1", "unknown config field 'nope'"),
    ],
)
def test_bad_values_raise_config_error(field: str, text: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        resolve_config(Cfg, overrides={field: text})


def test_parse_overrides_rejects_items_without_equals() -> None:
    assert parse_overrides(["a=1", "b = x=y"]) == {"a": "1", "b": "x=y"}
    with pytest.raises(ConfigError, match="field=value"):
        parse_overrides(["oops"])


def test_dict_round_trip_and_hash() -> None:
    cfg = resolve_config(Cfg, overrides={"goals": "0.4", "budget": "inf"})
    data = config_to_dict(cfg)
    assert data["budget"] == "inf"
    assert config_from_dict(Cfg, data) == cfg
    assert config_hash(cfg) == config_hash(config_from_dict(Cfg, data))
    assert config_hash(cfg) != config_hash(Cfg())


def test_field_docs_reads_the_docstring_of_each_field() -> None:
    docs = field_docs(Cfg)
    assert docs["lr"] == "Learning rate."
    assert set(docs) == {"n", "lr", "flag", "goals", "mode", "budget", "name"}


@dataclass(frozen=True)
class Derived(Cfg):
    """A config that inherits fields."""

    extra: int = 1
    """An extra field."""


def test_field_docs_include_inherited_fields() -> None:
    docs = field_docs(Derived)
    assert docs["extra"] == "An extra field."
    assert docs["lr"] == "Learning rate."
