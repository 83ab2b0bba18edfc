"""What an experiment is: a config dataclass, independent units of work, and an aggregation.

An :class:`Experiment` is plain data plus three module-level functions, so the runner can ship a
unit to another process (or a Ray worker) by name:

- ``units(config, seeds) -> list[Unit]``: the independent pieces of work (seed × setting);
- ``run_unit(config, unit, ctx) -> dict``: one piece; returns JSON-able values and numpy arrays;
- ``aggregate(config, results) -> Outcome``: curves with confidence intervals, tables,
  figures and the sentence that sets the measured outcome beside the thesis's claim.

An aggregation is three pure steps, bundled by :class:`Aggregation`:
``summarize(config, results) -> S`` (the statistics, a frozen dataclass of the module),
``decide(config, S) -> Verdict`` (calls the module's named verdict function, whose docstring
states the rule) and ``render(config, S, verdict) -> Outcome`` (figures, tables and prose, which
decides nothing). Each step can be called and tested on its own.
"""

from __future__ import annotations

import re
import zlib
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, Literal, TypeVar

import numpy as np

from frugalrl.errors import ConfigError
from frugalrl.experiments.verdicts import Verdict

__all__ = [
    "PRESETS",
    "Aggregation",
    "Experiment",
    "Outcome",
    "Preset",
    "Unit",
    "UnitContext",
    "UnitResult",
    "get_experiment",
    "list_experiments",
    "register",
    "unit_seed_sequence",
    "verdict_label",
]

Preset = Literal["full", "quick"]
"""Which preset a run used: ``"full"`` (the thesis's settings, possibly with ``--set``
overrides) or ``"quick"`` (the ``--quick`` preset, too small to decide the claim)."""

PRESETS: tuple[Preset, ...] = ("full", "quick")

QUICK_VERDICT = "indicative (quick preset)"
"""How a quick run's verdict starts: a quick preset never reproduces a claim."""


def verdict_label(reproduced: bool | None, preset: Preset) -> str:
    """The verdict written in ``summary.md``, ``results.json`` and the report.

    A full run says ``reproduced`` / ``NOT reproduced`` / ``see measured outcome``. A quick run is
    too small to decide the claim, so it says ``indicative (quick preset)`` followed by whether its
    numbers are consistent with the claim, and never ``reproduced``.
    """
    if preset not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; use one of {', '.join(PRESETS)}")
    if preset == "quick":
        detail = {
            True: "consistent with the claim",
            False: "not consistent with the claim",
            None: "see measured outcome",
        }[reproduced]
        return f"{QUICK_VERDICT}: {detail}"
    return {True: "reproduced", False: "NOT reproduced", None: "see measured outcome"}[reproduced]


UnitResult = dict[str, Any]
"""What a unit returns: JSON-able scalars/lists/strings and numpy arrays."""

_KEY_RE = re.compile(r"^[A-Za-z0-9_.=,+-]+(/[A-Za-z0-9_.=,+-]+)*$")


@dataclass(frozen=True)
class Unit:
    """One independent piece of work of an experiment."""

    key: str
    """Unique, file-system safe name, e.g. ``"reward=irl/seed=3"``."""
    seed: int
    """The run's seed (from ``--seeds``/``--seed-list``); the unit's randomness derives from it."""
    params: Mapping[str, Any] = field(default_factory=dict)
    """JSON-able parameters of this unit's setting (e.g. ``{"reward": "irl"}``)."""

    def __post_init__(self) -> None:
        if not _KEY_RE.match(self.key):
            raise ConfigError(f"unit key {self.key!r} is not file-system safe")


def unit_seed_sequence(experiment: str, unit: Unit) -> np.random.SeedSequence:
    """Deterministic seed sequence of a unit, from the experiment name, its key and seed."""
    return np.random.SeedSequence(
        [int(unit.seed), zlib.crc32(experiment.encode()), zlib.crc32(unit.key.encode())]
    )


@dataclass(frozen=True)
class UnitContext:
    """What the runner hands a unit besides its config."""

    rng: np.random.Generator
    """The unit's generator (derived with :func:`unit_seed_sequence`)."""
    seed: int
    """A 32-bit integer seed derived from the same sequence, for libraries that want an int."""
    progress: bool = False
    """Whether the unit may show its own progress bar (only when running serially)."""


