"""Evaluation and model recommendation on the user's own target data (``frugalrl transfer``;
SPEC §6, §8; issue 8 parts 2-3).

- :func:`split_by_episode`: train / validation / test row indices that keep trajectories whole
  (:func:`frugalrl.models.episode_split`), so held-out errors are not flattered by rows of a
  trajectory the model was trained on.
- :func:`fit_candidates`: every target-only model class (:mod:`frugalrl.models.target_models`)
  and every mix (target + synthetic rows of one or all sources) on the training split.
- :func:`median_ci`: a percentile-bootstrap CI of a median error.
- :func:`recommend`: the candidate with the lowest validation median (the test split plays no
  part in the choice) and whether transfer helped on the test split.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from frugalrl._validation import FloatArray
from frugalrl.data.normalize import TripletNormalizer
from frugalrl.data.types import Triplets
from frugalrl.errors import EmptyDataError, ParameterError
from frugalrl.models.config import TransitionModelConfig
from frugalrl.models.predictors import prediction_errors
from frugalrl.models.target_models import (
    PredictorSpec,
    TargetModel,
    episode_split,
    fit_predictor,
)
from frugalrl.models.training import pool

__all__ = [
    "Candidate",
    "Split",
    "fit_candidates",
    "median_ci",
    "mix_candidates",
    "recommend",
    "split_by_episode",
    "target_only_specs",
]


@dataclass(frozen=True)
class Split:
    """Row indices of the target data: train, validation (model choice), test (report)."""

    train: np.ndarray
    """Training rows."""
    val: np.ndarray
    """Validation rows (model choice only)."""
    test: np.ndarray
    """Held-out test rows (reported, never used to choose)."""
    by_episode: bool
    """True if whole episodes were held out; False if the data are one trajectory (or have no
    episode marks) and trailing contiguous blocks were held out."""


def _sub_lengths(lengths: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Episode lengths of the rows ``rows`` (whole episodes, in order)."""
    ep = np.repeat(np.arange(lengths.size), lengths)[rows]
    _, counts = np.unique(ep, return_counts=True)
    return counts


def _check_rest(lengths: np.ndarray, rest_lengths: np.ndarray, test_fraction: float) -> None:
    """Refuse a test split that leaves too little for training and validation: one episode (of
    several; both need whole episodes), or fewer than 2 rows of a single trajectory."""
    n_rows, n_rest = int(lengths.sum()), int(rest_lengths.sum())
    if lengths.size > 1 and rest_lengths.size < 2:
        raise ParameterError(
            f"a held-out fraction of {test_fraction:g} holds out {lengths.size - 1} of the "
            f"{lengths.size} target episodes ({n_rows - n_rest} of {n_rows} rows), leaving one "
            "episode for training and validation, which each need whole episodes; lower "
            "--held-out (held_out_fraction)"
        )
    if lengths.size == 1 and n_rest < 2:
        raise ParameterError(
            f"a held-out fraction of {test_fraction:g} leaves {n_rest} of the {n_rows} target "
            "rows for training and validation (at least 2 are needed); lower --held-out "
            "(held_out_fraction)"
        )


def split_by_episode(
    n_rows: int,
    episode_lengths: Sequence[int] | None,
    test_fraction: float,
    *,
    val_fraction: float = 0.25,
    rng: np.random.Generator,
) -> Split:
    """Hold out ``test_fraction`` of the rows for the test split, then ``val_fraction`` of the
    rest for validation, both by whole episodes where there are several (else trailing blocks:
    the test block is the end of the trajectory, the validation block precedes it).

    Where the data mark several episodes, every split is made of whole episodes, so at least
    three episodes are needed.

    Raises:
        EmptyDataError: fewer than 3 rows, or exactly 2 episodes.
        ParameterError: ``test_fraction`` leaves one episode (or, for one trajectory, fewer than
            2 rows) for training and validation together.
    """
    lengths = np.asarray(episode_lengths if episode_lengths is not None else [n_rows])
    if int(lengths.sum()) != n_rows:
        raise ParameterError(
            f"episode lengths sum to {int(lengths.sum())} but the data have {n_rows} rows"
        )
    if n_rows < 3:
        raise EmptyDataError(
            f"the target data have {n_rows} row(s): too few for a train/validation/test "
            "split; give at least 3 rows"
        )
    if lengths.size == 2:
        raise EmptyDataError(
            "the target data have 2 episodes: a split into whole episodes needs at least 3 "
            "(training, validation and held-out test); give more episodes"
        )
    rest, test = episode_split(lengths, test_fraction, rng=rng)
    rest_lengths = _sub_lengths(lengths, rest)
    _check_rest(lengths, rest_lengths, test_fraction)
    tr, va = episode_split(rest_lengths, val_fraction, rng=rng)
    return Split(rest[tr], rest[va], test, by_episode=lengths.size > 1)


