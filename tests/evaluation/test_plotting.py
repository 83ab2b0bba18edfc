"""Band figures state the interval method and the number of runs, and mark n < 5."""

from __future__ import annotations

import numpy as np

from frugalrl.evaluation.plotting import FEW_RUNS, band_caption, band_figure
from frugalrl.evaluation.stats import CurveStats


def _curves(n: int, method: str = "bootstrap") -> CurveStats:
    rng = np.random.default_rng(n)
    x = np.arange(5.0)
    return CurveStats.from_runs(
        [x] * n, [-np.abs(rng.normal(size=5)) for _ in range(n)], method=method
    )  # type: ignore[arg-type]


def _texts(fig: object) -> list[str]:
    texts = []
    for ax in fig.axes:  # type: ignore[attr-defined]
        texts += [t.get_text() for t in ax.texts]
        legend = ax.get_legend()
        if legend is not None:
            texts += [t.get_text() for t in legend.get_texts()]
    return texts


def test_caption_names_method_and_runs_and_marks_few_runs() -> None:
    assert band_caption({"a": _curves(3)}) == (
        "bands: 95% CI of the mean, percentile bootstrap; n = 3 runs (n < 5: rough)"
    )
    assert band_caption({"a": _curves(6), "b": _curves(8, "t")}) == (
        "bands: 95% CI of the mean, Student t, percentile bootstrap; n = 6-8 runs"
    )
    assert FEW_RUNS == 5
    assert band_caption({}) == ""


def test_figure_carries_the_caption_and_legend_marks() -> None:
    import matplotlib.pyplot as plt

    fig = band_figure([("panel", {"few": _curves(3), "many": _curves(10)}, "samples", "return")])
    texts = _texts(fig)
    plt.close(fig)
    assert any("percentile bootstrap" in t and "n = 3-10 runs (n < 5: rough)" in t for t in texts)
    assert "few (n=3 < 5)" in texts and "many (n=10)" in texts


def test_bootstrap_band_of_nonpositive_returns_stays_nonpositive() -> None:
    c = _curves(3)
    assert np.all(c.hi <= 0) and np.all(c.lo <= c.mean) and np.all(c.mean <= c.hi)