@dataclass(frozen=True)
class Outcome:
    """What :attr:`Experiment.aggregate` produces; the runner writes it to the output folder."""

    results: dict[str, Any]
    """Machine-readable key results (written to ``results.json``)."""
    measured: str
    """One or two sentences: the measured outcome, to set beside the thesis's claim."""
    figures: dict[str, Any] = field(default_factory=dict)
    """Name → matplotlib Figure, written as ``NAME.png``."""
    tables: dict[str, tuple[Sequence[str], Sequence[Sequence[Any]]]] = field(default_factory=dict)
    """Name → (header, rows), written as ``NAME.csv``."""
    key_numbers: dict[str, Any] = field(default_factory=dict)
    """A few headline figures for the summary and the report (name → value)."""
    reproduced: bool | None = None
    """Whether the measured numbers meet the thesis's claim (None: not a yes/no claim, or not
    decidable, e.g. because the reference itself failed). The runner turns it into the verdict
    with :func:`verdict_label`: in a quick run it is only indicative."""
    notes: str = ""
    """Deviations from the thesis, caveats (markdown)."""

    def verdict(self, preset: Preset) -> str:
        """The verdict of this outcome in a run with ``preset`` (:func:`verdict_label`)."""
        return verdict_label(self.reproduced, preset)


ConfigT = TypeVar("ConfigT")
StatsT = TypeVar("StatsT")
VerdictT = TypeVar("VerdictT", bound=Verdict)


@dataclass(frozen=True)
class Aggregation(Generic[ConfigT, StatsT, VerdictT]):
    """An experiment's aggregation as three pure steps; calling it runs them in order.

    ``render(config, stats, decide(config, stats))`` with ``stats = summarize(config, results)``.
    """

    summarize: Callable[[ConfigT, Mapping[str, UnitResult]], StatsT]
    """Unit results → the statistics the verdict and the rendering use (no figures, no prose)."""
    decide: Callable[[ConfigT, StatsT], VerdictT]
    """Statistics → the verdict (a :class:`Verdict` or a module's subclass of it), through the
    module's named verdict function."""
    render: Callable[[ConfigT, StatsT, VerdictT], Outcome]
    """Statistics and verdict → figures, tables, key numbers and prose; decides nothing."""

    def __call__(self, config: ConfigT, results: Mapping[str, UnitResult]) -> Outcome:
        stats = self.summarize(config, results)
        return self.render(config, stats, self.decide(config, stats))


@dataclass(frozen=True)
class Experiment:
    """A registered experiment."""

    name: str
    """Command-line name, e.g. ``"irl-landscape"``."""
    title: str
    """Human title."""
    thesis_ref: str
    """Where in the thesis, e.g. ``"Fig 3.1"``."""
    claim: str
    """The thesis's claim this experiment tests."""
    config_cls: type
    """Config dataclass; its defaults are the thesis's settings."""
    units: Callable[[Any, Sequence[int]], list[Unit]]
    """Independent units for a config and a list of seeds."""
    run_unit: Callable[[Any, Unit, UnitContext], UnitResult]
    """Runs one unit."""
    aggregate: Callable[[Any, Mapping[str, UnitResult]], Outcome]
    """Aggregates all unit results (keyed by unit key)."""
    quick: Mapping[str, Any] = field(default_factory=dict)
    """Overrides of the ``--quick`` preset (finishes in under a minute here)."""
    default_seeds: int = 1
    """Number of runs (seeds 0..n-1) when ``--seeds`` is not given (e.g. 10 for Fig 3.2)."""
    quick_seeds: int = 1
    """Number of runs in the ``--quick`` preset."""


_REGISTRY: dict[str, Experiment] = {}


def register(experiment: Experiment) -> Experiment:
    """Add an experiment to the registry (re-registering the same name replaces it)."""
    _REGISTRY[experiment.name] = experiment
    return experiment


def _load_builtin() -> None:
    # Importing the package registers the built-in experiments.
    import frugalrl.experiments  # noqa: F401


def list_experiments() -> list[Experiment]:
    """All registered experiments, sorted by name."""
    _load_builtin()
    return [_REGISTRY[k] for k in sorted(_REGISTRY)]


def get_experiment(name: str) -> Experiment:
    """The experiment called ``name``; unknown names raise :class:`ConfigError` with the list."""
    _load_builtin()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise ConfigError(
            f"unknown experiment {name!r}; known experiments: {', '.join(sorted(_REGISTRY))}"
        ) from None
