"""Hyperparameters of model-predictive control (:mod:`frugalrl.control`).

:class:`PlannerConfig` is a frozen dataclass with a docstring per field, checked on construction
(:func:`frugalrl.config.check_fields`) and settable from the command line with
``frugalrl control --set horizon=40`` (:func:`frugalrl.config.validate`).

The defaults are one setting for every built-in task, chosen on Mountain Car and Pendulum with
learned models, never on the evaluation episodes (``docs/control.md``): the cross-entropy method
with 300 candidate sequences over 60 steps, 4 refinements and 30 elites, the widely used setting
of PETS-style planners (Chua et al. 2018) scaled to a 2-core CPU.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated, Literal

from pydantic import AfterValidator, Field

from frugalrl.config import (
    Count,
    NonNegativeFloat,
    PositiveFloat,
    SizeBound,
    UnitInterval,
    check_fields,
)
from frugalrl.errors import ParameterError

__all__ = ["PLANNERS", "PlannerConfig", "PlannerName"]

PlannerName = Literal["cem", "mppi"]
PLANNERS: tuple[str, ...] = ("cem", "mppi")
"""The planners :class:`~frugalrl.control.MPCPolicy` runs."""

Horizon = Annotated[int, Field(ge=1, strict=True), AfterValidator(SizeBound(10_000, hard=10**6))]
PlanDiscount = Annotated[float, Field(gt=0, le=1, allow_inf_nan=False)]


@dataclass(frozen=True)
class PlannerConfig:
    """A sampling-based model-predictive controller (CEM or MPPI)."""

    planner: PlannerName = "cem"
    """``"cem"``: the cross-entropy method (refit a Gaussian to the best ``elites`` sequences,
    ``iterations`` times, Botev et al. 2013); ``"mppi"``: model-predictive path integral control
    (a return-weighted average of the sampled sequences, Williams et al. 2017)."""
    horizon: Horizon = 60
    """Steps each candidate action sequence is rolled out through the model."""
    samples: Count = 300
    """Candidate action sequences per iteration (batched in one model call per step)."""
    iterations: Count = 4
    """Refinements of the sampling distribution per control step."""
    elites: Count = 30
    """CEM: the best sequences the distribution is refitted to (≤ ``samples``)."""
    init_std: PositiveFloat = 0.5
    """Initial standard deviation of the sampled actions, as a fraction of the half range of the
    action bounds (1 where a bound is infinite)."""
    min_std: NonNegativeFloat = 0.05
    """CEM: floor of the refitted standard deviation, same units as ``init_std``."""
    smoothing: UnitInterval = 0.1
    """Weight of the previous mean/std when refitting (0: take the new fit as it is)."""
    temperature: PositiveFloat = 0.1
    """MPPI: the temperature λ of the weights ``exp((R − max R) / (λ·std R))``, relative to the
    spread of the sampled returns (small: greedy; large: plain average)."""
    discount: PlanDiscount = 1.0
    """Discount of the planned rewards (1: the episode's undiscounted return)."""
    trajectory_sampling: bool = True
    """With an ensemble model: roll each candidate through one member drawn at random for the
    whole horizon (PETS' TS∞) instead of through the ensemble mean."""
    disagreement_penalty: NonNegativeFloat = 0.0
    """With an ensemble model: subtract this times the members' disagreement ``‖std_k f_k‖``
    (env units), summed over the horizon, from each candidate's return."""

    def __post_init__(self) -> None:
        check_fields(self)
        if self.planner == "cem" and self.elites > self.samples:
            raise ParameterError(
                f"PlannerConfig: elites ({self.elites}) must not exceed samples ({self.samples})"
            )
