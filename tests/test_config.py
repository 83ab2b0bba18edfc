"""The one validated config layer (frugalrl.config): constrained types, size bounds, one-line
errors, --set strings, dotted overrides, TOML reading, seeds, --show-config text, and a
hypothesis fuzz: any input gives the dataclass or a one-line ConfigError, never another error."""

from __future__ import annotations

import argparse
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from frugalrl.config import (
    MAX_CONFIG_BYTES,
    MEMORY_SHARE,
    Count,
    DecayFactor,
    Discount,
    ExplorationStd,
    FiniteFloat,
    GridSize,
    LearningRate,
    PositiveFloat,
    PositiveOrInf,
    Samples,
    StdDev,
    TorchDevice,
    Width,
    add_seed_arguments,
    apply_overrides,
    check_file_types,
    check_memory,
    describe,
    memory_guard,
    parse_cli_value,
    physical_memory,
    read_toml,
    seeds_from_args,
    validate,
)
from frugalrl.errors import ConfigError, FrugalError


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


# -- issue 19: typed TOML values, hard bounds, devices, the step-size and std types -------------


@pytest.mark.parametrize(
    ("data", "match"),
    [
        ({"budget": "40"}, r"^budget: must be an integer, not the string '40' \(a TOML file"),
        ({"flag": "yes"}, r"^flag: must be true or false, not the string 'yes'"),
        ({"flag": 1}, r"^flag: must be true or false, not 1"),
        ({"std": "0.5"}, r"^std: must be a number, not the string '0.5'"),
        ({"goals": "0.1, 0.2"}, r"^goals: must be a list, not the string"),
        ({"goals": [0.1, "0.2"]}, r"^goals\[1\]: must be a number, not the string '0.2'"),
        ({"cap": "3"}, r"^cap: must be an integer, not the string '3'"),
        ({"inner": {"widths": ["8"]}}, r"^inner.widths\[0\]: must be an integer, not the string"),
    ],
)
def test_file_values_are_typed_strictly(data: dict[str, Any], match: str) -> None:
    with pytest.raises(ConfigError, match=match) as exc:
        check_file_types(Outer, data)
    assert "\n" not in str(exc.value)
    # the same strings from --set are parsed by the field's type
    validate(Outer, apply_overrides(Outer, {}, {"budget": "40", "flag": "yes", "std": "0.5"}))


def test_file_values_of_the_right_type_pass() -> None:
    good = {
        "budget": 40,
        "std": 1,  # an integer for a float field
        "m": "inf",  # the one string spelling of a float
        "goals": [0, 0.5],
        "flag": True,
        "mode": "mean",
        "cap": 3,
        "inner": {"widths": [8.0], "device": "cpu"},  # an integral float for an int field
        "nope": "x",  # unknown fields are left to validate()
    }
    check_file_types(Outer, good, where="f.toml: ")
    with pytest.raises(ConfigError, match=r"^f.toml: budget: must be an integer"):
        check_file_types(Outer, {"budget": "1"}, where="f.toml: ")


def _one_field(tp: Any, default: Any) -> type:
    """A config with the single field ``x: tp = default``."""
    return dataclasses.make_dataclass("One", [("x", tp, default)], frozen=True)


@pytest.mark.parametrize(
    ("tp", "text", "match"),
    [
        (StdDev, "1e-300", r"must be >= 1e-06 \(a smaller std overflows"),
        (StdDev, "1e300", r"must be <= 1e\+06"),
        (StdDev, "0", "must be > 0"),
        (StdDev, "inf", "must be a finite number"),
        (ExplorationStd, "0", "must be > 0"),
        (ExplorationStd, "1e-6", r"must be >= 0.001 \(with less exploration noise"),
        (LearningRate, "1e300", r"must be <= 10 \(larger steps diverge"),
        (LearningRate, "-inf", "must be > 0"),
        (LearningRate, "inf", "must be a finite number"),
        (DecayFactor, "1e300", "must be <= 1"),
        (DecayFactor, "0", "must be > 0"),
    ],
)
def test_std_and_step_size_types(tp: Any, text: str, match: str) -> None:
    One = _one_field(tp, 0.5)
    with pytest.raises(ConfigError, match=match):
        validate(One, apply_overrides(One, {}, {"x": text}), allow_large=True)
    assert validate(One, {"x": 0.5}).x == 0.5


@pytest.mark.parametrize(
    ("tp", "value", "hard"),
    [
        (Samples, 10**11, "10_000_000_000"),
        (Count, 10**9, "100_000_000"),
        (GridSize, 10**9, "1_000_000"),
        (Width, 10**6, "65_536"),
    ],
)
def test_hard_bounds_are_not_lifted_by_allow_large(tp: Any, value: int, hard: str) -> None:
    One = _one_field(tp, 2)
    with pytest.raises(ConfigError, match=rf"^x: must be <= {hard} \(a hard bound") as exc:
        validate(One, {"x": value}, allow_large=True)
    assert "\n" not in str(exc.value)
    with pytest.raises(ConfigError, match=rf"a size bound: pass --allow-large.*{hard} at most"):
        validate(One, {"x": value})


def test_check_memory_against_this_machine() -> None:
    total = physical_memory()
    assert total is not None and total > 2**20
    check_memory({"small": 1e6})
    with pytest.raises(ConfigError, match=r"\(huge: .* GiB\), more than 50% .* lower huge$"):
        check_memory({"small": 1.0, "huge": 2 * MEMORY_SHARE * total})


def test_memory_guard_turns_memory_errors_into_one_line_errors() -> None:
    def allocate() -> None:
        raise MemoryError  # what numpy raises for an array that does not fit

    expected = r"^not enough memory for the grid \(this machine has"
    with pytest.raises(ConfigError, match=expected), memory_guard("the grid"):
        allocate()
    with memory_guard("nothing"):
        pass


def test_meta_and_missing_devices_are_refused() -> None:
    import torch

    with pytest.raises(ConfigError, match=r"inner.device: 'meta' is torch's shape-only device"):
        validate(Outer, {"inner": {"device": "meta"}})
    if not torch.cuda.is_available():
        with pytest.raises(ConfigError, match="'cuda:0' is not available: torch finds no cuda"):
            validate(Outer, {"inner": {"device": "cuda:0"}})
    if not torch.backends.mps.is_available():
        with pytest.raises(ConfigError, match="'mps' is not available"):
            validate(Outer, {"inner": {"device": "mps"}})
    assert validate(Outer, {"inner": {"device": "cpu"}}).inner.device == "cpu"


def test_hard_bound_errors_are_frugal_errors() -> None:
    with pytest.raises(FrugalError):
        validate(Outer, {"budget": 10**12}, allow_large=True)
