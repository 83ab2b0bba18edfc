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
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, TypeVar

import annotated_types
import pydantic
from pydantic import AfterValidator, BeforeValidator, Field, ValidationInfo

from frugalrl.errors import ConfigError, FrugalError

__all__ = [
    "MAX_CONFIG_BYTES",
    "MAX_SEED",
    "Count",
    "Discount",
    "Epochs",
    "FiniteFloat",
    "GridSize",
    "HoldOutFraction",
    "Iterations",
    "NonNegativeFloat",
    "NonNegativeInt",
    "PositiveFloat",
    "PositiveInt",
    "PositiveOrInf",
    "Rows",
    "RowsOrZero",
    "Samples",
    "Seed",
    "SizeBound",
    "TorchDevice",
    "UnitFraction",
    "UnitInterval",
    "Width",
    "add_config_arguments",
    "add_seed_arguments",
    "apply_overrides",
    "describe",
    "field_docs",
    "field_type",
    "parse_cli_value",
    "parse_overrides",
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
    (``--allow-large``). Used as ``Annotated[int, ..., AfterValidator(SizeBound(10**8))]``."""

    cap: int
    """Largest value accepted without ``allow_large``."""

    def __call__(self, value: Any, info: ValidationInfo) -> Any:
        """Refuse ``value`` above :attr:`cap` unless the validation context allows large sizes."""
        context = info.context if isinstance(info.context, Mapping) else {}
        items = value if isinstance(value, tuple | list) else [value]
        if not context.get("allow_large", False) and any(v > self.cap for v in items):
            raise ValueError(
                f"must be <= {self.cap:_} (a size bound: pass --allow-large, or "
                "allow_large=True, to lift it)"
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
Samples = Annotated[int, _NB, Field(ge=1), AfterValidator(SizeBound(10**8))]
"""A sample budget: 1 ≤ n ≤ 10⁸ (one environment step = one sample)."""
Rows = Annotated[int, _NB, Field(ge=1), AfterValidator(SizeBound(10**7))]
"""A number of dataset rows, states or episodes: 1 ≤ n ≤ 10⁷."""
RowsOrZero = Annotated[int, _NB, Field(ge=0), AfterValidator(SizeBound(10**7))]
"""A number of dataset rows that may be zero (e.g. a synthetic budget): 0 ≤ n ≤ 10⁷."""
Count = Annotated[int, _NB, Field(ge=1), AfterValidator(SizeBound(10**6))]
"""A count of things (initial states, evaluation episodes, restarts): 1 ≤ n ≤ 10⁶."""
GridSize = Annotated[int, _NB, Field(ge=2), AfterValidator(SizeBound(10**4))]
"""Points of a grid axis: 2 ≤ n ≤ 10⁴."""
Iterations = Annotated[int, _NB, Field(ge=0), AfterValidator(SizeBound(10**5))]
"""Iterations of an outer loop: 0 ≤ n ≤ 10⁵."""
Epochs = Annotated[int, _NB, Field(ge=0), AfterValidator(SizeBound(10**5))]
"""Training epochs: 0 ≤ n ≤ 10⁵ (0 leaves a model untrained)."""
Width = Annotated[int, _NB, Field(ge=1), AfterValidator(SizeBound(4096))]
"""A hidden-layer width or batch dimension: 1 ≤ n ≤ 4096."""

_DEVICES = ("cpu", "cuda", "mps", "xpu", "meta")


def _check_device(value: str) -> str:
    kind, sep, index = value.partition(":")
    if kind not in _DEVICES or (sep and not index.isdigit()):
        raise ValueError(
            f"{value!r} is not a torch device; use 'cpu', 'cuda', 'cuda:0', 'mps' or 'xpu'"
        )
    return value


TorchDevice = Annotated[str, AfterValidator(_check_device)]
"""A torch device name: ``cpu``, ``cuda``, ``cuda:N``, ``mps``, ``xpu`` (availability is checked
when the device is used)."""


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
    skip = "input" not in err or "got" in msg or shown in msg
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