def target_only_specs(transition: TransitionModelConfig) -> dict[str, PredictorSpec]:
    """The target-only candidates: every class, MLPs trained with ``transition``."""
    return {
        "persistence": PredictorSpec("persistence", transition=transition),
        "linear LS": PredictorSpec("linear", transition=transition),
        "target only [mlp]": PredictorSpec("mlp", transition=transition),
        "target only [mlp_delta]": PredictorSpec("mlp_delta", transition=transition),
        "target only [linear_residual]": PredictorSpec("linear_residual", transition=transition),
        "target only [ensemble]": PredictorSpec(
            "mlp_delta", transition=transition, ensemble_size=5
        ),
    }


@dataclass(frozen=True, eq=False)
class Candidate:
    """One fitted candidate model."""

    label: str
    """Report label."""
    spec: PredictorSpec
    """Its class and hyperparameters."""
    synthetic: tuple[int, ...]
    """Indices of the sources whose synthetic rows it was trained on (empty: target only)."""
    model: TargetModel
    """Fitted on the training split (plus synthetic rows)."""
    method: str = "target only"
    """How the source data enter (``"target only"``, ``"mix"`` of synthetic rows, or a
    transfer method of :mod:`frugalrl.transfer.methods`)."""
    refit: Callable[[Triplets], TargetModel] | None = field(default=None, repr=False)
    """Fits the same recipe on other (normalized) target rows, for the final model; None: the
    spec on the rows plus the synthetic rows (:meth:`refit_on`)."""

    @property
    def is_transfer(self) -> bool:
        """Whether it uses source data (synthetic rows, or a source model)."""
        return bool(self.synthetic) or self.method != "target only"

    def refit_on(
        self,
        rows: Triplets,
        synthetic: Sequence[Triplets],
        normalizer: TripletNormalizer,
        *,
        seed: int,
        info: Mapping[str, Any] | None = None,
        task: str | None = None,
    ) -> TargetModel:
        """The candidate's recipe fitted on the normalized target ``rows`` (e.g. training +
        validation) instead of the training split."""
        if self.refit is not None:
            model = self.refit(rows)
            extra = {**dict(model.info), **dict(info or {})}
            if task is not None:
                extra["task"] = task
            return replace(model, info=extra)
        return fit_predictor(
            self.spec,
            pool(rows, *(synthetic[i] for i in self.synthetic)),
            seed=seed,
            normalizer=normalizer,
            train_is_normalized=True,
            info=info,
            task=task,
        )


def fit_candidates(
    train: Triplets,
    synthetic: Sequence[Triplets],
    names: Sequence[str],
    normalizer: TripletNormalizer,
    transition: TransitionModelConfig,
    *,
    seed: int,
    mix_kinds: Sequence[str] = ("mlp", "mlp_delta"),
) -> list[Candidate]:
    """Fit every target-only class on ``train`` and every mix ``target + source`` (and
    ``target + all sources`` for several) of each kind in ``mix_kinds``; all on normalized rows,
    each bundle carrying ``normalizer``."""
    out: list[Candidate] = []
    for label, spec in target_only_specs(transition).items():
        model = fit_predictor(
            spec, train, seed=seed, normalizer=normalizer, train_is_normalized=True
        )
        out.append(Candidate(label, spec, (), model))
    return out + mix_candidates(
        train, synthetic, names, normalizer, transition, seed=seed, mix_kinds=mix_kinds
    )


