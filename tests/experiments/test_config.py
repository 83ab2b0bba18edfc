"""Config resolution: defaults, presets, config files, --set overrides, type and range errors
(every bad value listed in issue 10), size bounds, hashing, field docs, --show-config text."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import pytest

from frugalrl.errors import ConfigError
from frugalrl.experiments import get_experiment, list_experiments
from frugalrl.experiments.config import (
    config_from_dict,
    config_hash,
    config_to_dict,
    describe_config,
    field_docs,
    load_config_file,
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


# -- the experiment configs through the one config layer ---------------------------------------


# Values that passed validation and failed inside a unit, or gave tracebacks (issue 10).
_SCALAR_BAD = [
    ("policy_std", "-1", "policy_std: must be > 0"),
    ("policy_std", "0", "policy_std: must be > 0"),
    ("policy_std", "inf", "policy_std: must be a finite number"),
    ("learning_rate", "-inf", "learning_rate: must be > 0"),
    ("gamma_expert", "1.5", "gamma_expert: must be < 1"),
    ("n_eval_states", "0", "n_eval_states: must be >= 1"),
    ("irl_horizon", "0", "irl_horizon: must be >= 1"),
    ("irl_n_gammas", "-1", "irl_n_gammas: must be >= 2"),
    ("sample_budget", "1e12", "sample_budget: must be <= 100_000_000 (a size bound"),
    ("max_grad_norm", "-1", "max_grad_norm: must be >= 0"),
    ("tolerance", "nan", "tolerance: must be a number, got NaN"),
]


@pytest.mark.parametrize("experiment", ["irl-sample-efficiency", "irl-vs-real"])
@pytest.mark.parametrize(("field", "text", "match"), _SCALAR_BAD)
def test_listed_bad_values_are_refused(experiment: str, field: str, text: str, match: str) -> None:
    cls = get_experiment(experiment).config_cls
    with pytest.raises(ConfigError) as exc:
        resolve_config(cls, overrides={field: text})
    assert match in str(exc.value) and "\n" not in str(exc.value)


@pytest.mark.parametrize(
    ("experiment", "field", "text", "match"),
    [
        ("lqg-basics", "policy_std", "-1", "policy_std: must be > 0"),
        ("lqg-basics", "gamma", "1", "gamma: must be < 1"),
        ("irl-pitch", "n_eval_states", "0", "n_eval_states: must be >= 1"),
        ("irl-pitch", "eval_gamma", "1.5", "eval_gamma: must be <= 1"),
        ("irl-mountaincar", "sample_budget", "1e12", "size bound"),
        ("irl-landscape", "n_gammas", "1e9", "size bound"),
        ("irl-landscape", "goals", "0,nan", "goals[1]: must be a number, got NaN"),
        ("tl-prediction", "adversarial_iterations", "1e12", "size bound"),
        ("tl-prediction", "test_size", "0", "test_size: must be >= 1"),
        ("tl-control", "eval_episodes", "0", "eval_episodes: must be >= 1"),
        ("tl-synthetic-budget", "budgets", "0,-5", "budgets[1]: must be >= 0"),
        ("selftest", "n_draws", "-3", "n_draws: must be >= 1"),
    ],
)
def test_ranges_of_other_experiments(experiment: str, field: str, text: str, match: str) -> None:
    with pytest.raises(ConfigError) as exc:
        resolve_config(get_experiment(experiment).config_cls, overrides={field: text})
    assert match in str(exc.value)


def test_size_bounds_lift_with_allow_large_and_saved_configs_reload() -> None:
    cls = get_experiment("irl-vs-real").config_cls
    cfg = resolve_config(cls, overrides={"sample_budget": "2e8"}, allow_large=True)
    assert cfg.sample_budget == 200_000_000
    # a saved config (manifest.json) is not re-bounded: the run was started with --allow-large
    assert config_from_dict(cls, config_to_dict(cfg)) == cfg


def test_every_preset_resolves_and_round_trips() -> None:
    for exp in list_experiments():
        cfg = resolve_config(exp.config_cls, preset=exp.quick)
        assert config_from_dict(exp.config_cls, config_to_dict(cfg)) == cfg
        text = describe_config(cfg)
        assert text.count("\n") >= 2 * len(config_to_dict(cfg)) - 1  # a docstring per field


def test_config_file_sits_between_preset_and_set(tmp_path: Path) -> None:
    path = tmp_path / "exp.toml"
    path.write_text("n = 9\nlr = 0.25\ngoals = [0.5]\n")
    cfg = resolve_config(Cfg, preset={"n": 5, "flag": True}, config_file=path, overrides={"n": "2"})
    assert (cfg.n, cfg.lr, cfg.flag, cfg.goals) == (2, 0.25, True, (0.5,))
    path.write_text("[table]\nn = 1\n")
    with pytest.raises(ConfigError, match=r"flat 'field = value' lines; remove the table"):
        load_config_file(path)
    path.write_text("nope = 1\n")
    with pytest.raises(ConfigError, match="unknown config field 'nope'"):
        resolve_config(Cfg, config_file=path)
    with pytest.raises(ConfigError, match="not a regular file"):
        resolve_config(Cfg, config_file="/dev/zero")


def test_describe_config_shows_types_defaults_and_docstrings() -> None:
    text = describe_config(resolve_config(Cfg, overrides={"n": "7"}))
    assert "n: int = 7  [default 3]" in text
    assert "    Number of things." in text
    assert "mode: 'sum' | 'mean' = 'sum'" in text
    assert "budget: float = inf" in text
