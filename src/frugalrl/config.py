"""One validated configuration layer for ``frugalrl run``, ``irl`` and ``transfer``.

Every parameter of frugalrl is a field of a frozen dataclass with a docstring. Ranges live in the
field annotations, written with the constrained types below (``policy_std: PositiveFloat``,
``sample_budget: Samples``), and one function, :func:`validate`, turns a mapping of plain values
(TOML tables, ``--set field=value`` strings, a saved manifest) into the dataclass. The checking
itself is pydantic v2's (``pydantic.TypeAdapter`` over the standard dataclasses, so the classes
stay plain frozen dataclasses and nothing else in frugalrl depends on pydantic): the coercions
(``"3"`` → 3, ``[1, 2]`` → ``(1, 2)``, ``"inf"`` → ∞), the ranges, literals and nested
dataclasses come from a well-kept library instead of three hand-written parsers. This module adds
what pydantic does not do for us:

- unknown fields are refused (pydantic ignores them on standard dataclasses);
- numbers are never read from ``true``/``false``, and NaN is never a valid value;
- size bounds (sample budgets, network widths, iteration counts): a value above the bound is a
  clear error unless the caller passes ``allow_large=True`` (the CLI's ``--allow-large``), so a
  typo like ``sample_budget=1e12`` cannot start a run that never ends or exhausts memory;
- hard bounds that ``allow_large`` does not lift: a generous absolute cap per size type
  (:class:`SizeBound`), the memory a config's arrays need against this machine's physical
  memory (:func:`check_memory`, called by the configs that allocate arrays from their sizes),
  and :func:`memory_guard`, which turns a ``MemoryError`` into a one-line error;
- values of a typed source (a TOML file) checked strictly before validation
  (:func:`check_file_types`): ``"40"`` or ``"yes"`` in a file are refused, while ``--set``
  strings are parsed by the field's type;
- torch devices checked on this machine (``meta`` and devices torch cannot compute on here are
  refused);
- one-line error messages naming the field, the rule and the fix (:class:`ConfigError`);
- ``--set`` strings parsed by the field's type (:func:`parse_cli_value`), dotted paths into
  nested configs (:func:`apply_overrides`), TOML files read with a size limit (:func:`read_toml`);
- :func:`describe`, the text of ``--show-config``: each field's type and range, value, default and
  docstring;
- one seed vocabulary for every command (:func:`add_seed_arguments`, :func:`seeds_from_args`).
"""

from __future__ import annotations

import argparse
import ast
import contextlib
import dataclasses
import inspect
import itertools
import math
import os
import stat
import textwrap
import tomllib
import types
import typing
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, TypeVar

import annotated_types
import pydantic
from pydantic import AfterValidator, BeforeValidator, Field, ValidationInfo

from frugalrl.errors import ConfigError, FrugalError, ParameterError

__all__ = [
    "MAX_CONFIG_BYTES",
    "MAX_SEED",
    "MEMORY_SHARE",
    "Count",
    "DecayFactor",
    "Discount",
    "Epochs",
    "ExplorationStd",
    "FiniteFloat",
    "GridSize",
    "HoldOutFraction",
    "Iterations",
    "LearningRate",
    "NonNegativeFloat",
    "NonNegativeInt",
    "PositiveFloat",
    "PositiveFraction",
    "PositiveInt",
    "PositiveOrInf",
    "Rows",
    "RowsOrZero",
    "Samples",
    "Seed",
    "SizeBound",
    "StdDev",
    "TorchDevice",
    "UnitFraction",
    "UnitInterval",
    "Width",
    "add_config_arguments",
    "add_seed_arguments",
    "apply_overrides",
    "check_fields",
    "check_file_types",
    "check_memory",
    "describe",
    "field_docs",
    "field_type",
    "memory_guard",
    "parse_cli_value",
    "parse_overrides",
    "physical_memory",
    "read_toml",
    "seeds_from_args",
    "validate",
]

C = TypeVar("C")

MAX_CONFIG_BYTES = 1 << 20
"""Largest config file read (1 MiB): a config is a few hundred bytes; ``/dev/zero`` is not one."""

MAX_SEED = 2**32 - 1
"""Largest seed accepted by ``--seeds``/``--seed-list`` (seeds are 32-bit, as Gymnasium's)."""

_MAX_SEEDS = 10_000
"""Largest ``--seeds N``."""


# -- the constraint vocabulary ------------------------------------------------------------------


def _not_bool(value: Any) -> Any:
    if isinstance(value, bool):
        raise ValueError("must be a number, not true/false")
    return value


