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
from frugalrl.experiments.base import Experiment, Outcome, Unit, UnitContext, UnitResult, register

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


def _aggregate(config: SelftestConfig, results: Mapping[str, UnitResult]) -> Outcome:
    if config.empty:
        return Outcome(results={"n_units": len(results)}, measured="empty units")
    means = np.array([float(np.mean(r["draws"])) for r in results.values()])
    if len(means) >= 2:
        m, lo, hi = seed_ci(means)
        measured = f"mean of unit means {m:.3f} ({seed_ci_label(len(means))} {lo:.3f} to {hi:.3f})"
    else:
        measured = f"single unit mean {float(means[0]):.3f}"
    return Outcome(
        results={"unit_means": {k: float(np.mean(r["draws"])) for k, r in results.items()}},
        measured=measured,
        tables={
            "units": (
                ("key", "mean"),
                [(k, float(np.mean(r["draws"]))) for k, r in results.items()],
            )
        },
        key_numbers={"units": len(results)},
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
        aggregate=_aggregate,
        quick={"n_draws": 3},
        default_seeds=3,
        quick_seeds=2,
    )
)
