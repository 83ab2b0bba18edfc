"""Prediction-error summaries and the evaluation protocol's tables (thesis §4.3.2.1, issue 8
part 3).

- :func:`error_summary`: median, quartiles and mean of per-sample errors ``‖T(s, a) − s'‖²``.
- :func:`protocol_table`: per-run summaries ``{test set: {model: error_summary}}`` aggregated
  over runs with bootstrap CIs (:func:`frugalrl.evaluation.seed_ci`), with whether each model
  beats the persistence and linear least-squares references; :data:`PROTOCOL_HEADER` names the
  columns of its rows.
- :func:`transfer_verdict`: whether transfer helped on one test set (best transfer model against
  the best target-only model, CIs over runs).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from frugalrl.errors import ParameterError
from frugalrl.evaluation.stats import seed_ci

__all__ = ["PROTOCOL_HEADER", "error_summary", "protocol_table", "transfer_verdict"]


def error_summary(errors: ArrayLike) -> dict[str, float]:
    """Median, quartiles and mean of per-sample errors ``‖T(s, a) − s'‖²`` (§4.3.2.1)."""
    e = np.asarray(errors, dtype=np.float64).reshape(-1)
    if e.size == 0:
        raise ParameterError("no errors to summarize")
    q25, q50, q75 = np.percentile(e, [25, 50, 75])
    return {
        "median": float(q50),
        "q25": float(q25),
        "q75": float(q75),
        "mean": float(np.mean(e)),
        "n": int(e.size),
    }


def protocol_table(
    per_run: Sequence[Mapping[str, Mapping[str, Mapping[str, float]]]],
    *,
    statistic: str = "median",
) -> tuple[dict[str, dict[str, dict[str, Any]]], list[tuple[Any, ...]]]:
    """Aggregate per-run :func:`set_summaries` over runs: ``{set: {model: {mean, lo, hi, n,
    beats_persistence, beats_linear}}}`` and table rows ``(test set, model, mean, lo, hi, n,
    beats persistence, beats linear LS)``. A model beats a reference when its mean over runs of
    the per-run ``statistic`` is below the reference's. The linear reference is the row named
    ``"linear LS"``."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    rows: list[tuple[Any, ...]] = []
    if not per_run:
        return out, rows
    for name in per_run[0]:
        labels = list(per_run[0][name])
        out[name] = {}
        for label in labels:
            vals = [r[name][label][statistic] for r in per_run if label in r.get(name, {})]
            m, lo, hi = seed_ci(vals)
            out[name][label] = {"mean": m, "lo": lo, "hi": hi, "n": len(vals)}
        pers = out[name].get("persistence", {}).get("mean")
        lin = out[name].get("linear LS", {}).get("mean")
        for label, s in out[name].items():
            s["beats_persistence"] = None if pers is None else bool(s["mean"] < pers)
            s["beats_linear"] = None if lin is None else bool(s["mean"] < lin)
            rows.append(
                (
                    name,
                    label,
                    s["mean"],
                    s["lo"],
                    s["hi"],
                    s["n"],
                    s["beats_persistence"],
                    s["beats_linear"],
                )
            )
    return out, rows


PROTOCOL_HEADER = (
    "test set",
    "model",
    "median error (mean over runs)",
    "95% bootstrap CI lo",
    "95% bootstrap CI hi",
    "runs",
    "beats persistence",
    "beats linear LS",
)


def _stat_text(s: Mapping[str, Any]) -> str:
    if s.get("lo") is None or s.get("hi") is None:
        return f"{s['mean']:.3g}"
    return f"{s['mean']:.3g} [{s['lo']:.3g}, {s['hi']:.3g}]"


def transfer_verdict(
    table: Mapping[str, Mapping[str, Any]],
    target_only: Sequence[str],
    transfer: Sequence[str],
) -> dict[str, Any]:
    """Whether transfer helped on one test set: the best transfer model (lowest mean) against
    the best target-only model, with persistence and linear LS beside them. "Helped" means
    the best transfer model's mean is below the best target-only model's; "clearly" means its
    CI lies entirely below the other's CI as well (CIs over runs)."""
    only = [m for m in target_only if m in table]
    trans = [m for m in transfer if m in table]
    if not only or not trans:
        raise ParameterError("transfer_verdict needs target-only and transfer models in the table")
    best_only = min(only, key=lambda m: table[m]["mean"])
    best_trans = min(trans, key=lambda m: table[m]["mean"])
    a, b = table[best_trans], table[best_only]
    helped = bool(a["mean"] < b["mean"])
    clearly = bool(
        helped and a.get("hi") is not None and b.get("lo") is not None and a["hi"] < b["lo"]
    )
    ratio = float(a["mean"] / b["mean"]) if b["mean"] > 0 else float("inf")
    pers = table.get("persistence")
    lin = table.get("linear LS")
    text = (
        f"best transfer model {best_trans} {_stat_text(a)} vs best target-only model "
        f"{best_only} {_stat_text(b)} (ratio {ratio:.3g}): transfer "
        + (
            "helped" + (" (CIs apart)" if clearly else " (CIs overlap)")
            if helped
            else "did NOT help"
        )
        + (f"; persistence {_stat_text(pers)}" if pers else "")
        + (f"; linear LS {_stat_text(lin)}" if lin else "")
    )
    return {
        "best_transfer": best_trans,
        "best_target_only": best_only,
        "ratio": ratio,
        "helped": helped,
        "clearly": clearly,
        "beats_persistence": None if pers is None else bool(a["mean"] < pers["mean"]),
        "beats_linear": None if lin is None else bool(a["mean"] < lin["mean"]),
        "text": text,
    }