@dataclasses.dataclass(frozen=True)
class SizeBound:
    """Upper bound on a size (samples, widths, iterations), lifted by ``allow_large=True``
    (``--allow-large``), and a hard bound that nothing lifts. Used as
    ``Annotated[int, ..., AfterValidator(SizeBound(10**8, hard=10**10))]``.

    The hard bound is a generous absolute cap (16 to 1000 times :attr:`cap`): a size beyond it
    cannot run on the machines frugalrl targets (its arrays would not fit, or the run would not
    end), so ``--allow-large`` still ends in a clear error instead of a crash or a hang. What the
    arrays of a whole config need is checked against this machine's memory separately
    (:func:`check_memory`)."""

    cap: int
    """Largest value accepted without ``allow_large``."""
    hard: int | None = None
    """Largest value accepted at all (None: no hard bound)."""

    def __call__(self, value: Any, info: ValidationInfo) -> Any:
        """Refuse ``value`` above :attr:`cap` unless the validation context allows large sizes,
        and above :attr:`hard` always."""
        context = info.context if isinstance(info.context, Mapping) else {}
        items = value if isinstance(value, tuple | list) else [value]
        over_hard = self.hard is not None and any(v > self.hard for v in items)
        if not context.get("allow_large", False) and any(v > self.cap for v in items):
            hint = f"; {self.hard:_} at most even then" if over_hard else ""
            raise ValueError(
                f"must be <= {self.cap:_} (a size bound: pass --allow-large, or "
                f"allow_large=True, to lift it{hint})"
            )
        if over_hard:
            raise ValueError(
                f"must be <= {self.hard:_} (a hard bound that --allow-large does not lift: "
                "larger sizes do not fit in memory or do not finish)"
            )
        return value


_NB = BeforeValidator(_not_bool)

FiniteFloat = Annotated[float, _NB, Field(allow_inf_nan=False)]
"""A finite number."""
PositiveFloat = Annotated[float, _NB, Field(gt=0, allow_inf_nan=False)]
"""A finite number > 0 (step sizes, standard deviations, tolerances)."""
NonNegativeFloat = Annotated[float, _NB, Field(ge=0, allow_inf_nan=False)]
"""A finite number >= 0 (loss weights, ridge terms)."""
PositiveOrInf = Annotated[float, _NB, Field(gt=0)]
"""A number > 0 or ``inf`` (e.g. the forward budget M of ε₁; "inf" in TOML)."""
Discount = Annotated[float, _NB, Field(ge=0, lt=1, allow_inf_nan=False)]
"""A discount factor γ in [0, 1)."""
UnitFraction = Annotated[float, _NB, Field(gt=0, lt=1, allow_inf_nan=False)]
"""A fraction in the open interval (0, 1)."""
UnitInterval = Annotated[float, _NB, Field(ge=0, le=1, allow_inf_nan=False)]
"""A number in the closed interval [0, 1] (shares, undiscounted γ = 1)."""
HoldOutFraction = Annotated[float, _NB, Field(ge=0, lt=1, allow_inf_nan=False)]
"""A share of rows held out, in [0, 1) (0: none)."""
Seed = Annotated[int, _NB, Field(ge=0, le=MAX_SEED)]
"""A seed: an integer in 0..2³²-1."""
PositiveInt = Annotated[int, _NB, Field(ge=1)]
"""An integer >= 1 without an upper bound."""
NonNegativeInt = Annotated[int, _NB, Field(ge=0)]
"""An integer >= 0 without an upper bound."""
Samples = Annotated[int, _NB, Field(ge=1), AfterValidator(SizeBound(10**8, hard=10**10))]
"""A sample budget: 1 ≤ n ≤ 10⁸ (one environment step = one sample); hard bound 10¹⁰."""
Rows = Annotated[int, _NB, Field(ge=1), AfterValidator(SizeBound(10**7, hard=10**9))]
"""A number of dataset rows, states or episodes: 1 ≤ n ≤ 10⁷; hard bound 10⁹ (8 GB per float
column)."""
RowsOrZero = Annotated[int, _NB, Field(ge=0), AfterValidator(SizeBound(10**7, hard=10**9))]
"""A number of dataset rows that may be zero (e.g. a synthetic budget): 0 ≤ n ≤ 10⁷; hard bound
10⁹."""
Count = Annotated[int, _NB, Field(ge=1), AfterValidator(SizeBound(10**6, hard=10**8))]
"""A count of things (initial states, evaluation episodes, restarts, horizons): 1 ≤ n ≤ 10⁶;
hard bound 10⁸."""
GridSize = Annotated[int, _NB, Field(ge=2), AfterValidator(SizeBound(10**4, hard=10**6))]
"""Points of a grid axis: 2 ≤ n ≤ 10⁴; hard bound 10⁶."""
Iterations = Annotated[int, _NB, Field(ge=0), AfterValidator(SizeBound(10**5, hard=10**8))]
"""Iterations of an outer loop: 0 ≤ n ≤ 10⁵; hard bound 10⁸."""
Epochs = Annotated[int, _NB, Field(ge=0), AfterValidator(SizeBound(10**5, hard=10**8))]
"""Training epochs: 0 ≤ n ≤ 10⁵ (0 leaves a model untrained); hard bound 10⁸."""
Width = Annotated[int, _NB, Field(ge=1), AfterValidator(SizeBound(4096, hard=2**16))]
"""A hidden-layer width or batch dimension: 1 ≤ n ≤ 4096; hard bound 65 536 (one square layer
of that width holds 16 GiB of float32 weights)."""


