"""``selftest``: a tiny experiment that checks the runner itself (determinism across backends,
resume after a crash, runner overhead). Each unit draws a few numbers from its generator and may
sleep, so a test can kill a run midway."""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from frugalrl.config import Count, NonNegativeFloat
from frugalrl.evaluation.stats import seed_ci, seed_ci_label
from frugalrl.experiments.base import (
    Aggregation,
    Experiment,
    Outcome,
    Unit,
    UnitContext,
    UnitResult,
    register,
)
from frugalrl.experiments.verdicts import Verdict

__all__ = ["SelftestConfig"]


@dataclass(frozen=True)
class SelftestConfig:
    """Parameters of the runner self-test."""

    n_settings: Count = 2
    """Number of settings; units are settings × seeds."""
    n_draws: Count = 5
    """Numbers drawn by each unit."""
    sleep: NonNegativeFloat = 0.0
    """Seconds each unit sleeps (to test interruption and resume)."""
    empty: bool = False
    """Return an empty result (to measure runner overhead)."""


def _units(config: SelftestConfig, seeds: Sequence[int]) -> list[Unit]:
    return [
        Unit(key=f"setting={k}/seed={s}", seed=s, params={"setting": k})
        for k in range(config.n_settings)
        for s in seeds
    ]


def _run_unit(config: SelftestConfig, unit: Unit, ctx: UnitContext) -> UnitResult:
    if config.empty:
        return {}
    if config.sleep > 0:
        time.sleep(config.sleep)
    return {
        "draws": ctx.rng.standard_normal(config.n_draws),
        "setting": int(unit.params["setting"]),
        "int_seed": ctx.seed,
    }


@dataclass(frozen=True)
class SelftestSummary:
    """What :func:`summarize` computes from the unit results."""

    empty: bool
    """The units returned empty results (``empty``: the runner-overhead measurement)."""
    n_units: int
    """Number of unit results."""
    unit_means: Mapping[str, float]
    """Unit key → mean of its draws, in the order of the results (empty when ``empty``)."""
    mean_ci: tuple[float, float | None, float | None] | None
    """``(mean, lo, hi)`` of the unit means over units (None with fewer than two units)."""


def summarize(config: SelftestConfig, results: Mapping[str, UnitResult]) -> SelftestSummary:
    """The mean of each unit's draws and their seed confidence interval."""
    if config.empty:
        return SelftestSummary(empty=True, n_units=len(results), unit_means={}, mean_ci=None)
    unit_means = {k: float(np.mean(r["draws"])) for k, r in results.items()}
    means = np.array(list(unit_means.values()))
    return SelftestSummary(
        empty=False,
        n_units=len(results),
        unit_means=unit_means,
        mean_ci=seed_ci(means) if len(means) >= 2 else None,
    )


def decide(config: SelftestConfig, summary: SelftestSummary) -> Verdict:
    """The self-test's verdict.

    Rule: the self-test checks the runner, not a claim of the thesis, so there is never a
    verdict (``reproduced`` is None).
    """
    return Verdict(reproduced=None, reason="the runner self-test makes no claim")


_MEASURED = "mean of unit means {mean:.3f} ({ci_label} {lo:.3f} to {hi:.3f})"
"""The measured prose of two units or more; :func:`render` fills it."""

_MEASURED_SINGLE = "single unit mean {mean:.3f}"
"""The measured prose of a single unit."""


def render(config: SelftestConfig, summary: SelftestSummary, verdict: Verdict) -> Outcome:
    """The table of unit means, the unit count and the measured prose."""
    if summary.empty:
        return Outcome(
            results={"n_units": summary.n_units},
            measured="empty units",
            reproduced=verdict.reproduced,
        )
    if summary.mean_ci is not None:
        m, lo, hi = summary.mean_ci
        measured = _MEASURED.format(mean=m, ci_label=seed_ci_label(summary.n_units), lo=lo, hi=hi)
    else:
        measured = _MEASURED_SINGLE.format(mean=next(iter(summary.unit_means.values())))
    return Outcome(
        results={"unit_means": dict(summary.unit_means)},
        measured=measured,
        tables={"units": (("key", "mean"), list(summary.unit_means.items()))},
        key_numbers={"units": summary.n_units},
        reproduced=verdict.reproduced,
    )


register(
    Experiment(
        name="selftest",
        title="Runner self-test",
        thesis_ref="-",
        claim="Units are independent and reproducible: any backend, and a resumed run, give "
        "identical results.",
        config_cls=SelftestConfig,
        units=_units,
        run_unit=_run_unit,
        aggregate=Aggregation(summarize, decide, render),
        quick={"n_draws": 3},
        default_seeds=3,
        quick_seeds=2,
    )
)
