"""The one validated config layer (frugalrl.config): constrained types, size bounds, one-line
errors, --set strings, dotted overrides, TOML reading, seeds, --show-config text, and a
hypothesis fuzz: any input gives the dataclass or a one-line ConfigError, never another error."""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from frugalrl.config import (
    MAX_CONFIG_BYTES,
    Count,
    Discount,
    FiniteFloat,
    PositiveFloat,
    PositiveOrInf,
    Samples,
    TorchDevice,
    Width,
    add_seed_arguments,
    apply_overrides,
    describe,
    parse_cli_value,
    read_toml,
    seeds_from_args,
    validate,
)
from frugalrl.errors import ConfigError


@dataclass(frozen=True)
class Inner:
    """A nested group."""

    widths: tuple[Width, ...] = (8, 16)
    """Layer widths."""
    device: TorchDevice = "cpu"
    """Torch device."""


@dataclass(frozen=True)
class Outer:
    """A test config."""

    budget: Samples = 1000
    """Samples."""
    std: PositiveFloat = 0.3
    """Policy std."""
    gamma: Discount = 0.9
    """Discount."""
    m: PositiveOrInf = math.inf
    """Budget, inf allowed."""
    goals: tuple[FiniteFloat, ...] = (0.0,)
    """Goals."""
    mode: Literal["sum", "mean"] = "sum"
    """Aggregation."""
    flag: bool = False
    """A switch."""
    cap: Count | None = None
    """Optional count."""
    inner: Inner = Inner()
    """The nested group."""

    def __post_init__(self) -> None:
        if self.mode == "mean" and self.flag:
            raise ConfigError("mode 'mean' does not go with flag")


def test_defaults_and_nested_values() -> None:
    assert validate(Outer, {}) == Outer()
    cfg = validate(Outer, {"inner": {"widths": [4]}, "goals": [1, 2], "m": "inf"})
    assert cfg.inner.widths == (4,) and cfg.goals == (1.0, 2.0) and cfg.m == math.inf


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"std": -1}, r"^std: must be > 0 \(got -1\)$"),
        ({"std": 0}, "std: must be > 0"),
        ({"std": math.inf}, "std: must be a finite number"),
        ({"std": math.nan}, "std: must be a number, got NaN"),
        ({"goals": [0.0, math.nan]}, r"goals\[1\]: must be a number, got NaN"),
        ({"gamma": 1.0}, "gamma: must be < 1"),
        ({"gamma": -0.1}, "gamma: must be >= 0"),
        ({"budget": True}, "budget: must be a number, not true/false"),
        ({"budget": 2.5}, "budget: must be an integer"),
        ({"budget": "many"}, "budget: must be an integer"),
        ({"budget": 10**12}, r"budget: must be <= 100_000_000 \(a size bound: pass --allow-large"),
        ({"inner": {"widths": [10**9]}}, r"inner.widths\[0\]: must be <= 4_096"),
        ({"inner": {"device": "bogus"}}, "inner.device: 'bogus' is not a torch device"),
        ({"inner": "x"}, "inner: must be a table of fields"),
        ({"inner": {"nope": 1}}, "unknown config field 'inner.nope' of Inner"),
        ({"nope": 1}, "unknown config field 'nope' of Outer; fields are: budget"),
        ({"mode": "median"}, "mode: must be one of 'sum' or 'mean'"),
        ({"mode": "mean", "flag": True}, "invalid Outer: mode 'mean' does not go with flag"),
        ({"cap": 0}, "cap: must be >= 1"),
    ],
)
def test_bad_values_give_one_line_errors(data: dict[str, Any], match: str) -> None:
    with pytest.raises(ConfigError, match=match) as exc:
        validate(Outer, data)
    assert "\n" not in str(exc.value)


def test_size_bounds_lift_with_allow_large() -> None:
    cfg = validate(Outer, {"budget": 10**9, "inner": {"widths": [5000]}}, allow_large=True)
    assert cfg.budget == 10**9 and cfg.inner.widths == (5000,)


def test_where_prefix_and_unknown_key_message() -> None:
    with pytest.raises(ConfigError, match=r"^\[sec\] std: must be > 0"):
        validate(Outer, {"std": -2.0}, where="[sec] ")
    with pytest.raises(ConfigError, match=r"unknown key 'zz' in \[sec\]; allowed keys: budget"):
        validate(Outer, {"zz": 1}, where="[sec] ")
    with pytest.raises(ConfigError, match="needs a table of fields"):
        validate(Outer, [1, 2], where="")  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("text", "tp", "expected"),
    [
        ("1e3", int, 1000.0),
        ("50_000", int, 50000),
        ("inf", float, math.inf),
        ("0,0.2", tuple[float, ...], [0, 0.2]),
        ("[1, 2]", tuple[int, ...], [1, 2]),
        ("", tuple[int, ...], []),
        ("none", int | None, None),
        ("3", int | None, 3),
        ("yes", bool, True),
        ("off", bool, False),
        ("maybe", bool, "maybe"),
        ("007", str, "007"),
        ("abc", float, "abc"),
    ],
)
def test_parse_cli_value(text: str, tp: Any, expected: Any) -> None:
    assert parse_cli_value(text, tp) == expected


