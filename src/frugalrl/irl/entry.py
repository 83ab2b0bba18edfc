"""``frugalrl irl --config FILE.toml [--out DIR]``: sample-aware IRL (thesis §3.4, SPEC §5) from a
configuration file, for users with expert demonstrations but no reward.

The TOML file names the expert data, the expert policy (fitted from the demonstrations when only
demonstrations exist), the reward features φ, the Q features ψ, the learner's policy features,
the constants of (3.52)/(3.55) and the solver; the command solves ``min_{θ, γ} F(θ, γ)`` and
writes the result. Layout (every key except ``data.path`` and ``reward_features`` is optional;
the values shown are the defaults: the ``recover-expert`` formulation, ψ with linear and constant
terms and an affine learner; ``name = "quadratic"`` for ψ and ``name = "linear"`` for the learner
are the printed (3.55), the ``thesis-literal`` preset)::

    [data]
    path = "demos.npz"        # frugalrl .npz (relative to the TOML file) or "minari:DATASET_ID"
    irl_states = "data"       # D_IRL: "data" (the demonstrations' states) or another .npz
    max_irl_states = 0        # > 0: a random subset of that many D_IRL states (with `seed`)
    seed = 0

    [expert]
    policy = "fit"            # "fit": least squares of the demonstrated actions on the learner's
                              # policy features; or "package.module:callable" (states -> actions;
                              # an import path: needs --allow-import, it runs that module's code)
    # kwargs = {...}          # with a callable: it is a factory called with these arguments
    # eta = [-0.5884]         # or explicit parameters in the learner's class

    [reward_features]         # φ(s, a): a frugalrl feature name (e.g. "lqg_reward") or, with
    name = "..."              # --allow-import, "package.module:factory"; the other keys are
                              # its keyword arguments (make_features)
    [q_features]              # ψ(s, a) of LSTDQ
    name = "quadratic"
    linear = true
    constant = true
    [policy_features]         # x(s) of the learner π_η(s) = η x(s), here [s, 1]
    name = "linear"
    constant = true

    [irl]                     # IRLProblem fields
    N = 0                     # IRL sample count of ε₂ (0: |D_IRL|)
    M = "inf"                 # forward budget of ε₁ ("inf" or a number > 0)
    c1 = 0.01
    c2 = 0.01
    theta_set = "auto"        # "simplex" (lqg_reward features) or "ball" (any other), or set it
    gamma_max = 0.99
    aggregate = "sum"         # or "mean"
    slack = "once"            # or "per_state"
    distance = "w2"           # or "w2_squared"
    infeasible_as = "exclude" # or "sup"
    lstd_ridge = 0.0

    [solver]
    method = "auto"           # "grid_refine" (a grid of F, then the outer loop 3.57) on the
                              # simplex, "gradient" (3.57 only) on the ball
    n_gammas = 100            # grid discounts in [0, gamma_max]
    n_thetas = 101            # grid values of θ₀ (two reward features on the simplex)
    lattice_resolution = 10   # simplex lattice step 1/resolution (more than two features)
    n_starts = 1              # lowest grid points refined
    inner = "auto"            # inner solver: "auto", "exact", "ascent" or "general"
    n_restarts = 8            # SLSQP starts of the general inner solver
    max_iter = 300
    step_theta = 1.0
    step_gamma = 1.0
    nonsmooth = true
    seed = 0
    # start_theta = [0.5, 0.5]   # method = "gradient": start point (default: center of Θ)
    # start_gamma = 0.495

    [compare]                 # the IRL reward beside BC and the baselines (frugalrl.irl.compare)
    enabled = true            # hold out demonstrations, fit BC, the baselines and solve again
    held_out = 0.25           # on the rest, recommend by the paired held-out action error
    baselines = "auto"        # "auto" (all), "none" or a list of "maxent", "projection",
                              # "max_margin", "girl"
    baseline_gamma = 0.9      # the discount the baselines assume (sample-aware IRL learns γ)

    [validation]              # the forward-learner check (frugalrl.irl.forward_validation)
    forward = "auto"          # "auto": when the closed form is unavailable; "always"; "never"
    samples = 1500000         # model steps of the forward learner (REINFORCE)
    # env = "MyEnv-v0"        # run the learner in this Gymnasium env instead of fitted dynamics

    [output]
    dir = "irl-out"           # --out overrides

Outputs (all computed before the first file is written; every file written atomically):
``irl_result.json`` + ``irl_result.npz`` (:meth:`IRLResult.save`; ``IRLResult.load`` reads them
back, with the reward features when they are quadratic forms), ``results.json`` (θ*, γ*, η*, F*,
λ*, stop reason, data and expert summary, the resolved configuration), ``summary.md``,
``history.png`` (F, γ and θ along the outer iterations) and, for a 2-feature grid,
``landscape.png``. Every result is validated (:mod:`frugalrl.irl.validation`): when φ is made of
quadratic forms (generic maps that are, e.g. ``name = "quadratic"``, are rewritten as
:class:`~frugalrl.irl.QuadraticFormFeatures` by
:func:`~frugalrl.irl.features.as_quadratic_form_features`), the optimal policy of
``(r_θ*, γ*)`` on linear dynamics fitted to the demonstrations by least squares (Riccati) is set
beside the expert; a reward whose policy is more
than 5 % from the expert is FLAGGED in the printed line, ``results.json`` and ``summary.md``.
Bad input — unknown keys, values of the wrong type, missing files, feature
dimensions that do not fit the data, fewer transitions than Q-features without ``[irl]
lstd_ridge`` — raises a :class:`~frugalrl.errors.FrugalError` naming the
key or the problem (the CLI prints it on one line), and nothing is written.

Each section is a frozen dataclass below (:class:`DataSection`, :class:`ExpertSection`,
:class:`ProblemSection`, :class:`SolverSection`, :class:`OutputSection`) validated by the one
config layer (:mod:`frugalrl.config`): ranges, size bounds (``--allow-large``), one-line errors,
``--show-config``. Import paths are refused before anything is imported unless
``--allow-import``; an existing non-empty ``--out`` that is not a previous ``frugalrl irl`` output
is refused unless ``--force``; the output folder is locked for the whole run (a second run into
it fails at once, as for ``frugalrl run``); ``--seeds``/``--seed-list`` run once per seed.

:func:`write_scalar_lqg_demo` (re-exported from :mod:`frugalrl.irl.demos`) writes the
demonstrations of the shipped example (``examples/irl_scalar_lqg.toml``): the Fig 3.1 ``D_LSTD``
of the scalar LQG, without rewards. :func:`lqg_reward_features` (re-exported from
:mod:`frugalrl.irl.lqg_features`) builds ``φ = [r₀, Q_x̄^{π^E}]`` (§3.4.3) for an LQG model; the
import path ``frugalrl.irl.entry:lqg_reward_features`` stays a trusted alias of it.
"""

from __future__ import annotations

import argparse
import importlib
import io
import json
import math
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import AfterValidator, Field

from frugalrl._folders import check_out_folder, hold_out_folders
from frugalrl._io import atomic_write_bytes, atomic_write_json, atomic_write_text
from frugalrl._validation import FloatArray
from frugalrl.config import (
    Count,
    Discount,
    FiniteFloat,
    GridSize,
    Iterations,
    NonNegativeFloat,
    PositiveFloat,
    PositiveOrInf,
    Rows,
    RowsOrZero,
    Seed,
    SizeBound,
    UnitFraction,
    add_seed_arguments,
    check_file_types,
    check_memory,
    describe,
    memory_guard,
    read_toml,
    seeds_from_args,
    validate,
)
from frugalrl.data.io import load_npz
from frugalrl.data.types import Trajectories, Transitions, Triplets
from frugalrl.envs.ids import check_env_id, make_env
from frugalrl.errors import (
    ConfigError,
    DataFormatError,
    FrugalError,
    IllConditionedError,
    ShapeError,
)
from frugalrl.features.registry import check_import_allowed, make_features
from frugalrl.irl.compare import (
    BASELINE_NAMES,
    MIN_HELD_OUT_ROWS,
    ArmPolicy,
    Comparison,
    baseline_arms,
    compare_arms,
    split_demonstrations,
)
from frugalrl.irl.demos import write_scalar_lqg_demo
from frugalrl.irl.features import QuadraticFormFeatures, as_quadratic_form_features
from frugalrl.irl.forward_validation import (
    ForwardValidation,
    ForwardValidationConfig,
    forward_validate,
)
from frugalrl.irl.inner import InnerOptions
from frugalrl.irl.lqg_features import LQGRewardFeatures, lqg_reward_features
from frugalrl.irl.outer import (
    OuterOptions,
    PotentialGrid,
    cost_direction,
    potential_grid,
    simplex_lattice,
    solve_irl,
    solve_irl_grid_refine,
    solve_progress,
)
from frugalrl.irl.policies import LinearPolicy, LinearPolicyClass, fit_expert_policy
from frugalrl.irl.problem import IRLProblem
from frugalrl.irl.result import IRLResult
from frugalrl.irl.validation import LinearDynamics, fit_linear_dynamics

