"""Consistent matplotlib figures for experiment outputs: curves with confidence bands, error
distributions, heat maps. Every function draws into a new figure (Agg backend) and returns it;
the runner saves it as PNG.

Band figures state on each panel how the bands were computed and over how many runs
(``bands: 95% CI of the mean, percentile bootstrap; n = 3 runs``); a curve of fewer than
:data:`FEW_RUNS` runs is marked in the legend (``n=3 < 5``) and its band drawn hatched, since an
interval from so few runs is rough whatever the method.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from frugalrl.evaluation.stats import CurveStats, ci_method_label

__all__ = ["FEW_RUNS", "band_caption", "band_figure", "box_figure", "heatmap_figure", "new_figure"]

FEW_RUNS = 5
"""Curves of fewer runs than this are marked on the figures."""


def new_figure(ncols: int = 1, *, width: float = 5.5, height: float = 3.8) -> tuple[Any, Any]:
    """A figure with ``ncols`` axes side by side (Agg backend, no display needed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, ncols, figsize=(width * ncols, height), squeeze=False)
    return fig, axes[0]


def band_caption(curves: Mapping[str, CurveStats]) -> str:
    """The caption of a panel's bands: level, method(s) and the number(s) of runs."""
    if not curves:
        return ""
    confs = sorted({c.confidence for c in curves.values()})
    methods = sorted({ci_method_label(c.method) for c in curves.values()})
    ns = sorted({c.n_runs for c in curves.values()})
    level = "/".join(f"{c:.0%}" for c in confs)
    n_text = f"n = {ns[0]}" if len(ns) == 1 else f"n = {ns[0]}-{ns[-1]}"
    few = f" (n < {FEW_RUNS}: rough)" if ns[0] < FEW_RUNS else ""
    return f"bands: {level} CI of the mean, {', '.join(methods)}; {n_text} runs{few}"


def _draw_bands(
    ax: Any,
    curves: Mapping[str, CurveStats],
    confidence_label: bool,
    styles: Mapping[str, Mapping[str, Any]] | None = None,
) -> None:
    for label, c in curves.items():
        few = c.n_runs < FEW_RUNS
        text = f"{label} (n={c.n_runs}{f' < {FEW_RUNS}' if few else ''})"
        (line,) = ax.plot(c.x, c.mean, label=text, **{"lw": 1.6, **(styles or {}).get(label, {})})
        if c.n_runs > 1 and np.all(np.isfinite(c.lo)):
            ax.fill_between(
                c.x,
                c.lo,
                c.hi,
                facecolor=line.get_color(),
                edgecolor=line.get_color() if few else "none",
                alpha=0.2,
                lw=0,
                hatch="///" if few else None,
            )
    if confidence_label and curves:
        ax.text(
            0.99,
            0.01,
            band_caption(curves),
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=7,
            color="0.4",
        )


def band_figure(
    panels: Sequence[tuple[str, Mapping[str, CurveStats], str, str]],
    *,
    hlines: Sequence[Mapping[str, float]] | None = None,
    suptitle: str | None = None,
    styles: Mapping[str, Mapping[str, Any]] | None = None,
) -> Any:
    """One panel per ``(title, {label: CurveStats}, xlabel, ylabel)``: mean curves with CI bands,
    each panel captioned with the interval method and the number of runs (:func:`band_caption`).

    ``hlines[i]`` maps a label to a horizontal reference line drawn in panel i (e.g. the expert
    parameter). ``styles`` maps a curve label to ``Axes.plot`` keywords (``color``, ``ls``, …),
    so a curve keeps its look across panels; its band takes the line's colour.
    """
    fig, axes = new_figure(len(panels))
    for i, (title, curves, xlabel, ylabel) in enumerate(panels):
        ax = axes[i]
        _draw_bands(ax, curves, confidence_label=True, styles=styles)
        for label, y in (hlines[i] if hlines and i < len(hlines) else {}).items():
            ax.axhline(y, color="k", ls="--", lw=1, label=label)
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    if suptitle:
        fig.suptitle(suptitle, fontsize=11)
    fig.tight_layout()
    return fig


def box_figure(
    groups: Mapping[str, ArrayLike],
    *,
    ylabel: str,
    title: str,
    log: bool = True,
    reference: Mapping[str, float] | None = None,
) -> Any:
    """Box plots of per-sample values (e.g. prediction errors) per group, optional log scale and
    horizontal reference lines (e.g. the persistence baseline's median)."""
    fig, axes = new_figure(1, width=max(5.5, 1.1 * len(groups) + 2))
    ax = axes[0]
    data = [np.asarray(v, dtype=float) for v in groups.values()]
    ax.boxplot(data, showfliers=False)
    ax.set_xticks(range(1, len(groups) + 1), list(groups), rotation=30, ha="right", fontsize=8)
    for label, y in (reference or {}).items():
        ax.axhline(y, ls="--", lw=1, color="0.3", label=label)
    if reference:
        ax.legend(fontsize=8)
    if log:
        ax.set_yscale("log")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return fig


def heatmap_figure(
    panels: Sequence[tuple[str, ArrayLike]],
    *,
    x: ArrayLike,
    y: ArrayLike,
    xlabel: str,
    ylabel: str,
    marks: Sequence[tuple[float, float] | None] | None = None,
    colorbar_label: str = "",
) -> Any:
    """One heat map per ``(title, Z)`` with ``Z[i, j]`` at ``(x[j], y[i])``; non-finite cells are
    drawn grey; ``marks[k]`` is an (x, y) point marked in panel k (e.g. the argmin)."""
    import matplotlib.pyplot as plt

    xs, ys = np.asarray(x, float), np.asarray(y, float)
    fig, axes = new_figure(len(panels), width=4.2, height=3.6)
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.75")
    for k, (title, z) in enumerate(panels):
        ax = axes[k]
        zz = np.ma.masked_invalid(np.asarray(z, float))
        mesh = ax.pcolormesh(xs, ys, zz, shading="auto", cmap=cmap)
        fig.colorbar(mesh, ax=ax, label=colorbar_label if k == len(panels) - 1 else "")
        mark = marks[k] if marks and k < len(marks) else None
        if mark is not None:
            ax.plot([mark[0]], [mark[1]], marker="*", color="red", ms=12, mec="white")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel if k == 0 else "")
    fig.tight_layout()
    return fig