def test_apply_overrides_by_dotted_path() -> None:
    data = apply_overrides(Outer, {}, {"inner.widths": "2,3", "std": "0.5", "goals": [1.0]})
    assert validate(Outer, data) == Outer(std=0.5, goals=(1.0,), inner=Inner(widths=(2, 3)))
    with pytest.raises(ConfigError, match="'inner' is a group; set one of its fields"):
        apply_overrides(Outer, {}, {"inner": "3"})
    with pytest.raises(ConfigError, match=r"unknown config field 'inner\.zz'"):
        apply_overrides(Outer, {}, {"inner.zz": "3"})
    with pytest.raises(ConfigError, match="'std' of Outer has no fields"):
        apply_overrides(Outer, {}, {"std.x": "3"})


def test_read_toml_refuses_what_is_not_a_small_toml_file(tmp_path: Path) -> None:
    good = tmp_path / "a.toml"
    good.write_text("x = 1\n")
    assert read_toml(good) == {"x": 1}
    cases = {
        Path("/dev/zero"): "is not a regular file",
        tmp_path: "is not a regular file",
        tmp_path / "missing.toml": "does not exist",
    }
    big = tmp_path / "big.toml"
    big.write_text("# " + "x" * MAX_CONFIG_BYTES)
    cases[big] = "larger than"
    binary = tmp_path / "bin.toml"
    binary.write_bytes(b"\xff\xfe\x00x")
    cases[binary] = "not UTF-8"
    bad = tmp_path / "bad.toml"
    bad.write_text("x = [1,\n")
    cases[bad] = "not valid TOML"
    deep = tmp_path / "deep.toml"
    deep.write_text("x = " + "[" * 5000 + "]" * 5000 + "\n")
    cases[deep] = "nests"
    for path, match in cases.items():
        with pytest.raises(ConfigError, match=match):
            read_toml(path)


def _seed_args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_seed_arguments(parser, default_help="default")
    return parser.parse_args(list(argv))


def test_seed_vocabulary() -> None:
    assert seeds_from_args(_seed_args()) is None
    assert seeds_from_args(_seed_args("--seeds", "3")) == [0, 1, 2]
    assert seeds_from_args(_seed_args("--seed-list", "3, 5,7")) == [3, 5, 7]
    for argv, match in [
        (("--seeds", "0"), "--seeds must be >= 1"),
        (("--seeds", "1e12"), "--seeds takes a number"),
        (("--seeds", "100000"), "<= 10000"),
        (("--seed-list=-1",), "seeds must lie in 0..4294967295, got -1"),
        (("--seed-list", "1,x"), "--seed-list takes integers"),
        (("--seed-list", ","), "at least one seed"),
        (("--seed-list", "1,1"), "repeats a seed"),
        (("--seed-list", str(2**40)), "seeds must lie in"),
    ]:
        with pytest.raises(ConfigError, match=match):
            seeds_from_args(_seed_args(*argv))


def test_describe_shows_type_range_value_default_and_docstring() -> None:
    text = "\n".join(describe(Outer(std=0.5)))
    assert "std: float, > 0, finite = 0.5  [default 0.3]" in text
    assert "    Policy std." in text
    assert "budget: int, >= 1, <= 100_000_000 (size bound) = 1000" in text
    assert "mode: 'sum' | 'mean' = 'sum'" in text
    assert "inner.widths: tuple[int, ...], each >= 1, each <= 4_096 (size bound) = [8, 16]" in text
    assert "[inner] The nested group." in text
    assert "m: float, > 0 = inf" in text


_VALUES = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**15), max_value=10**15),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12),
    st.lists(st.one_of(st.integers(-5, 10**6), st.floats(), st.text(max_size=4)), max_size=4),
    st.dictionaries(st.sampled_from(["widths", "device", "x"]), st.integers(-3, 5), max_size=2),
)
_KEYS = st.sampled_from(["budget", "std", "gamma", "m", "goals", "mode", "flag", "cap", "inner"])


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(data=st.dictionaries(st.one_of(_KEYS, st.text(max_size=5)), _VALUES, max_size=4))
def test_fuzz_validate_gives_a_config_or_a_one_line_config_error(data: dict[str, Any]) -> None:
    try:
        cfg = validate(Outer, data)
    except ConfigError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    assert isinstance(cfg, Outer) and cfg.std > 0 and 0 <= cfg.gamma < 1
    assert cfg.budget <= 10**8 and all(math.isfinite(g) for g in cfg.goals)


@settings(max_examples=200, deadline=None)
@given(
    key=st.one_of(_KEYS, st.sampled_from(["inner.widths", "inner.device"]), st.text(max_size=6)),
    text=st.text(max_size=16),
)
def test_fuzz_cli_strings(key: str, text: str) -> None:
    try:
        cfg = validate(Outer, apply_overrides(Outer, {}, {key: text}))
    except ConfigError as exc:
        assert str(exc) and "\n" not in str(exc)
        return
    assert isinstance(cfg, Outer)