__all__ = [
    "DataSection",
    "ExpertSection",
    "IRLRunConfig",
    "IRLRunOutput",
    "LQGRewardFeatures",
    "OutputSection",
    "ProblemSection",
    "SolverSection",
    "add_arguments",
    "build_problem",
    "check_out_dir",
    "load_config",
    "lqg_reward_features",
    "main",
    "run_config",
    "write_outputs",
    "write_scalar_lqg_demo",
]

# -- the configuration: one frozen dataclass per TOML section, checked by frugalrl.config -------

_LatticeResolution = Annotated[int, Field(ge=1), AfterValidator(SizeBound(1000, hard=10**4))]


@dataclass(frozen=True)
class DataSection:
    """``[data]``: where the expert data and the IRL states come from."""

    path: str
    """Expert data: a frugalrl ``.npz`` (relative to the TOML file) or ``"minari:DATASET_ID"``."""
    irl_states: str = "data"
    """D_IRL: ``"data"`` (the demonstrations' states) or another ``.npz`` / ``minari:ID``."""
    max_irl_states: RowsOrZero = 0
    """> 0: a random subset of that many D_IRL states (drawn with ``seed``); 0 keeps all."""
    seed: Seed = 0
    """Seed of the D_IRL subset (``--seeds`` / ``--seed-list`` replace it)."""


@dataclass(frozen=True)
class ExpertSection:
    """``[expert]``: the expert policy π^E."""

    policy: str = "fit"
    """``"fit"``: least squares of the demonstrated actions on the learner's policy features; or
    ``"package.module:callable"`` (states -> actions; an import path, needs ``--allow-import``)."""
    kwargs: dict[str, Any] | None = None
    """With a callable ``policy``: it is a factory called with these keyword arguments."""
    eta: Annotated[tuple[FiniteFloat, ...], Field(min_length=1)] | None = None
    """Explicit expert parameters η^E in the learner's class (replaces ``policy``)."""


@dataclass(frozen=True)
class ProblemSection:
    """``[irl]``: the fields of :class:`~frugalrl.irl.IRLProblem` (3.52), (3.55)."""

    N: RowsOrZero = 0
    """IRL sample count of ε₂(N, γ) (0: |D_IRL|)."""
    M: PositiveOrInf = math.inf
    """Forward budget of ε₁(M, γ): ``"inf"`` (ε₁ = 0) or a number > 0."""
    c1: PositiveFloat = 0.01
    """Constant c of ε₁ (3.52)."""
    c2: PositiveFloat | None = None
    """Constant c of ε₂ (3.52); default: ``c1``."""
    theta_set: Literal["auto", "simplex", "ball"] = "auto"
    """Set of the reward weights θ: the simplex (θ ≥ 0, Σθ = 1, the thesis's) or the unit ball;
    ``auto``: the simplex for the thesis's ``lqg_reward`` features, the ball for any other
    (generic features such as ``quadratic`` need signed weights: a positive combination of
    squares is a convex reward with no optimal action)."""
    gamma_max: UnitFraction = 0.99
    """Largest discount γ searched, in (0, 1)."""
    aggregate: Literal["sum", "mean"] = "sum"
    """Sum (3.55 as printed) or mean over D_IRL of the objective and the constraint."""
    slack: Literal["once", "per_state"] = "once"
    """One slack 2(ε₁ + ε₂) (3.55 as printed) or one per D_IRL state (the derivation's)."""
    distance: Literal["w2", "w2_squared"] = "w2"
    """W₂ (3.38) or its square."""
    infeasible_as: Literal["exclude", "sup"] = "exclude"
    """What F is where the inner problem is infeasible: excluded, or its supremum."""
    lstd_ridge: NonNegativeFloat = 0.0
    """Ridge term of LSTDQ."""


@dataclass(frozen=True)
class SolverSection:
    """``[solver]``: how ``min_{θ, γ} F(θ, γ)`` is searched."""

    method: Literal["auto", "grid_refine", "gradient"] = "auto"
    """``grid_refine``: a grid of F, then the outer loop (3.57) from its lowest points;
    ``gradient``: the outer loop (3.57) only, from ``start_theta``/``start_gamma`` or, without
    them, the simplex's centre or, on the ball, a concave quadratic cost
    (:func:`frugalrl.irl.outer.cost_direction`); ``auto``: ``grid_refine`` on the simplex,
    ``gradient`` on the ball (which has no default grid)."""
    n_gammas: GridSize = 100
    """Grid discounts in [0, gamma_max]."""
    n_thetas: GridSize = 101
    """Grid values of θ₀ (two reward features on the simplex)."""
    lattice_resolution: _LatticeResolution = 10
    """Simplex lattice step 1/resolution (more than two reward features)."""
    n_starts: Count = 1
    """Lowest grid points refined by the outer loop."""
    inner: Literal["auto", "exact", "ascent", "general"] = "auto"
    """Inner solver: ``auto``, ``exact`` (closed form, quadratic ψ), ``ascent`` (W₂ sign-fixing
    ascent, no certificate) or ``general`` (SLSQP)."""
    n_restarts: Count = 8
    """SLSQP starts of the general inner solver."""
    max_iter: Iterations = 300
    """Outer iterations (3.57)."""
    step_theta: PositiveFloat = 1.0
    """Scale of the θ step of (3.57)."""
    step_gamma: PositiveFloat = 1.0
    """Scale of the γ step of (3.57)."""
    initial_step: PositiveFloat = 0.05
    """First step length of the outer loop."""
    gtol: PositiveFloat = 1e-8
    """Stop when the projected gradient is below this norm."""
    nonsmooth: bool = True
    """Treat F as nonsmooth (backtracking on the value, not the gradient)."""
    seed: Seed = 0
    """Seed of the inner restarts (``--seeds`` / ``--seed-list`` replace it)."""
    start_theta: tuple[FiniteFloat, ...] | None = None
    """``method = "gradient"``: start θ (default: the center of Θ); goes with ``start_gamma``."""
    start_gamma: Discount | None = None
    """``method = "gradient"``: start γ; goes with ``start_theta``."""


@dataclass(frozen=True)
class CompareSection:
    """``[compare]``: the IRL reward beside behavioural cloning and the IRL baselines on
    held-out demonstrations."""

    enabled: bool = True
    """Hold out part of the demonstrations, fit BC and the baselines and solve the IRL problem
    again on the rest, and recommend one by their held-out action error
    (:mod:`frugalrl.irl.compare`)."""
    held_out: UnitFraction = 0.25
    """Fraction of the demonstrations held out: whole episodes where the data mark three or
    more, else the trailing block of the one trajectory."""
    baselines: str | tuple[str, ...] = "auto"
    """The baselines run beside the IRL reward: ``"auto"`` (all of ``maxent``, ``projection``,
    ``max_margin``, ``girl``; an arm whose assumptions do not hold is reported skipped, with
    the reason), ``"none"``, or a list of their names."""
    baseline_gamma: Discount = 0.9
    """The discount the baselines assume, in [0, 1): they do not learn γ, while sample-aware
    IRL learns γ* from the demonstrations."""


def _check_baselines(value: str | tuple[str, ...]) -> tuple[str, ...]:
    """The baseline names of ``[compare] baselines`` (``"auto"``: all; ``"none"``: none).

    Raises:
        ConfigError: an unknown name (one line, with the allowed ones).
    """
    allowed = ", ".join(BASELINE_NAMES)
    if isinstance(value, str):
        if value == "auto":
            return BASELINE_NAMES
        if value == "none":
            return ()
        raise ConfigError(
            f'[compare] baselines must be "auto", "none" or a list of {allowed}; got {value!r}'
        )
    for name in value:
        if name not in BASELINE_NAMES:
            raise ConfigError(
                f"[compare] baselines: unknown baseline {name!r}; choose from {allowed} "
                '(or "auto", "none")'
            )
    return tuple(value)