def mix_candidates(
    train: Triplets,
    synthetic: Sequence[Triplets],
    names: Sequence[str],
    normalizer: TripletNormalizer,
    transition: TransitionModelConfig,
    *,
    seed: int,
    mix_kinds: Sequence[str] = ("mlp", "mlp_delta"),
    first_index: int = 0,
    all_name: str = "all sources",
) -> list[Candidate]:
    """Every mix ``target + name`` (and ``target + {all_name}`` for several) of each kind in
    ``mix_kinds``, fitted on ``train`` plus the synthetic rows; ``first_index`` offsets the
    recorded indices of ``synthetic`` (when the caller keeps several groups in one list)."""
    out: list[Candidate] = []
    groups: list[tuple[str, tuple[int, ...]]] = [
        (f"target + {n}", (i,)) for i, n in enumerate(names)
    ]
    if len(synthetic) > 1:
        groups.append((f"target + {all_name}", tuple(range(len(synthetic)))))
    for kind in mix_kinds:
        spec = PredictorSpec(kind, transition=transition)  # type: ignore[arg-type]
        for label, idx in groups:
            data = pool(train, *(synthetic[i] for i in idx))
            model = fit_predictor(
                spec,
                data,
                seed=seed,
                normalizer=normalizer,
                train_is_normalized=True,
                info={"train_rows": len(train), "synthetic_rows": len(data) - len(train)},
            )
            shifted = tuple(i + first_index for i in idx)
            out.append(Candidate(f"{label} [{kind}]", spec, shifted, model, method="mix"))
    return out


def median_ci(
    errors: FloatArray, *, seed: int = 0, n_resamples: int = 1000
) -> tuple[float, float, float]:
    """Median of per-row errors with a 95 % percentile-bootstrap CI over rows."""
    import scipy.stats

    e = np.asarray(errors, dtype=np.float64).reshape(-1)
    if e.size == 0:
        raise EmptyDataError("no errors to summarize")
    med = float(np.median(e))
    if e.size < 2 or np.all(e == e[0]):
        return med, med, med
    res = scipy.stats.bootstrap(
        (e,),
        np.median,
        confidence_level=0.95,
        n_resamples=n_resamples,
        method="percentile",
        vectorized=True,
        batch=max(1, min(n_resamples, 2_000_000 // e.size)),
        random_state=np.random.default_rng(seed),
    )
    return med, float(res.confidence_interval.low), float(res.confidence_interval.high)


def _summary(errors: FloatArray) -> dict[str, float]:
    q25, q50, q75 = np.percentile(errors, [25, 50, 75])
    lo, hi = median_ci(errors)[1:]
    return {
        "median": float(q50),
        "median_ci_lo": lo,
        "median_ci_hi": hi,
        "q25": float(q25),
        "q75": float(q75),
        "mean": float(np.mean(errors)),
        "n": int(errors.size),
    }


def recommend(
    candidates: Sequence[Candidate],
    val: Triplets,
    tests: Mapping[str, Triplets],
) -> dict[str, Any]:
    """Choose on ``val`` (lowest validation median), report on every test set.

    Returns ``{"validation": {label: summary}, "tests": {set: {label: summary}},
    "recommended": label, "best_target_only": label, "best_transfer": label or None,
    "verdicts": {set: {...}}}``. The best target-only and best transfer models are also chosen
    on validation; the verdict compares their test medians: transfer helped if the transfer
    model's test median is lower, "clearly" if its CI lies below the other's.
    """
    if not candidates:
        raise ParameterError("no candidate models")
    val_err = {c.label: prediction_errors(c.model.normalized(), val) for c in candidates}
    validation = {k: _summary(v) for k, v in val_err.items()}

    def best(pool_: Sequence[Candidate]) -> str | None:
        return min((c.label for c in pool_), key=lambda k: validation[k]["median"], default=None)

    recommended = best(candidates)
    assert recommended is not None
    only = best([c for c in candidates if not c.is_transfer])
    assert only is not None
    trans = best([c for c in candidates if c.is_transfer])
    out_tests: dict[str, dict[str, dict[str, float]]] = {}
    verdicts: dict[str, dict[str, Any]] = {}
    for name, test in tests.items():
        out_tests[name] = {
            c.label: _summary(prediction_errors(c.model.normalized(), test)) for c in candidates
        }
        t = out_tests[name]
        if trans is None:
            continue
        a, b = t[trans], t[only]
        helped = a["median"] < b["median"]
        verdicts[name] = {
            "best_transfer": trans,
            "best_target_only": only,
            "transfer_median": a["median"],
            "target_only_median": b["median"],
            "ratio": a["median"] / b["median"] if b["median"] > 0 else None,
            "helped": bool(helped),
            "clearly": bool(helped and a["median_ci_hi"] < b["median_ci_lo"]),
            "beats_persistence": bool(a["median"] < t["persistence"]["median"]),
            "beats_linear": bool(a["median"] < t["linear LS"]["median"]),
        }
    return {
        "validation": validation,
        "tests": out_tests,
        "recommended": recommended,
        "best_target_only": only,
        "best_transfer": trans,
        "verdicts": verdicts,
    }