@dataclasses.dataclass(frozen=True)
class _Within:
    """Bounds checked after a type's basic range (``> 0``, finite), so that ``-1`` still reads
    "must be > 0" and ``inf`` "must be a finite number"; each bound comes with its reason."""

    lo: float | None = None
    """Smallest value accepted."""
    hi: float | None = None
    """Largest value accepted."""
    lo_why: str = ""
    """Why smaller values are refused."""
    hi_why: str = ""
    """Why larger values are refused."""

    def __call__(self, value: float) -> float:
        """Refuse ``value`` outside ``[lo, hi]``, with the reason."""
        if self.lo is not None and value < self.lo:
            raise ValueError(f"must be >= {self.lo:g} ({self.lo_why})")
        if self.hi is not None and value > self.hi:
            raise ValueError(f"must be <= {self.hi:g} ({self.hi_why})")
        return value


_POSITIVE = Field(gt=0, allow_inf_nan=False)

StdDev = Annotated[
    float,
    _NB,
    _POSITIVE,
    AfterValidator(
        _Within(
            1e-6,
            1e6,
            "a smaller std overflows the score (a - μ)/σ² of the Gaussian policy",
            "a larger std overflows the sampled actions",
        )
    ),
]
"""A standard deviation of a Gaussian policy: 10⁻⁶ ≤ σ ≤ 10⁶ (below, the score ``(a - μ)/σ²``
of the Gaussian log-density overflows; above, the sampled actions do)."""
ExplorationStd = Annotated[
    float,
    _NB,
    _POSITIVE,
    AfterValidator(
        _Within(
            1e-3,
            1e6,
            "with less exploration noise the actions are a linear function of the states and "
            "the LSTDQ matrix is singular",
            "a larger std overflows the actions",
        )
    ),
]
"""Std of the exploration noise on the actions of demonstrations fitted by LSTDQ:
10⁻³ ≤ σ ≤ 10⁶ (with less noise the actions are a linear function of the states up to
rounding, and the LSTDQ matrix is singular)."""
LearningRate = Annotated[
    float,
    _NB,
    _POSITIVE,
    AfterValidator(_Within(hi=10, hi_why="larger steps diverge on the problems frugalrl ships")),
]
"""A step size: 0 < α ≤ 10 (larger steps diverge on every problem frugalrl ships)."""
PositiveFraction = Annotated[float, _NB, Field(gt=0, le=1, allow_inf_nan=False)]
"""A share in the half-open interval (0, 1] (1: all of it)."""
DecayFactor = PositiveFraction
"""A per-update decay factor in (0, 1] (1: no decay)."""

_DEVICES = ("cpu", "cuda", "mps", "xpu")


def _device_count(kind: str) -> int:
    """Devices of ``kind`` (``cuda``, ``mps``, ``xpu``) torch can compute on here."""
    import torch

    if kind == "cuda":
        return int(torch.cuda.device_count()) if torch.cuda.is_available() else 0
    if kind == "xpu":
        xpu = getattr(torch, "xpu", None)
        return int(xpu.device_count()) if xpu is not None and xpu.is_available() else 0
    return 1 if torch.backends.mps.is_available() else 0


def _check_device(value: str) -> str:
    kind, sep, index = value.partition(":")
    if kind == "meta":
        raise ValueError(
            "'meta' is torch's shape-only device: it holds no data and cannot train a model; "
            "use 'cpu'"
        )
    if kind not in _DEVICES or (sep and not index.isdigit()):
        raise ValueError(
            f"{value!r} is not a torch device; use 'cpu', 'cuda', 'cuda:0', 'mps' or 'xpu'"
        )
    if kind == "cpu":
        return value
    count = _device_count(kind)
    if count == 0:
        raise ValueError(
            f"device {value!r} is not available: torch finds no {kind} device on this machine; "
            "use 'cpu'"
        )
    if sep and int(index) >= count:
        raise ValueError(
            f"device {value!r} is not available: this machine has {count} {kind} device(s), "
            f"numbered from 0; use '{kind}:0' or 'cpu'"
        )
    return value


TorchDevice = Annotated[str, AfterValidator(_check_device)]
"""A torch device this machine can compute on: ``cpu``, or ``cuda``, ``cuda:N``, ``mps``, ``xpu``
when torch finds that device here (``meta``, torch's shape-only device, is refused)."""


# -- hard bounds on memory ----------------------------------------------------------------------

MEMORY_SHARE = 0.5
"""Share of this machine's physical memory the arrays of a config may need
(:func:`check_memory`)."""


def physical_memory() -> int | None:
    """Bytes of physical memory of this machine (``os.sysconf``), or None where unknown."""
    try:
        pages, size = os.sysconf("SC_PHYS_PAGES"), os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, OSError, ValueError):
        return None
    return pages * size if pages > 0 and size > 0 else None


def _gib(nbytes: float) -> str:
    return f"{nbytes / 2**30:.3g} GiB"