ForwardMode = Literal["auto", "always", "never"]


@dataclass(frozen=True)
class ValidationSection:
    """``[validation]``: the forward-learner check of the learned reward, which needs no Riccati
    solution (:mod:`frugalrl.irl.forward_validation`)."""

    forward: ForwardMode = "auto"
    """``"auto"``: when the closed-form validation is unavailable (reward features that are not
    quadratic forms, or no dynamics), train the forward learner (REINFORCE, a linear Gaussian
    policy) on ``(r_θ*, γ*)`` in linear dynamics fitted to the demonstrations and compare its
    policy with the demonstrations' affine fit (FLAGGED beyond the 5 % tolerance); the held-out
    comparison's IRL arm then uses that policy. ``"always"``: also when the closed form exists
    (the forward check replaces it as the result's validation). ``"never"``: no forward check."""
    samples: Rows = 1_500_000
    """Model samples (steps) the forward learner may spend (a few seconds on one core)."""
    env: str | None = None
    """A Gymnasium env id to run the forward learner in (the learned reward replaces its own)
    instead of the fitted dynamics; slower, and an id that is not registered needs
    ``--allow-import``."""


@dataclass(frozen=True)
class OutputSection:
    """``[output]``."""

    dir: str | None = None
    """Output folder (``--out`` overrides; default ``irl-out``)."""


_SECTIONS: dict[str, type] = {
    "data": DataSection,
    "expert": ExpertSection,
    "irl": ProblemSection,
    "solver": SolverSection,
    "compare": CompareSection,
    "validation": ValidationSection,
    "output": OutputSection,
}
_FEATURE_SECTIONS = ("reward_features", "q_features", "policy_features")
_REQUIRED = object()
_FEATURE_DEFAULTS: dict[str, Any] = {
    "reward_features": _REQUIRED,
    # The recover-expert formulation by default (docs/irl.md): ψ with linear and constant terms
    # and an affine learner π_η(s) = η [s; 1].
    "q_features": {"name": "quadratic", "linear": True, "constant": True},
    "policy_features": {"name": "linear", "constant": True},
}


def _parse_feature_spec(name: str, value: Any) -> dict[str, Any]:
    if isinstance(value, str):
        return {"name": value}
    if not isinstance(value, dict):
        raise ConfigError(
            f"[{name}] must be a feature name or a table with a 'name' key, got {value!r}"
        )
    if "name" not in value or not isinstance(value["name"], str):
        raise ConfigError(f"[{name}] needs a string key 'name' (a feature name or 'module:attr')")
    return dict(value)


def _check_feature_imports(spec: Any, where: str, allow_import: bool) -> None:
    """Refuse import paths anywhere in a feature spec (nested ``concat`` parts, ``action_block``
    states) before anything is imported."""
    if isinstance(spec, str) and ":" in spec:
        check_import_allowed(spec, where, allow_import=allow_import)
    elif isinstance(spec, dict):
        name = spec.get("name")
        if isinstance(name, str) and ":" in name:
            check_import_allowed(name, where, allow_import=allow_import)
        for value in spec.values():
            if isinstance(value, dict | list):
                _check_feature_imports(value, where, allow_import)
    elif isinstance(spec, list):
        for item in spec:
            _check_feature_imports(item, where, allow_import)


@dataclass(frozen=True)
class IRLRunConfig:
    """A parsed and validated ``frugalrl irl`` configuration (see the module docstring)."""

    path: Path
    """The TOML file."""
    data: dict[str, Any]
    """``[data]`` values (the fields of :class:`DataSection`)."""
    expert: dict[str, Any]
    """``[expert]`` values (:class:`ExpertSection`)."""
    features: dict[str, dict[str, Any]]
    """Feature specs of ``reward_features``, ``q_features`` and ``policy_features``."""
    irl: dict[str, Any]
    """``[irl]`` values (:class:`ProblemSection`)."""
    solver: dict[str, Any]
    """``[solver]`` values (:class:`SolverSection`)."""
    output: dict[str, Any] = field(default_factory=dict)
    """``[output]`` values (:class:`OutputSection`)."""
    compare: dict[str, Any] = field(
        default_factory=lambda: {f.name: f.default for f in fields(CompareSection)}
    )
    """``[compare]`` values (:class:`CompareSection`)."""
    validation: dict[str, Any] = field(
        default_factory=lambda: {f.name: f.default for f in fields(ValidationSection)}
    )
    """``[validation]`` values (:class:`ValidationSection`)."""
    allow_import: bool = False
    """Whether import paths (``"module:attr"``) named in the config may be imported (this runs
    their code); frugalrl's registry names need no permission."""

    @property
    def base_dir(self) -> Path:
        """Directory relative paths are resolved against (the TOML file's)."""
        return self.path.parent

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (infinite M as the string ``"inf"``)."""

        def clean(v: Any) -> Any:
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            if isinstance(v, list | tuple):
                return [clean(x) for x in v]
            if isinstance(v, float) and not math.isfinite(v):
                return "inf" if v > 0 else "-inf"
            if isinstance(v, str | int | float | bool) or v is None:
                return v
            return str(v)

        out: dict[str, Any] = clean(
            {
                "config": str(self.path),
                "data": self.data,
                "expert": self.expert,
                **self.features,
                "irl": self.irl,
                "solver": self.solver,
                "compare": self.compare,
                "validation": self.validation,
                "output": self.output,
            }
        )
        return out

    def describe(self) -> str:
        """The text of ``--show-config``: every section's fields with type, range, value,
        default and docstring, then the feature specs."""
        lines = [f"frugalrl irl --config {self.path}"]
        for name, cls in _SECTIONS.items():
            values = getattr(self, name)
            lines.append(f"[{name}] {field_docs_of(cls)}")
            lines += ["  " + line for line in describe(validate(cls, values, allow_large=True))]
        for name in _FEATURE_SECTIONS:
            spec = ", ".join(f"{k} = {v!r}" for k, v in self.features[name].items())
            lines.append(f"[{name}] {spec}")
        return "\n".join(lines)


def field_docs_of(cls: type) -> str:
    """First line of a section class's docstring, without the section name."""
    doc = (cls.__doc__ or "").strip().splitlines()[0]
    return doc.split(":", 1)[1].strip() if ":" in doc else doc


def _grid_bytes(n_gammas: int, n_thetas: int, n_params: int) -> float:
    """Bytes of the arrays of a potential grid: per point F, η* (``n_params`` floats), the
    status and the multiplier (:class:`~frugalrl.irl.PotentialGrid`)."""
    return float(n_gammas) * float(n_thetas) * (25.0 + 8.0 * n_params)


def _check_grid_memory(
    solver: dict[str, Any], n_thetas: int | None = None, n_params: int = 1
) -> None:
    """Refuse a ``grid_refine`` grid whose arrays do not fit in this machine's memory (a hard
    bound, :func:`~frugalrl.config.check_memory`). Before the data are read the number of θ is
    the smaller of ``n_thetas`` (two reward features) and the lattice of three features, and
    ``n_params`` is 1: a lower estimate; :func:`run_config` checks again with the problem's."""
    if solver["method"] != "grid_refine":
        return
    if n_thetas is None:
        n_thetas = min(solver["n_thetas"], math.comb(solver["lattice_resolution"] + 2, 2))
    size = _grid_bytes(solver["n_gammas"], n_thetas, n_params)
    check_memory({"the potential grid, [solver] n_gammas × n_thetas": size})


def load_config(
    path: str | Path, *, allow_import: bool = False, allow_large: bool = False
) -> IRLRunConfig:
    """Read and validate a ``frugalrl irl`` TOML file (no data is loaded, nothing imported).

    ``allow_import`` permits import paths (``"module:attr"``) for features and the expert,
    which runs the named modules' code; ``allow_large`` lifts the size bounds (grid sizes,
    iterations, restarts).

    Raises:
        ConfigError: the file is missing, too large or not TOML, a section or key is unknown, a
            value has the wrong type or range, a required key is absent, or an import path is
            named without ``allow_import``.
    """
    p = Path(path)
    doc = read_toml(p)
    allowed = (*_SECTIONS, *_FEATURE_SECTIONS)
    unknown = sorted(set(doc) - set(allowed))
    if unknown:
        raise ConfigError(
            f"unknown section or key {unknown[0]!r} in {p}; allowed: {', '.join(allowed)}"
        )
    if "data" not in doc:
        raise ConfigError(f"{p} needs a [data] section with path = ... (the expert data)")
    sections: dict[str, dict[str, Any]] = {}
    for name, cls in _SECTIONS.items():
        table = doc.get(name, {})
        if not isinstance(table, dict):
            raise ConfigError(f"[{name}] must be a table, got {table!r}")
        if name == "data" and "path" not in table:
            raise ConfigError("[data] needs the key 'path' (the expert data)")
        check_file_types(cls, table, where=f"[{name}] ")  # typed values: "40" is refused
        section: Any = validate(cls, table, where=f"[{name}] ", allow_large=allow_large)
        sections[name] = {f.name: getattr(section, f.name) for f in fields(cls)}
    features = {}
    for name in _FEATURE_SECTIONS:
        if name in doc:
            features[name] = _parse_feature_spec(name, doc[name])
        elif _FEATURE_DEFAULTS[name] is _REQUIRED:
            raise ConfigError(
                f"{p} needs a [{name}] section (name = a feature name or module:attr)"
            )
        else:
            features[name] = dict(_FEATURE_DEFAULTS[name])
        _check_feature_imports(features[name], f"[{name}] name", allow_import)
    irl, solver, expert = sections["irl"], sections["solver"], sections["expert"]
    if irl["theta_set"] == "auto":
        name = str(features["reward_features"].get("name", ""))
        thesis = name == "lqg_reward" or name.endswith(":lqg_reward_features")
        irl["theta_set"] = "simplex" if thesis else "ball"
    if solver["method"] == "auto":
        solver["method"] = "grid_refine" if irl["theta_set"] == "simplex" else "gradient"
    _check_grid_memory(solver)
    if (solver["start_theta"] is None) != (solver["start_gamma"] is None):
        raise ConfigError("[solver] start_theta and start_gamma go together: give both or none")
    if solver["method"] == "grid_refine" and irl["theta_set"] == "ball":
        raise ConfigError(
            '[solver] method = "grid_refine" has no default grid on a ball; use '
            'method = "gradient" with theta_set = "ball"'
        )
    _check_baselines(sections["compare"]["baselines"])
    if sections["validation"]["env"] is not None:
        check_env_id(sections["validation"]["env"], allow_import=allow_import)
    if expert["policy"] == "fit" and expert["kwargs"] is not None:
        raise ConfigError('[expert] kwargs only go with policy = "package.module:callable"')
    if expert["policy"] != "fit" and expert["eta"] is None:
        _expert_path(expert["policy"])
        check_import_allowed(expert["policy"], "[expert] policy", allow_import=allow_import)
    return IRLRunConfig(
        path=p,
        data=sections["data"],
        expert=expert,
        features=features,
        irl=irl,
        solver=solver,
        output=sections["output"],
        compare=sections["compare"],
        validation=sections["validation"],
        allow_import=allow_import,
    )


def _expert_path(path: str) -> tuple[str, str]:
    module_name, _, attr = path.partition(":")
    if not module_name or not attr:
        raise ConfigError(
            f"[expert] policy must be 'fit' or look like 'package.module:callable', got {path!r}"
        )
    return module_name, attr


# -- building the problem -----------------------------------------------------------------------


def _resolve(cfg: IRLRunConfig, path: str) -> Path:
    p = Path(path).expanduser()
    return p if p.is_absolute() else cfg.base_dir / p


def _load_rows(cfg: IRLRunConfig, spec: str, what: str) -> tuple[Triplets, Any, str]:
    """Triplets, terminated flags (or None) and a description of a data source."""
    rows, terminated, _, source = _load_rows_and_ends(cfg, spec, what)
    return rows, terminated, source


def _load_rows_and_ends(cfg: IRLRunConfig, spec: str, what: str) -> tuple[Triplets, Any, Any, str]:
    """:func:`_load_rows` plus the episode ends (terminated or truncated; None without
    episode marks), which the held-out comparison splits by: a time limit ends an episode
    without making its last state terminal."""
    if spec.startswith("minari:"):
        from frugalrl.data.minari_io import from_minari

        dataset_id = spec.removeprefix("minari:")
        if not dataset_id:
            raise ConfigError(
                f"{what}: 'minari:' needs a dataset id, e.g. 'minari:D4RL/door/human-v2'"
            )
        data: Any = from_minari(dataset_id)
        source = spec
    else:
        p = _resolve(cfg, spec)
        if not p.is_file():
            raise DataFormatError(f"{what}: no such file {p}")
        data = load_npz(p).data
        source = str(p)
    if isinstance(data, Trajectories):
        if len(data) == 0:
            raise DataFormatError(f"{what}: {source} holds no episodes")
        data = data.flatten()
    if isinstance(data, Transitions):
        terminated = np.asarray(data.terminated)
        ends = terminated | np.asarray(data.truncated)
        return Triplets(data.obs, data.acts, data.next_obs), terminated, ends, source
    return data, None, None, source


def _features(cfg: IRLRunConfig, section: str) -> Any:
    spec = dict(cfg.features[section])
    name = spec.pop("name")
    try:
        return make_features(name, allow_import=cfg.allow_import, **spec)
    except FrugalError as exc:
        raise type(exc)(f"[{section}] {exc}") from None


def _probe(section: str, fn: Callable[..., Any], *parts: FloatArray) -> FloatArray:
    try:
        out = np.asarray(fn(*parts), dtype=np.float64)
    except FrugalError as exc:
        dims = " and ".join(f"{p.shape[1]}-D" for p in parts)
        raise type(exc)(f"[{section}] does not fit the data ({dims} inputs): {exc}") from None
    except Exception as exc:  # a user's feature function failed: say which section
        raise ConfigError(f"[{section}] failed on the data: {type(exc).__name__}: {exc}") from None
    out = out.reshape(-1, 1) if out.ndim == 1 else out
    if out.ndim != 2 or out.shape[0] != parts[0].shape[0]:
        raise ShapeError(
            f"[{section}] returned shape {out.shape} for {parts[0].shape[0]} rows; expected "
            f"({parts[0].shape[0]}, d)"
        )
    return out


@dataclass(frozen=True, eq=False)
class _StateFeatures:
    fn: Any

    def __call__(self, states: FloatArray) -> FloatArray:
        return np.asarray(self.fn(states), dtype=np.float64)