def check_memory(parts: Mapping[str, float]) -> None:
    """Refuse a config whose arrays need more than :data:`MEMORY_SHARE` of this machine's
    physical memory: a hard bound that ``allow_large`` does not lift (such a run would end in a
    ``MemoryError``, or be killed by the system, after its output folder was created).

    ``parts`` maps what the arrays come from (e.g. ``"n_starts × demo_horizon"``) to an
    estimate of their bytes; the message names the largest part.

    Raises:
        ConfigError: the parts add up to more than that share of the physical memory.
    """
    total = physical_memory()
    need = float(sum(parts.values()))
    if total is None or not parts or need <= MEMORY_SHARE * total:
        return
    largest = max(parts, key=lambda k: parts[k])
    raise ConfigError(
        f"this config's arrays need about {_gib(need)} ({largest}: {_gib(parts[largest])}), "
        f"more than {MEMORY_SHARE:.0%} of this machine's {_gib(total)} of memory (a hard bound "
        f"that --allow-large does not lift); lower {largest}"
    )


@contextlib.contextmanager
def memory_guard(what: str) -> Iterator[None]:
    """Turn a ``MemoryError`` raised in the block into a one-line :class:`ConfigError` naming
    ``what`` (the config fields whose sizes the failed allocation came from)."""
    try:
        yield
    except MemoryError:
        total = physical_memory()
        have = "" if total is None else f" (this machine has {_gib(total)})"
        raise ConfigError(
            f"not enough memory for {what}{have}; lower the sizes of the config"
        ) from None


# -- validation ---------------------------------------------------------------------------------


_ADAPTERS: dict[Any, pydantic.TypeAdapter[Any]] = {}


def _adapter(cls: Any) -> pydantic.TypeAdapter[Any]:
    adapter = _ADAPTERS.get(cls)
    if adapter is None:
        adapter = _ADAPTERS[cls] = pydantic.TypeAdapter(cls)
    return adapter


def _strip(tp: Any) -> Any:
    """``tp`` without ``Annotated`` wrappers."""
    while typing.get_origin(tp) is Annotated:
        tp = typing.get_args(tp)[0]
    return tp


def _hints(cls: type) -> dict[str, Any]:
    hints = typing.get_type_hints(cls, include_extras=True)
    return {f.name: hints[f.name] for f in dataclasses.fields(cls) if f.init}


def _dataclass_of(tp: Any) -> type | None:
    tp = _strip(tp)
    return tp if isinstance(tp, type) and dataclasses.is_dataclass(tp) else None


def _check_keys(cls: type, data: Mapping[str, Any], where: str, prefix: str = "") -> None:
    hints = _hints(cls)
    for key, value in data.items():
        if key not in hints:
            name = f"{prefix}{key}"
            if where and not prefix:
                raise ConfigError(
                    f"unknown key {name!r} in {where.strip()}; allowed keys: " + ", ".join(hints)
                )
            raise ConfigError(
                f"unknown config field {where}{name!r} of {cls.__name__}; fields are: "
                + ", ".join(sorted(hints))
            )
        sub = _dataclass_of(hints[key])
        if sub is not None and isinstance(value, Mapping):
            _check_keys(sub, value, where, f"{prefix}{key}.")


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


_MESSAGES = {
    "greater_than": "must be > {gt}",
    "greater_than_equal": "must be >= {ge}",
    "less_than": "must be < {lt}",
    "less_than_equal": "must be <= {le}",
    "finite_number": "must be a finite number",
    "int_parsing": "must be an integer",
    "int_type": "must be an integer",
    "int_from_float": "must be an integer",
    "float_parsing": "must be a number",
    "float_type": "must be a number",
    "bool_parsing": "must be true or false",
    "bool_type": "must be true or false",
    "literal_error": "must be one of {expected}",
    "string_type": "must be a string",
    "tuple_type": "must be a list",
    "list_type": "must be a list",
    "dataclass_type": "must be a table of fields",
    "dict_type": "must be a table",
    "missing": "is required (it has no default)",
}


def _message(err: Mapping[str, Any]) -> str:
    kind = str(err.get("type", ""))
    ctx = err.get("ctx") or {}
    if kind == "value_error" and isinstance(ctx.get("error"), Exception):
        text = str(ctx["error"])
    elif kind in _MESSAGES:
        try:
            text = _MESSAGES[kind].format(**ctx)
        except (KeyError, IndexError):
            text = str(err.get("msg", kind))
    else:
        text = str(err.get("msg", kind))
    return " ".join(text.split())


def _format_error(cls: type, exc: pydantic.ValidationError, where: str) -> str:
    errors = exc.errors(include_url=False)
    # Union errors list one entry per arm: report the first arm that is not the None arm.
    err = next((e for e in errors if e.get("type") != "none_required"), errors[0])
    loc = ""
    for part in err.get("loc", ()):
        if isinstance(part, int):
            loc += f"[{part}]"
        elif not str(part).startswith("function-"):
            loc += f".{part}" if loc else str(part)
    msg = _message(err)
    bad = err.get("input")
    if isinstance(bad, float) and math.isnan(bad):
        return f"{where}{loc}: must be a number, got NaN"
    if not loc:  # raised by __post_init__: the message names the field itself
        return f"invalid {where}{cls.__name__}: {msg}"
    shown = _short(err.get("input"))
    skip = "input" not in err or err.get("type") == "missing" or "got" in msg or shown in msg
    got = "" if skip else f" (got {shown})"
    return f"{where}{loc}: {msg}{got}"


def _find_nan(value: Any, path: str) -> str | None:
    if isinstance(value, float) and math.isnan(value):
        return path
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        for f in dataclasses.fields(value):
            found = _find_nan(getattr(value, f.name), f"{path}.{f.name}" if path else f.name)
            if found is not None:
                return found
    if isinstance(value, tuple | list):
        for i, v in enumerate(value):
            found = _find_nan(v, f"{path}[{i}]")
            if found is not None:
                return found
    return None


def validate(
    cls: type[C], data: Mapping[str, Any], *, where: str = "", allow_large: bool = False
) -> C:
    """Build the dataclass ``cls`` from ``data`` (plain values: TOML, JSON or Python), checking
    every field's type and range.

    Missing fields take their defaults; nested dataclass fields take mappings. ``where`` prefixes
    field names in messages (e.g. ``"[solver] "``); ``allow_large`` lifts the size bounds.

    Raises:
        ConfigError: an unknown field, a value of the wrong type or outside its range, a size
            above its bound, NaN; the one-line message names the field and the rule.
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where}{cls.__name__} needs a table of fields, got {_short(data)}")
    _check_keys(cls, data, where)
    try:
        out = _adapter(cls).validate_python(dict(data), context={"allow_large": allow_large})
    except pydantic.ValidationError as exc:
        raise ConfigError(_one_line(_format_error(cls, exc, where))) from None
    except FrugalError as exc:
        raise ConfigError(_one_line(f"invalid {where}{cls.__name__}: {exc}")) from None
    except (TypeError, ValueError, ArithmeticError) as exc:  # a __post_init__ check on odd input
        raise ConfigError(_one_line(f"invalid {where}{cls.__name__}: {exc}")) from None
    nan = _find_nan(out, "")
    if nan is not None:
        raise ConfigError(_one_line(f"{where}{nan}: must be a number, got NaN"))
    result: C = out
    return result


# -- command-line values ------------------------------------------------------------------------

_TRUE = ("true", "yes", "on", "1")
_FALSE = ("false", "no", "off", "0")


def _split_list(text: str) -> list[str]:
    inner = text.strip()
    if inner[:1] in "[(" and inner[-1:] in "])":
        inner = inner[1:-1]
    return [part.strip() for part in inner.split(",") if part.strip()]


def parse_cli_value(text: str, tp: Any) -> Any:
    """Turn a ``--set field=value`` string into a plain value for a field of type ``tp``, for
    :func:`validate` to check: ``"none"`` for optional fields, comma lists (``"0,0.2"``,
    ``"[1, 2]"``) for sequences, ``true``/``false`` for bools, numbers (``"1e3"``, ``"50_000"``,
    ``"inf"``) for numeric fields; anything else stays a string."""
    tp = _strip(tp)
    value = text.strip()
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        if value.lower() in ("none", "null") and type(None) in args:
            return None
        arms = [a for a in args if a is not type(None)]
        return parse_cli_value(value, arms[0]) if len(arms) == 1 else _number_or_text(value)
    if origin in (tuple, list, Sequence) or tp in (tuple, list):
        homogeneous = not args or (len(args) == 2 and args[1] is Ellipsis) or origin is not tuple
        items = _split_list(value)
        if homogeneous:
            item_tp = args[0] if args else Any
            return [parse_cli_value(item, item_tp) for item in items]
        return [parse_cli_value(item, a) for item, a in zip(items, args, strict=False)] + items[
            len(args) :
        ]
    if tp is str or origin is typing.Literal:
        return value
    if tp is bool:
        low = value.lower()
        return True if low in _TRUE else False if low in _FALSE else value
    if _dataclass_of(tp) is not None:
        return value
    return _number_or_text(value)


def _number_or_text(value: str) -> Any:
    try:
        return int(value.replace("_", ""))
    except ValueError:
        pass
    try:
        return float(value.replace("_", ""))
    except ValueError:
        return value


def field_type(cls: type, path: str) -> Any:
    """The annotated type of the field at dotted ``path`` of dataclass ``cls``.

    Raises:
        ConfigError: no such field, or ``path`` names a group of fields (a nested config).
    """
    current: type = cls
    parts = path.split(".")
    for i, part in enumerate(parts):
        hints = _hints(current)
        prefix = ".".join(parts[:i])
        if part not in hints:
            known = ", ".join(sorted(_leaf_paths(current, f"{prefix}." if prefix else "")))
            raise ConfigError(
                _one_line(f"unknown config field {path!r} of {cls.__name__}; fields: {known}")
            )
        sub = _dataclass_of(hints[part])
        if i == len(parts) - 1:
            if sub is not None:
                below = ", ".join(sorted(_leaf_paths(sub, f"{path}.")))
                raise ConfigError(f"{path!r} is a group; set one of its fields: {below}")
            return hints[part]
        if sub is None:
            raise ConfigError(f"{'.'.join(parts[: i + 1])!r} of {cls.__name__} has no fields")
        current = sub
    raise ConfigError(f"empty config field name {path!r}")  # pragma: no cover - split gives >= 1


def _leaf_paths(cls: type, prefix: str = "") -> list[str]:
    out: list[str] = []
    for name, tp in _hints(cls).items():
        sub = _dataclass_of(tp)
        out += _leaf_paths(sub, f"{prefix}{name}.") if sub is not None else [f"{prefix}{name}"]
    return out


def parse_overrides(items: Sequence[str], *, flag: str = "--set") -> dict[str, str]:
    """Parse ``["field=value", ...]`` into a dict; a malformed item raises :class:`ConfigError`."""
    out: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"{flag} takes field=value, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def apply_overrides(
    cls: type, base: Mapping[str, Any], overrides: Mapping[str, Any]
) -> dict[str, Any]:
    """``base`` (a plain nested mapping of ``cls``'s fields) with fields set by dotted path
    (``"autoencoder.epochs"``). String values are parsed by the field's type
    (:func:`parse_cli_value`); other values are taken as they are. The result is still to be
    checked with :func:`validate`."""

    def copy(node: Any) -> Any:
        return {k: copy(v) for k, v in node.items()} if isinstance(node, Mapping) else node

    data: dict[str, Any] = copy(base)
    for key, value in overrides.items():
        tp = field_type(cls, key)
        node = data
        *groups, leaf = key.split(".")
        for g in groups:
            child = node.get(g)
            if not isinstance(child, dict):
                child = {}
                node[g] = child
            node = child
        node[leaf] = parse_cli_value(value, tp) if isinstance(value, str) else value
    return data


# -- files --------------------------------------------------------------------------------------


def read_toml(path: str | os.PathLike[str], *, what: str = "config file") -> dict[str, Any]:
    """Read a TOML file of at most :data:`MAX_CONFIG_BYTES` bytes.

    Raises:
        ConfigError: the path is missing, not a regular file, too large, not UTF-8 or not TOML.
    """
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise ConfigError(f"{what} {p} does not exist") from None
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ConfigError(f"{what} {p} is not a regular file; pass a .toml file")
    try:
        with p.open("rb") as fh:
            raw = fh.read(MAX_CONFIG_BYTES + 1)
    except OSError as exc:
        raise ConfigError(f"cannot read {what} {p}: {exc.strerror or exc}") from None
    if len(raw) > MAX_CONFIG_BYTES:
        raise ConfigError(f"{what} {p} is larger than {MAX_CONFIG_BYTES} bytes; is it a config?")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(f"{what} {p} is not UTF-8 text; pass a .toml file") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p} is not valid TOML: {exc}") from None
    except RecursionError:
        raise ConfigError(f"{p} nests tables or arrays too deeply to be a config") from None


_INFINITY = ("inf", "+inf", "-inf", "infinity", "+infinity", "-infinity")


def _not_typed(loc: str, expected: str, value: Any) -> str:
    shown = f"the string {_short(value)}" if isinstance(value, str) else _short(value)
    return (
        f"{loc}: must be {expected}, not {shown} (a TOML file has typed values: numbers and "
        "true/false are written without quotes, lists in [ ])"
    )


def _item_types(tp: Any, n: int) -> list[Any]:
    """The types of the ``n`` items of a value of sequence type ``tp``."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if not args:
        return [Any] * n
    if origin is not tuple or (len(args) == 2 and args[1] is Ellipsis):
        return [args[0]] * n
    return [*args[:n], *[Any] * max(0, n - len(args))]


def _scalar_problem(value: Any, tp: Any, loc: str) -> str | None:
    """Why ``value`` is not of the scalar type ``tp`` (bool, int, float or a Literal), or None."""
    if typing.get_origin(tp) is typing.Literal:
        choices = typing.get_args(tp)
        if isinstance(value, str) and not any(isinstance(c, str) for c in choices):
            return _not_typed(loc, "one of " + ", ".join(map(repr, choices)), value)
        return None
    if tp is bool:
        wrong = isinstance(value, str | int | float) and not isinstance(value, bool)
        return _not_typed(loc, "true or false", value) if wrong else None
    if isinstance(value, str) and not (tp is float and value.strip().lower() in _INFINITY):
        return _not_typed(loc, "an integer" if tp is int else "a number", value)
    return None


def _sequence_problem(value: Any, tp: Any, loc: str) -> str | None:
    """Why ``value`` is not a list of the item types of the sequence type ``tp``, or None."""
    if isinstance(value, str):
        return _not_typed(loc, "a list", value)
    if not isinstance(value, list | tuple):
        return None  # validate() names the type
    for i, (item, item_tp) in enumerate(zip(value, _item_types(tp, len(value)), strict=True)):
        problem = _typed_problem(item, item_tp, f"{loc}[{i}]")
        if problem is not None:
            return problem
    return None


def _typed_problem(value: Any, tp: Any, loc: str) -> str | None:
    """Why ``value``, read from a typed source, does not have the type ``tp`` asks for (a string
    for a number, a number for true/false, ...), or None. Ranges are left to :func:`validate`."""
    tp = _strip(tp)
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        arms = [a for a in typing.get_args(tp) if a is not type(None)]
        problems = [_typed_problem(value, a, loc) for a in arms]
        return None if any(p is None for p in problems) else problems[0]
    if origin is typing.Literal or tp in (bool, int, float):
        return _scalar_problem(value, tp, loc)
    if origin in (tuple, list, Sequence) or tp in (tuple, list):
        return _sequence_problem(value, tp, loc)
    sub = _dataclass_of(tp)
    if sub is not None and isinstance(value, Mapping):
        return _fields_problem(sub, value, f"{loc}.")
    return None


def _fields_problem(cls: type, data: Mapping[str, Any], prefix: str = "") -> str | None:
    hints = _hints(cls)
    for key, value in data.items():
        if key in hints:  # unknown keys are refused by validate()
            problem = _typed_problem(value, hints[key], f"{prefix}{key}")
            if problem is not None:
                return problem
    return None


def check_file_types(cls: type, data: Mapping[str, Any], *, where: str = "") -> None:
    """Check the values of a typed source (a TOML file) strictly against the field types of the
    dataclass ``cls``, before :func:`validate`: a TOML file has real types, so a string where a
    number or true/false is expected (``n = "40"``, ``flag = "yes"``), a number where true/false
    is expected, or a string where a list is expected is refused instead of being coerced, as
    ``--set`` strings are (:func:`parse_cli_value`). An integer is accepted for a float field,
    a float with an integral value for an integer field, and the string ``"inf"`` (or
    ``"-inf"``) for a float field, TOML's own ``inf`` being accepted too. Nested dataclass
    fields are checked table by table; ranges, unknown fields and everything else are left to
    :func:`validate`. ``where`` prefixes the message (e.g. the file name or ``"[solver] "``).

    Raises:
        ConfigError: a value of the wrong TOML type; the one-line message names the field.
    """
    problem = _fields_problem(cls, data)
    if problem is not None:
        raise ConfigError(_one_line(f"{where}{problem}"))


def add_config_arguments(
    p: argparse.ArgumentParser, *, config_help: str | None = None, set_help: str | None = None
) -> None:
    """The config options every command shares: ``--config FILE.toml`` (when ``config_help``
    is given), ``--set FIELD=VALUE``, ``--show-config`` and ``--allow-large``."""
    if config_help is not None:
        p.add_argument("--config", default=None, metavar="FILE.toml", help=config_help)
    p.add_argument(
        "--set",
        action="append",
        metavar="FIELD=VALUE",
        default=[],
        help=set_help or "override a config field (repeatable)",
    )
    p.add_argument(
        "--show-config",
        action="store_true",
        help="print every config field (type, range, value, default, docstring) and exit",
    )
    p.add_argument(
        "--allow-large",
        action="store_true",
        help="lift the size bounds on sample budgets, widths, iterations and dataset sizes",
    )


# -- seeds --------------------------------------------------------------------------------------


def add_seed_arguments(parser: argparse.ArgumentParser, *, default_help: str) -> None:
    """Add the seed options every frugalrl command shares: ``--seeds N`` (seeds 0..N-1) or
    ``--seed-list 3,5,7``. ``default_help`` says what happens without them."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument(
        "--seeds",
        default=None,
        metavar="N",
        help=f"number of runs, with seeds 0..N-1 ({default_help})",
    )
    group.add_argument(
        "--seed-list", default=None, metavar="S1,S2,...", help="explicit seeds, e.g. 3,5,7"
    )


def _seed_int(text: str, flag: str) -> int:
    try:
        value = int(text.strip().replace("_", ""))
    except ValueError:
        raise ConfigError(f"{flag} takes integers, got {text.strip()!r}") from None
    if not 0 <= value <= MAX_SEED:
        raise ConfigError(f"{flag}: seeds must lie in 0..{MAX_SEED}, got {value}")
    return value


def seeds_from_args(args: argparse.Namespace) -> list[int] | None:
    """The seeds of ``--seeds N`` / ``--seed-list`` (None when neither is given).

    Raises:
        ConfigError: not integers, a seed outside 0..:data:`MAX_SEED`, ``N`` outside
            1..10 000, an empty or repeated ``--seed-list``.
    """
    seed_list = getattr(args, "seed_list", None)
    n = getattr(args, "seeds", None)
    if seed_list is not None:
        parts = str(seed_list).split(",")
        if not any(p.strip() for p in parts):
            raise ConfigError("--seed-list needs at least one seed, e.g. --seed-list 0,1,2")
        seeds = [_seed_int(p, "--seed-list") for p in parts if p.strip()]
        if len(set(seeds)) != len(seeds):
            raise ConfigError(f"--seed-list repeats a seed: {seed_list!r}")
        return seeds
    if n is not None:
        try:
            count = int(str(n).strip())
        except ValueError:
            raise ConfigError(f"--seeds takes a number of runs, got {str(n)!r}") from None
        if not 1 <= count <= _MAX_SEEDS:
            raise ConfigError(f"--seeds must be >= 1 and <= {_MAX_SEEDS}, got {count}")
        return list(range(count))
    return None


# -- --show-config ------------------------------------------------------------------------------


def field_docs(cls: type) -> dict[str, str]:
    """Docstrings of the fields of a dataclass (the string literal after each field), including
    fields inherited from base classes."""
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


def _type_name(tp: Any) -> str:
    tp = _strip(tp)
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin in (typing.Union, types.UnionType):
        return " | ".join(_type_name(a) for a in args)
    if origin is not None:
        inner = ", ".join("..." if a is Ellipsis else _type_name(a) for a in args)
        return f"{getattr(origin, '__name__', str(origin))}[{inner}]"
    if tp is type(None):
        return "None"
    return getattr(tp, "__name__", str(tp))


def _constraints(tp: Any) -> list[str]:
    out: list[str] = []
    while typing.get_origin(tp) is Annotated:
        tp, *meta = typing.get_args(tp)
        for m in meta:
            items = m.metadata if isinstance(m, pydantic.fields.FieldInfo) else [m]
            for item in items:
                if isinstance(item, annotated_types.Gt):
                    out.append(f"> {item.gt}")
                elif isinstance(item, annotated_types.Ge):
                    out.append(f">= {item.ge}")
                elif isinstance(item, annotated_types.Lt):
                    out.append(f"< {item.lt}")
                elif isinstance(item, annotated_types.Le):
                    out.append(f"<= {item.le}")
                elif getattr(item, "allow_inf_nan", None) is False:
                    out.append("finite")
                elif isinstance(item, annotated_types.MinLen):
                    out.append(f"at least {item.min_length} item(s)")
            func = getattr(m, "func", None)
            if isinstance(func, SizeBound):
                out.append(f"<= {func.cap:_} (size bound)")
            elif isinstance(func, _Within):
                out += [
                    f"{op} {v:g}" for op, v in ((">=", func.lo), ("<=", func.hi)) if v is not None
                ]
    origin = typing.get_origin(tp)
    if origin in (tuple, list):
        args = [a for a in typing.get_args(tp) if a is not Ellipsis]
        if args:
            inner = _constraints(args[0])
            out += [f"each {c}" for c in inner]
    return out


def _show(value: Any) -> str:
    if isinstance(value, float) and math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if isinstance(value, tuple):
        return "[" + ", ".join(_show(v) for v in value) + "]"
    return repr(value)


def _default(f: dataclasses.Field[Any]) -> Any:
    if f.default is not dataclasses.MISSING:
        return f.default
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return dataclasses.MISSING


def describe(config: Any, *, prefix: str = "", width: int = 96, defaults: Any = None) -> list[str]:
    """Lines describing every field of a dataclass instance (or class): the dotted name, the type
    and its range, the value (and the default when it differs) and the field's docstring.
    Nested dataclasses are described field by field under their dotted names (their defaults
    are the parent's default instance's, or ``defaults``)."""
    cls = config if isinstance(config, type) else type(config)
    hints = _hints(cls)
    docs = field_docs(cls)
    lines: list[str] = []
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        name = f"{prefix}{f.name}"
        value = getattr(config, f.name) if not isinstance(config, type) else _default(f)
        sub = _dataclass_of(hints[f.name])
        default = _default(f) if defaults is None else getattr(defaults, f.name)
        if sub is not None and dataclasses.is_dataclass(value):
            if f.name in docs:
                lines += textwrap.wrap(f"[{name}] {docs[f.name]}", width, subsequent_indent="    ")
            sub_defaults = default if dataclasses.is_dataclass(default) else None
            lines += describe(value, prefix=f"{name}.", width=width, defaults=sub_defaults)
            continue
        rng = _constraints(hints[f.name])
        head = f"{name}: {_type_name(hints[f.name])}"
        if rng:
            head += f", {', '.join(rng)}"
        if value is dataclasses.MISSING:
            head += " = <required>"
        else:
            head += f" = {_show(value)}"
            if default is not dataclasses.MISSING and default != value:
                head += f"  [default {_show(default)}]"
        lines.append(head)
        if f.name in docs:
            lines += textwrap.wrap(
                docs[f.name], width, initial_indent="    ", subsequent_indent="    "
            )
    return lines


def check_fields(config: Any) -> None:
    """Check every field of the dataclass instance ``config`` against its annotated type (the
    same rules :func:`validate` applies to files and ``--set``), for configs built directly in
    Python. Call it from ``__post_init__``; values are checked, never converted (``"3"`` for an
    int field is refused).

    Raises:
        ParameterError: the first field whose value breaks its type's rule (one line).
    """
    cls = type(config)
    for name, tp in _hints(cls).items():
        value = getattr(config, name)
        if _dataclass_of(tp) is not None and dataclasses.is_dataclass(value):
            continue  # a nested config checked itself when it was built
        try:
            _adapter(tp).validate_python(value, strict=True, context={"allow_large": True})
        except pydantic.ValidationError as exc:
            msg = _message(exc.errors()[0]) if exc.errors() else str(exc)
            raise ParameterError(
                _one_line(f"{cls.__name__}.{name}: {msg}, got {_short(value)}")
            ) from None
        except (FrugalError, ValueError) as exc:
            raise ParameterError(_one_line(f"{cls.__name__}.{name}: {exc}")) from None