def _import_attr(path: str, what: str, *, allow_import: bool) -> Any:
    module_name, attr = _expert_path(path)
    check_import_allowed(path, what, allow_import=allow_import)
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ConfigError(f"{what}: cannot import {module_name!r}: {exc}") from None
    obj: Any = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ConfigError(f"{what}: module {module_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    return obj


def build_problem(
    cfg: IRLRunConfig,
    *,
    rows: tuple[Triplets, Any] | None = None,
    source: str = "the training part of the demonstrations",
) -> tuple[IRLProblem, dict[str, Any]]:
    """Load the data and build the :class:`IRLProblem` of a configuration.

    ``rows`` (triplets and their terminated flags, described by ``source``) replace the
    demonstrations of ``[data] path``: already loaded ones, or the training part that the
    held-out comparison solves the problem on. Returns the problem and a JSON-able description
    of the data and the expert.
    """
    if rows is None:
        lstd, terminated, source = _load_rows(cfg, cfg.data["path"], "[data] path")
    else:
        lstd, terminated = rows
    if len(lstd) == 0:
        raise DataFormatError(f"[data] path: {source} holds no transitions")
    irl_states, irl_source = _irl_states(cfg, lstd)
    probe_s, probe_a = lstd.obs[: min(4, len(lstd))], lstd.acts[: min(4, len(lstd))]
    phi, psi, policy, d_theta, d_x = _features_and_policy(cfg, lstd, probe_s, probe_a)
    expert, expert_eta, kind = _build_expert(cfg, lstd, policy, d_x, probe_s)
    irl = cfg.irl
    dynamics, dynamics_note = _fitted_dynamics(phi, lstd)
    problem = IRLProblem(
        expert=expert,
        lstd=lstd,
        irl_states=irl_states,
        reward_features=phi,
        q_features=psi,
        policy=policy,
        N=irl["N"] or None,
        M=irl["M"],
        c1=irl["c1"],
        c2=irl["c2"],
        theta_set=irl["theta_set"],
        gamma_max=irl["gamma_max"],
        aggregate=irl["aggregate"],
        slack=irl["slack"],
        distance=irl["distance"],
        infeasible_as=irl["infeasible_as"],
        lstd_terminated=terminated,
        lstd_ridge=irl["lstd_ridge"],
        expert_eta=expert_eta,
        info={"config": str(cfg.path), "data": source},
        dynamics=dynamics,
        validation_note=dynamics_note,
    )
    sources = {"data": source, "irl_states": irl_source, "expert": kind}
    dims = {"n_irl": int(irl_states.shape[0]), "reward_dim": d_theta, "policy_features_dim": d_x}
    return problem, _problem_info(cfg, problem, expert, lstd, sources, dims)


def _irl_states(cfg: IRLRunConfig, lstd: Triplets) -> tuple[FloatArray, str]:
    """The D_IRL states of a configuration and where they come from: the demonstrations'
    states, or those of ``[data] irl_states``, at most ``[data] max_irl_states`` of them (picked
    with ``[data] seed``, in their order)."""
    d_s = lstd.obs_dim
    if cfg.data["irl_states"] == "data":
        irl_states = lstd.obs
        irl_source = "the demonstrations' states"
    else:
        other, _, irl_source = _load_rows(cfg, cfg.data["irl_states"], "[data] irl_states")
        irl_states = other.obs
        if irl_states.shape[1] != d_s:
            raise ShapeError(
                f"[data] irl_states: {irl_source} has {irl_states.shape[1]}-D states but the "
                f"demonstrations have {d_s}-D states"
            )
    cap = cfg.data["max_irl_states"]
    if cap and irl_states.shape[0] > cap:
        pick = np.random.default_rng(cfg.data["seed"]).choice(
            irl_states.shape[0], size=cap, replace=False
        )
        irl_states = irl_states[np.sort(pick)]
    return irl_states, irl_source


def _features_and_policy(
    cfg: IRLRunConfig, lstd: Triplets, probe_s: FloatArray, probe_a: FloatArray
) -> tuple[Any, Any, LinearPolicyClass, int, int]:
    """The reward features φ, the Q features ψ, the learner class on the policy features, and
    the numbers of reward and policy features, probed on ``(probe_s, probe_a)``; refuses too few
    demonstrations (:func:`_check_enough_data`)."""
    d_s, d_a = lstd.obs_dim, lstd.act_dim
    phi = _features(cfg, "reward_features")
    psi = _features(cfg, "q_features")
    x_fn = _features(cfg, "policy_features")
    phi_probe = _probe("reward_features", phi, probe_s, probe_a)
    d_theta = phi_probe.shape[1]
    d_omega = _probe("q_features", psi, probe_s, probe_a).shape[1]
    d_x = _probe("policy_features", x_fn, probe_s).shape[1]
    _check_enough_data(cfg, len(lstd), d_omega, d_x)
    # Generic features that are quadratic forms in [s; a] ("quadratic", "linear", ...) are
    # rewritten as QuadraticFormFeatures (same columns): closed-form validation, saved reward.
    forms = as_quadratic_form_features(phi, d_s, d_a)
    if forms is not None and np.allclose(
        forms(probe_s, probe_a), phi_probe, rtol=1e-10, atol=1e-12
    ):
        phi = forms
    policy = LinearPolicyClass(
        d_a, d_x, _StateFeatures(x_fn), name=str(cfg.features["policy_features"]["name"])
    )
    return phi, psi, policy, d_theta, d_x


def _build_expert(
    cfg: IRLRunConfig, lstd: Triplets, policy: LinearPolicyClass, d_x: int, probe_s: FloatArray
) -> tuple[Any, Any, str]:
    """The expert of ``[expert]`` (given parameters in the learner class ``policy`` with ``d_x``
    policy features, a least-squares fit of the demonstrations, or an imported callable probed on
    ``probe_s``), its parameters in the learner class when known, and a description."""
    d_a = lstd.act_dim
    ex = cfg.expert
    expert_eta = None
    if ex["eta"] is not None:
        if len(ex["eta"]) != policy.n_params:
            raise ShapeError(
                f"[expert] eta has {len(ex['eta'])} entries but the learner class has "
                f"{policy.n_params} parameters ({d_a} action(s) × {d_x} policy features)"
            )
        expert: Any = LinearPolicy(policy, np.asarray(ex["eta"]))
        expert_eta = np.asarray(ex["eta"])
        kind = "given parameters"
    elif ex["policy"] == "fit":
        expert = fit_expert_policy(lstd.obs, lstd.acts, policy)
        expert_eta = expert.eta
        kind = "least-squares fit of the demonstrations on the policy features"
    else:
        obj = _import_attr(ex["policy"], "[expert] policy", allow_import=cfg.allow_import)
        if ex["kwargs"] is not None:
            try:
                obj = obj(**ex["kwargs"])
            except FrugalError as exc:
                raise type(exc)(f"[expert] {exc}") from None
            except TypeError as exc:
                raise ConfigError(f"[expert] kwargs do not fit {ex['policy']}: {exc}") from None
        if not callable(obj):
            raise ConfigError(f"[expert] policy {ex['policy']!r} is not callable")
        a = _probe("expert", obj, probe_s)
        if a.shape[1] != d_a:
            raise ShapeError(
                f"[expert] policy returns {a.shape[1]}-D actions but the demonstrations have "
                f"{d_a}-D actions"
            )
        expert = obj
        kind = f"callable {ex['policy']}"
    return expert, expert_eta, kind


def _problem_info(
    cfg: IRLRunConfig,
    problem: IRLProblem,
    expert: Any,
    lstd: Triplets,
    sources: dict[str, str],
    dims: dict[str, int],
) -> dict[str, Any]:
    """The JSON-able description of the data and the expert that :func:`build_problem` returns
    for ``problem`` built on ``lstd``: ``sources`` describes the ``data``, the ``irl_states`` and
    the ``expert``, ``dims`` holds ``n_irl``, ``reward_dim`` and ``policy_features_dim``."""
    expert_rms = float(
        np.sqrt(np.mean((np.asarray(expert(lstd.obs), dtype=np.float64) - lstd.acts) ** 2))
    )
    return {
        "data": sources["data"],
        "n_lstd": len(lstd),
        "irl_states": sources["irl_states"],
        "n_irl": dims["n_irl"],
        "state_dim": lstd.obs_dim,
        "action_dim": lstd.act_dim,
        "reward_dim": dims["reward_dim"],
        "q_dim": problem.q_dim,
        "policy_features_dim": dims["policy_features_dim"],
        "expert": sources["expert"],
        "expert_eta": problem.fitted_expert_eta.tolist(),
        "expert_in_learner_class": problem.expert_representable,
        "expert_fit_rms": expert_rms,
        "expert_class_rms": problem.expert_residual,
        "lstd_ridge": float(cfg.irl["lstd_ridge"]),
        "lstd_underdetermined": len(lstd) < problem.q_dim,
        "exact_inner_solver": problem.quadratic is not None,
    }


def _check_enough_data(cfg: IRLRunConfig, n: int, d_omega: int, d_x: int) -> None:
    """Refuse too few demonstration transitions up front, with the count that is needed:
    LSTDQ's ``Â(γ) = Ψᵀ(Ψ − γΨ')/n`` has rank ≤ n, so without a ridge it is singular below
    ``d_ω`` transitions; fitting the expert needs at least ``d_x`` states."""
    rows = f"{n} demonstration transition{'s' if n != 1 else ''}"
    ridge = cfg.irl["lstd_ridge"]
    if ridge == 0 and n < d_omega:
        raise IllConditionedError(
            f"{rows}, but LSTDQ with {d_omega} Q-features ([q_features]) needs at least "
            f"{d_omega} (its matrix Ψᵀ(Ψ − γΨ')/n has rank ≤ {n}); give more demonstrations, "
            "fewer Q-features, or set [irl] lstd_ridge > 0 (recorded in the results; the "
            "regularized Q̂ is then not determined by the data)"
        )
    if cfg.expert["policy"] == "fit" and cfg.expert["eta"] is None and n < d_x:
        raise IllConditionedError(
            f"{rows}, but fitting the expert on {d_x} policy features ([policy_features]) needs "
            f"at least {d_x}; give more demonstrations or the expert explicitly ([expert] eta)"
        )


def _fitted_dynamics(phi: Any, lstd: Triplets) -> tuple[LinearDynamics | None, str | None]:
    """Least-squares linear dynamics of the demonstrations for the closed-form validation, when
    φ is made of quadratic forms; otherwise (or when the fit is not unique) None and why."""
    if not isinstance(phi, QuadraticFormFeatures):
        return None, None
    try:
        return fit_linear_dynamics(lstd), None
    except FrugalError as exc:
        return None, f"they cannot be fitted to the demonstrations: {exc}"


# -- solving and writing ------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class IRLRunOutput:
    """What :func:`run_config` computed."""

    problem: IRLProblem
    """The problem."""
    result: IRLResult
    """The solution."""
    grid: PotentialGrid | None
    """The grid of ``F`` (method ``grid_refine``)."""
    info: dict[str, Any]
    """Data and expert description."""
    comparison: Comparison | None = None
    """The held-out comparison with BC (``[compare]``), or None."""
    comparison_note: str | None = None
    """Why there is no comparison."""
    forward_validation: ForwardValidation | None = None
    """The forward-learner check of the result (``[validation] forward``), or None."""
    forward_note: str | None = None
    """Why there is no forward-learner check."""


def run_config(cfg: IRLRunConfig, *, progress: bool = False) -> IRLRunOutput:
    """Build the problem of ``cfg``, solve it and, with ``[compare] enabled``, compare the
    IRL reward with BC on held-out demonstrations (nothing is written). ``progress`` shows a
    progress bar of each solve on stderr."""
    lstd, terminated, ends, source = _load_rows_and_ends(cfg, cfg.data["path"], "[data] path")
    problem, info = build_problem(cfg, rows=(lstd, terminated), source=source)
    with solve_progress("frugalrl irl: solving", enabled=progress):
        result, grid = _solve(cfg, problem)
    result, forward, forward_note = _forward_check(cfg, problem, result)
    comparison: Comparison | None = None
    note: str | None = "disabled ([compare] enabled = false)"
    if cfg.compare["enabled"]:
        with solve_progress("frugalrl irl: solving on the training part", enabled=progress):
            comparison, note = _compare(cfg, problem, ends)
    return IRLRunOutput(problem, result, grid, info, comparison, note, forward, forward_note)


def _forward_check(
    cfg: IRLRunConfig, problem: IRLProblem, result: IRLResult
) -> tuple[IRLResult, ForwardValidation | None, str | None]:
    """``(result, check, note)``: ``result`` with the forward-learner validation of
    ``[validation] forward`` (trained on the problem's demonstrations ``D_LSTD``) as its
    validation; ``result`` unchanged, no check and the reason when the mode does not ask for it
    or the check cannot run (e.g. too few transitions to fit dynamics)."""
    mode = cfg.validation["forward"]
    v = result.validation
    closed_form = v is not None and v.method in ("lqg_riccati", "lqg_riccati_fitted")
    if mode == "never":
        return result, None, "disabled ([validation] forward = never)"
    if mode == "auto" and closed_form:
        return result, None, "not needed: the closed-form validation applies"
    policy = problem.policy if isinstance(problem.policy, LinearPolicyClass) else None
    env = cfg.validation["env"]
    try:
        fv = forward_validate(
            problem.reward_features,
            result.theta,
            result.gamma,
            problem.lstd,
            config=ForwardValidationConfig(samples=cfg.validation["samples"]),
            env=None if env is None else make_env(env, allow_import=cfg.allow_import),
            policy_features=policy,
            seed=cfg.data["seed"],
        )
    except FrugalError as exc:
        return result, None, f"the forward-learner check could not run: {exc}"
    return replace(result, validation=fv.to_validation()), fv, None


def _compare(
    cfg: IRLRunConfig, problem: IRLProblem, ends: Any
) -> tuple[Comparison | None, str | None]:
    """The held-out comparison of :mod:`frugalrl.irl.compare` (split at the episode ``ends``):
    BC, the IRL reward (:func:`_irl_arm`) and the baselines of ``[compare] baselines``, all
    fitted on the training part; or None and why it was skipped."""
    lstd, term = problem.lstd, problem.lstd_terminated
    rng = np.random.default_rng(cfg.data["seed"])
    train, test, episodes = split_demonstrations(len(lstd), ends, cfg.compare["held_out"], rng=rng)
    if len(test) < MIN_HELD_OUT_ROWS:
        return None, (
            f"skipped: {len(test)} held-out demonstration rows < {MIN_HELD_OUT_ROWS}; give more "
            "demonstrations or raise [compare] held_out"
        )
    part = lstd[train]
    part_term = None if term is None else np.asarray(term, dtype=bool)[train]
    part_ends = None if ends is None else np.asarray(ends, dtype=bool)[train]
    try:
        p_train, _ = build_problem(cfg, rows=(part, part_term))
    except FrugalError as exc:
        return None, f"skipped: the IRL problem on the training part failed: {exc}"
    bc = fit_expert_policy(part.obs, part.acts, p_train.policy)  # type: ignore[arg-type]
    irl = _irl_arm(cfg, p_train)
    baselines = _baseline_arms(cfg, p_train, part_ends)
    comparison = compare_arms(
        bc,
        irl.policy,
        lstd.obs[test],
        lstd.acts[test],
        train_rows=len(train),
        test_episodes=episodes,
        irl_note=irl.note,
        seed=cfg.data["seed"],
        irl_description=irl.description,
        baselines=baselines,
    )
    return comparison, None


def _irl_arm(cfg: IRLRunConfig, p_train: IRLProblem) -> ArmPolicy:
    """The IRL arm: ``(θ*, γ*)`` solved on the training part, and its policy (the one place
    the IRL arm's policy is obtained): the optimal affine policy of ``(r_θ*, γ*)`` on linear
    dynamics fitted to the training part (the closed-form validation's), or None and why."""
    name = "IRL reward"
    try:
        r_train, _ = _solve(cfg, p_train)
    except FrugalError as exc:
        return ArmPolicy(
            name,
            "(θ*, γ*) on the training part",
            None,
            f"the IRL problem on the training part failed: {exc}",
            role="IRL",
        )
    r_train, fv, _ = _forward_check(cfg, p_train, r_train)
    v = r_train.validation
    if fv is not None:
        note = "the training-part result: " + fv.message if fv.flagged else None
        if fv.policy is None:
            return ArmPolicy(name, "(θ*, γ*) on the training part", None, fv.message, role="IRL")
        return ArmPolicy(
            name,
            "the forward learner's policy (REINFORCE on (θ*, γ*), solved on the training part) "
            f"in {fv.environment}",
            fv.policy,
            note,
            role="IRL",
        )
    if v is None or v.policy_gain is None:
        why = "not validated" if v is None else v.message
        return ArmPolicy(
            name,
            "(θ*, γ*) on the training part",
            None,
            "no policy for the learned reward: " + why,
            role="IRL",
        )
    gain = np.asarray(v.policy_gain, dtype=np.float64)
    offset = np.zeros(gain.shape[0]) if v.policy_offset is None else np.asarray(v.policy_offset)

    def irl_policy(states: FloatArray) -> FloatArray:
        out: FloatArray = states @ gain.T + offset
        return out

    note = "the training-part result: " + v.message if v.flagged else None
    return ArmPolicy(
        name,
        "optimal affine policy of (θ*, γ*), solved on the training part, on linear dynamics "
        "fitted to it",
        irl_policy,
        note,
        role="IRL",
    )


def _baseline_arms(cfg: IRLRunConfig, p_train: IRLProblem, part_ends: Any) -> list[ArmPolicy]:
    """The baselines of ``[compare] baselines`` fitted on the training part of ``p_train``
    (:func:`frugalrl.irl.compare.baseline_arms`), at ``[compare] baseline_gamma``."""
    names = _check_baselines(cfg.compare.get("baselines", CompareSection.baselines))
    if not names:
        return []
    part = p_train.lstd
    signed = p_train.theta_set == "ball"
    start = cost_direction(p_train) if signed else None
    pc = p_train.policy
    return baseline_arms(
        names,
        states=np.asarray(part.obs, dtype=np.float64),
        actions=np.asarray(part.acts, dtype=np.float64),
        next_states=np.asarray(part.next_obs, dtype=np.float64),
        ends=part_ends,
        reward_features=p_train.reward_features,
        policy_features=pc.features if isinstance(pc, LinearPolicyClass) else None,
        signed=signed,
        gamma=float(cfg.compare.get("baseline_gamma", CompareSection.baseline_gamma)),
        start=start,
    )


def _solve(cfg: IRLRunConfig, problem: IRLProblem) -> tuple[IRLResult, PotentialGrid | None]:
    """Solve ``problem`` with the configuration's ``[solver]``."""
    s = cfg.solver
    opts = OuterOptions(
        step_theta=s["step_theta"],
        step_gamma=s["step_gamma"],
        initial_step=s["initial_step"],
        max_iter=s["max_iter"],
        gtol=s["gtol"],
        nonsmooth=s["nonsmooth"],
        seed=s["seed"],
        solver=s["inner"],
        inner=InnerOptions(n_restarts=s["n_restarts"], seed=s["seed"]),
    )
    grid = None
    if s["method"] == "grid_refine":
        d = problem.reward_dim
        n_thetas = s["n_thetas"] if d == 2 else math.comb(s["lattice_resolution"] + d - 1, d - 1)
        _check_grid_memory(s, n_thetas, problem.n_params)
        with memory_guard("the potential grid of [solver] n_gammas × n_thetas"):
            gammas = np.linspace(0.0, problem.gamma_max, s["n_gammas"])
            thetas: Any = (
                np.linspace(0.0, 1.0, s["n_thetas"])
                if d == 2
                else simplex_lattice(d, s["lattice_resolution"])
            )
            grid = potential_grid(problem, gammas, thetas, solver=s["inner"], options=opts.inner)
        result = solve_irl_grid_refine(problem, grid=grid, n_starts=s["n_starts"], options=opts)
    else:
        starts = None
        if s["start_theta"] is not None:
            if len(s["start_theta"]) != problem.reward_dim:
                raise ShapeError(
                    f"[solver] start_theta has {len(s['start_theta'])} entries but there are "
                    f"{problem.reward_dim} reward features"
                )
            starts = [(np.asarray(s["start_theta"]), float(s["start_gamma"]))]
        result = solve_irl(problem, starts=starts, options=opts)
    return result, grid


def _png(fig: Any) -> bytes:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _history_png(result: IRLResult) -> bytes:
    from frugalrl.evaluation.plotting import new_figure

    h = result.history
    it = np.arange(len(h))
    fig, axes = new_figure(3, width=4.2, height=3.4)
    vals = np.asarray(h.value)
    axes[0].plot(it, vals, marker=".")
    if np.all(vals > 0):
        axes[0].set_yscale("log")
    axes[0].set_title("F(θ, γ) along the outer loop (3.57)", fontsize=9)
    axes[1].plot(it, h.gamma, marker=".", color="C1")
    axes[1].set_title("γ", fontsize=9)
    for j in range(h.theta.shape[1]):
        axes[2].plot(it, h.theta[:, j], marker=".", label=f"θ_{j}")
    axes[2].set_title("θ", fontsize=9)
    axes[2].legend(fontsize=7)
    for ax in axes:
        ax.set_xlabel("accepted iteration")
        ax.grid(alpha=0.3)
    fig.tight_layout()
    return _png(fig)


def _landscape_png(grid: PotentialGrid, result: IRLResult) -> bytes:
    from frugalrl.evaluation.plotting import heatmap_figure

    z = np.asarray(grid.values, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        logz = np.where(np.isfinite(z) & (z > 0), np.log10(np.maximum(z, 1e-300)), np.nan)
    fig = heatmap_figure(
        [("log₁₀ F(θ, γ) on the grid", logz)],
        x=grid.thetas[:, 0],
        y=grid.gammas,
        xlabel="θ₀",
        ylabel="γ",
        marks=[(float(result.theta[0]), float(result.gamma))],
        colorbar_label="log₁₀ F",
    )
    return _png(fig)


def _summary_md(cfg: IRLRunConfig, out: IRLRunOutput, files: list[str]) -> str:
    r, info = out.result, out.info
    names = list(r.reward_features.names) if r.reward_features is not None else None
    theta = ", ".join(f"{t:.4g}" for t in r.theta)
    lines = [
        "# Sample-aware IRL result (thesis §3.4)",
        "",
        f"Config `{cfg.path}`; data `{info['data']}` ({info['n_lstd']} transitions, "
        f"{info['state_dim']}-D states, {info['action_dim']}-D actions); D_IRL: "
        f"{info['n_irl']} states ({info['irl_states']}).",
        f"Expert: {info['expert']}; η^E = {np.round(info['expert_eta'], 4).tolist()} "
        f"(in the learner's class: {info['expert_in_learner_class']}); RMS of demonstrated − "
        f"expert actions on the demonstrations: {info['expert_fit_rms']:.4g}.",
        "",
        "| quantity | value |",
        "|---|---|",
        f"| θ* (reward weights) | [{theta}]" + (f" on {names}" if names else "") + " |",
        f"| γ* (discount to learn with) | {r.gamma:.4g} |",
        f"| η* (worst learner compatible with (3.55)) | {np.round(r.eta, 4).tolist()} |",
        f"| F* = max distance to the expert | {r.value:.4g} |",
        f"| λ* | {r.multiplier:.4g} |",
        f"| outer loop | {r.n_iterations} accepted steps (joint and γ-only; max_iter caps the "
        f"outer iterations, each up to two steps), converged: {r.converged} |",
        f"| stop reason | {r.stop_reason} |",
        f"| validation | {'—' if r.validation is None else r.validation.message} |",
        *([f"| LSTDQ | {_ridge_note(info)} |"] if _ridge_note(info) else []),
        "",
        *_comparison_md(out),
        *_use_it(cfg, r),
        "",
    ]
    lines += [f"![{f}]({f})" for f in files if f.endswith(".png")]
    return "\n".join(lines) + "\n"


def _comparison_md(out: IRLRunOutput) -> list[str]:
    """The held-out comparison (BC, the IRL reward, the baselines) as a table, how each arm was
    obtained, and the recommendation."""
    c = out.comparison
    if c is None:
        return [f"Comparison with behavioural cloning: {out.comparison_note}.", ""]
    held = f"{c.test_episodes} whole episodes" if c.test_episodes else "a trailing block"

    def interval(x: float | None, ci: Any) -> str:
        if x is None or ci is None:
            return "—"
        return f"{x:.4g} [{ci[0]:.4g}, {ci[1]:.4g}]"

    lines = [
        f"## IRL reward or behavioural cloning? (held-out demonstrations: {c.test_rows} rows, "
        f"{held}; every arm fitted on the other {c.train_rows})",
        "",
        "| arm | mean held-out action error ‖π(s) − a‖ [95 % CI] | minus BC, paired [95 % CI] "
        "| note |",
        "|---|---|---|---|",
    ]
    for a in c.arms:
        diff = "—" if a.difference is None else interval(a.difference[0], a.difference[1:])
        lines.append(f"| {a.name} | {interval(a.mean, a.ci)} | {diff} | {a.note or ''} |")
    lines += ["", "How each arm's policy was obtained:", ""]
    lines += [f"- {a.name}: {a.description}." for a in c.arms]
    lines += ["", f"**Recommendation: {c.recommendation}.**", ""]
    return lines


def _use_it(cfg: IRLRunConfig, r: IRLResult) -> list[str]:
    """The "Use it" lines of ``summary.md``: code that runs as printed from the output folder
    (``env`` a Gymnasium env with the demonstrations' state and action spaces). A result that
    does not carry its reward features gets them rebuilt from the config's spec."""
    lines = [
        "Use it (from this folder; `env` is your Gymnasium environment): `result.reward_function()`"
        " is r_θ*(s, a) with `.gamma = γ*`, the wrapper replaces the env's reward by it (the "
        'original in `info["original_reward"]`).',
        "",
        "```python",
        "from frugalrl.irl import IRLResult, learned_reward_wrapper",
        "",
        'result = IRLResult.load("irl_result")',
    ]
    if r.reward_features is not None:
        lines.append("env = learned_reward_wrapper(env, result)")
    else:
        spec = dict(cfg.features["reward_features"])
        name = spec.pop("name")
        args = "".join(f", {k}={v!r}" for k, v in spec.items())
        if ":" in str(name):
            args += ", allow_import=True"
        lines += [
            "from frugalrl.features import make_features",
            "",
            "# the reward features are not saved with the result (not quadratic forms): rebuild",
            "# them as in the config's [reward_features]",
            f"phi = make_features({name!r}{args})",
            "env = learned_reward_wrapper(env, result, reward_features=phi)",
        ]
    return [*lines, "```"]


def write_outputs(cfg: IRLRunConfig, out: IRLRunOutput, out_dir: Path) -> list[Path]:
    """Write every output of a solved configuration into ``out_dir``; returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    r = out.result
    pngs = {"history.png": _history_png(r)}
    if (
        out.grid is not None
        and out.grid.thetas.shape[1] == 2
        and out.problem.theta_set == "simplex"
    ):
        pngs["landscape.png"] = _landscape_png(out.grid, r)
    names = list(r.reward_features.names) if r.reward_features is not None else None
    results = {
        "command": "frugalrl irl",
        "theta": r.theta.tolist(),
        "reward_feature_names": names,
        "gamma": r.gamma,
        "eta": r.eta.tolist(),
        "value": r.value,
        "multiplier": "inf" if math.isinf(r.multiplier) else r.multiplier,
        "converged": r.converged,
        "stop_reason": r.stop_reason,
        "n_iterations": r.n_iterations,
        "flagged": r.flagged,
        "validation": None if r.validation is None else r.validation.to_dict(),
        "forward_validation": {"skipped": out.forward_note}
        if out.forward_validation is None
        else out.forward_validation.to_dict(),
        "grid_argmin": None
        if out.grid is None
        else {
            "gamma": out.grid.best()[0],
            "theta": out.grid.best()[1].tolist(),
            "value": out.grid.best()[2],
        },
        "data": out.info,
        "comparison": out.comparison.to_dict()
        if out.comparison is not None
        else {"skipped": out.comparison_note},
        "problem": out.problem.summary(),
        "config": cfg.to_dict(),
        "files": ["irl_result.json", "irl_result.npz", *pngs, "summary.md"],
    }
    text = json.dumps(results, allow_nan=False, default=str)  # fail before writing anything
    summary = _summary_md(cfg, out, list(pngs))
    out_dir.mkdir(parents=True, exist_ok=True)
    written = list(r.save(out_dir / "irl_result"))
    for fname, data in pngs.items():
        atomic_write_bytes(out_dir / fname, data)
        written.append(out_dir / fname)
    atomic_write_json(out_dir / "results.json", json.loads(text))
    atomic_write_text(out_dir / "summary.md", summary)
    written += [out_dir / "results.json", out_dir / "summary.md"]
    return written


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the ``frugalrl irl`` options (``--config FILE.toml``, ``--out DIR``, ``--force``,
    ``--allow-import``, ``--allow-large``, ``--show-config``, ``--seeds``/``--seed-list``)."""
    parser.add_argument(
        "--config", required=True, metavar="FILE.toml", help="IRL configuration (see docs/irl.md)"
    )
    parser.add_argument(
        "--out",
        default=None,
        metavar="DIR",
        help="output folder (default: [output] dir of the config, else irl-out)",
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="write into an existing folder that is not a previous frugalrl irl output",
    )
    parser.add_argument(
        "--allow-import",
        action="store_true",
        help="allow 'package.module:attr' import paths in the config: this IMPORTS AND RUNS "
        "the named modules' code; use only with configs you trust",
    )
    parser.add_argument(
        "--allow-large",
        action="store_true",
        help="lift the size bounds on grid sizes, iterations and restarts",
    )
    parser.add_argument(
        "--show-config",
        action="store_true",
        help="print every config field (type, range, value, default, docstring) and exit",
    )
    add_seed_arguments(
        parser,
        default_help="they replace [data] seed and [solver] seed; default: one run with the "
        "config's seeds; several write OUT/seed=S/",
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bars")


_IRL_OUTPUT_FILES = ("irl_result.json", "irl_result.npz", "irl_result")


def _is_irl_output(folder: Path) -> bool:
    if any((folder / name).exists() for name in _IRL_OUTPUT_FILES):
        return True
    try:
        results = json.loads((folder / "results.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(results, dict) and results.get("command") == "frugalrl irl"


def check_out_dir(out_dir: Path, *, force: bool) -> None:
    """Refuse ``out_dir`` when it is a file, or an existing non-empty folder (a lock file aside)
    that is not a previous ``frugalrl irl`` output (unless ``force``): its files would be
    overwritten.

    Raises:
        ConfigError: with the fix (another folder, or ``--force``).
    """
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"--out {out_dir} exists and is not a folder; choose another path")
    check_out_folder(out_dir, force=force, is_own=_is_irl_output, what="frugalrl irl")


def main(args: argparse.Namespace) -> int:
    """Run ``frugalrl irl``: read the config, solve, write the outputs, print one line.

    Bad input raises :class:`~frugalrl.errors.FrugalError` (the CLI turns it into a one-line
    message and exit status 2) before any file is written.
    """
    cfg = load_config(
        args.config,
        allow_import=getattr(args, "allow_import", False),
        allow_large=getattr(args, "allow_large", False),
    )
    seeds = seeds_from_args(args)
    if getattr(args, "show_config", False):
        print(cfg.describe())
        if seeds is not None:
            print(f"seeds (replacing [data] seed and [solver] seed): {seeds}")
        return 0
    out_arg = getattr(args, "out", None)
    if out_arg is not None and not str(out_arg).strip():
        raise ConfigError("--out must not be empty; give an output folder")
    out_root = Path(out_arg) if out_arg is not None else Path(cfg.output["dir"] or "irl-out")
    runs: list[tuple[IRLRunConfig, Path]] = [(cfg, out_root)]
    if seeds is not None:
        runs = [
            (
                replace(cfg, data={**cfg.data, "seed": s}, solver={**cfg.solver, "seed": s}),
                out_root if len(seeds) == 1 else out_root / f"seed={s}",
            )
            for s in seeds
        ]
    for _, out_dir in runs:
        check_out_dir(out_dir, force=getattr(args, "force", False))
    # Every output folder is locked for the whole command: a second run into one fails at once
    # (OutputError); on an error, what the locks created is removed where nothing was written.
    with hold_out_folders([out_dir for _, out_dir in runs]):
        for run_cfg, out_dir in runs:
            out = run_config(run_cfg, progress=not getattr(args, "no_progress", False))
            write_outputs(run_cfg, out, out_dir)
            _print_result(out, out_dir)
    return 0


def _ridge_note(info: dict[str, Any]) -> str:
    """The note on an LSTDQ with fewer transitions than Q-features (solved only thanks to
    ``[irl] lstd_ridge``), or ``""``."""
    if not info.get("lstd_underdetermined"):
        return ""
    return (
        f"LSTDQ underdetermined: {info['n_lstd']} transitions < {info['q_dim']} Q-features, "
        f"solved with [irl] lstd_ridge = {info['lstd_ridge']:g} (Q̂ is set by the ridge, not "
        "by the data)"
    )


def _print_result(out: IRLRunOutput, out_dir: Path) -> None:
    r = out.result
    check = "not validated" if r.validation is None else r.validation.message
    note = _ridge_note(out.info)
    if r.flagged and not r.converged:
        note = "; ".join(
            x for x in (note, f"the outer loop did not converge ({r.stop_reason})") if x
        )
    print(
        f"frugalrl irl: θ* = {np.round(r.theta, 4).tolist()}, γ* = {r.gamma:.4g}, "
        f"η* = {np.round(r.eta, 4).tolist()}, F* = {r.value:.4g}; {check}"
        + (f"; {note}" if note else "")
        + f" -> {out_dir}"
    )
    if out.comparison is not None:
        print(f"  compared with BC on held-out demonstrations: {out.comparison.recommendation}")
    elif out.comparison_note:
        print(f"  comparison with BC: {out.comparison_note}")
