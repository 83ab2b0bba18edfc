"""Tests of Student-t and percentile-bootstrap confidence intervals and learning-curve
aggregation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from frugalrl.errors import EmptyDataError, NonFiniteError, ParameterError, ShapeError
from frugalrl.evaluation.stats import CurveStats, bootstrap_ci, mean_ci, seed_ci, seed_ci_label

runs = arrays(np.float64, st.integers(2, 12), elements=st.floats(-1e3, 1e3, allow_nan=False))


def test_mean_ci_hand_computed() -> None:
    # x = 1..4: mean 2.5, s = sqrt(5/3), t_{0.975, 3} = 3.182446305284263
    mean, lo, hi = mean_ci([1.0, 2.0, 3.0, 4.0])
    half = 3.182446305284263 * np.sqrt(5.0 / 3.0) / 2.0
    assert float(mean) == 2.5
    assert float(lo) == pytest.approx(2.5 - half, rel=1e-12)
    assert float(hi) == pytest.approx(2.5 + half, rel=1e-12)
    # two runs 0 and 2 at 90 %: t_{0.95, 1} = 6.313751514675043, s = sqrt(2), sem = 1
    _, lo, hi = mean_ci([0.0, 2.0], confidence=0.9)
    assert float(hi) - 1.0 == pytest.approx(6.313751514675043, rel=1e-12)


def test_mean_ci_along_axis() -> None:
    x = np.array([[1.0, 10.0], [3.0, 10.0]])
    mean, lo, hi = mean_ci(x, axis=0)
    np.testing.assert_allclose(mean, [2.0, 10.0])
    np.testing.assert_allclose(lo[1], hi[1])  # zero spread: zero width
    m1, _, _ = mean_ci(x, axis=1)
    np.testing.assert_allclose(m1, [5.5, 6.5])


@settings(max_examples=60, deadline=None)
@given(x=runs, shift=st.floats(-1e3, 1e3), c=st.floats(0.5, 0.99))
def test_mean_ci_properties(x: np.ndarray, shift: float, c: float) -> None:
    mean, lo, hi = mean_ci(x, confidence=c)
    assert lo <= mean <= hi
    m2, lo2, hi2 = mean_ci(x + shift, confidence=c)  # shift-equivariant
    assert float(m2) == pytest.approx(float(mean) + shift, abs=1e-6)
    assert float(hi2 - lo2) == pytest.approx(float(hi - lo), rel=1e-6, abs=1e-6)
    _, lo_w, hi_w = mean_ci(x, confidence=min(0.999, c + 0.005))  # more confidence, wider
    assert hi_w - lo_w >= hi - lo - 1e-9


def test_mean_ci_single_and_bad_input() -> None:
    with pytest.raises(ParameterError, match="at least 2 runs"):
        mean_ci([1.0])
    mean, lo, hi = mean_ci([1.0], allow_single=True)
    assert float(mean) == 1.0 and lo == -np.inf and hi == np.inf
    with pytest.raises(EmptyDataError):
        mean_ci(np.zeros((0,)))
    with pytest.raises(NonFiniteError):
        mean_ci([1.0, np.nan])
    with pytest.raises(ParameterError, match="confidence"):
        mean_ci([1.0, 2.0], confidence=1.0)
    with pytest.raises(ShapeError):
        mean_ci(3.0)


def test_curve_stats_identical_grids() -> None:
    xs = [np.array([0, 10, 20]), np.array([0, 10, 20])]
    ys = [np.array([0.0, 1.0, 2.0]), np.array([2.0, 3.0, 4.0])]
    cs = CurveStats.from_runs(xs, ys, method="t")
    np.testing.assert_array_equal(cs.x, [0, 10, 20])
    np.testing.assert_allclose(cs.mean, [1.0, 2.0, 3.0])
    assert cs.n_runs == 2 and cs.method == "t"
    _, lo, hi = mean_ci(np.vstack(ys))
    np.testing.assert_allclose(cs.lo, lo)
    np.testing.assert_allclose(cs.hi, hi)
    # The default percentile bootstrap of two runs spans (almost exactly) the two values.
    bs = CurveStats.from_runs(xs, ys)
    assert bs.method == "bootstrap"
    np.testing.assert_allclose(bs.lo, ys[0])
    np.testing.assert_allclose(bs.hi, ys[1])


def test_curve_stats_interpolates_onto_common_range() -> None:
    xs = [np.array([0.0, 10.0, 20.0]), np.array([5.0, 15.0, 30.0])]
    ys = [np.array([0.0, 10.0, 20.0]), np.array([5.0, 15.0, 30.0])]  # y = x in both runs
    cs = CurveStats.from_runs(xs, ys)
    np.testing.assert_array_equal(cs.x, [5.0, 10.0, 15.0, 20.0])  # union inside [5, 20]
    np.testing.assert_allclose(cs.values, [cs.x, cs.x])
    np.testing.assert_allclose(cs.lo, cs.x)  # identical runs: zero width
    grid = CurveStats.from_runs(xs, ys, grid=[6.0, 12.5])
    np.testing.assert_allclose(grid.mean, [6.0, 12.5])


@settings(max_examples=30, deadline=None)
@given(
    slopes=st.lists(st.floats(-5, 5), min_size=2, max_size=5),
    n_points=st.integers(2, 10),
)
def test_curve_stats_linear_curves_are_exact(slopes: list[float], n_points: int) -> None:
    rng = np.random.default_rng(len(slopes) * 100 + n_points)
    xs = [
        np.sort(rng.choice(np.arange(1, 100), n_points, replace=False)).astype(float)
        for _ in slopes
    ]
    xs = [np.concatenate([[0.0], x, [100.0]]) for x in xs]
    ys = [a * x for a, x in zip(slopes, xs, strict=True)]
    cs = CurveStats.from_runs(xs, ys, grid=np.linspace(0, 100, 11))
    np.testing.assert_allclose(cs.mean, np.mean(slopes) * np.linspace(0, 100, 11), atol=1e-9)


def test_curve_stats_bad_input() -> None:
    with pytest.raises(ParameterError, match="extrapolated"):
        CurveStats.from_runs([[0, 1], [0, 2]], [[0, 1], [0, 2]], grid=[0, 2])
    with pytest.raises(ParameterError, match="strictly increasing"):
        CurveStats.from_runs([[0, 0, 1], [0, 1, 2]], [[0, 1, 2], [0, 1, 2]])
    with pytest.raises(ParameterError, match="no common"):
        CurveStats.from_runs([[0, 1], [2, 3]], [[0, 1], [2, 3]])
    with pytest.raises(ShapeError, match="x has shape"):
        CurveStats.from_runs([[0, 1]], [[0, 1, 2]])
    with pytest.raises(ShapeError, match="y arrays"):
        CurveStats.from_runs([[0, 1]], [])
    with pytest.raises(EmptyDataError):
        CurveStats.from_runs([], [])
    with pytest.raises(ParameterError, match="at least 2 runs"):
        CurveStats.from_runs([[0, 1]], [[0, 1]])
    single = CurveStats.from_runs([[0, 1]], [[0, 1]], allow_single=True)
    assert np.all(np.isinf(single.hi))


def test_curve_stats_to_dict() -> None:
    import json

    cs = CurveStats.from_runs([[0, 1], [0, 1]], [[0.0, 1.0], [1.0, 2.0]])
    d = json.loads(json.dumps(cs.to_dict()))
    assert d["mean"] == [0.5, 1.5] and d["confidence"] == 0.95


def test_bootstrap_stays_in_the_range_where_student_t_leaves_it() -> None:
    """Issue 10's case: returns of a reward <= 0, three skewed runs."""
    returns = np.array([-3.0, -0.1, -0.05])
    _, _, t_hi = mean_ci(returns)
    assert float(t_hi) > 0  # the Student-t band claims positive returns are plausible
    m, lo, hi = bootstrap_ci(returns)
    assert returns.min() <= float(lo) <= float(m) <= float(hi) <= returns.max() < 0


def test_bootstrap_matches_student_t_for_many_normal_runs(rng: np.random.Generator) -> None:
    x = rng.normal(2.0, 1.0, size=(400, 3))
    m, lo, hi = bootstrap_ci(x, axis=0, n_resamples=4000, seed=1)
    _, t_lo, t_hi = mean_ci(x, axis=0)
    np.testing.assert_allclose(m, x.mean(axis=0))
    # Both estimate the same 95 % interval; half-widths agree within 10 %.
    np.testing.assert_allclose(hi - lo, t_hi - t_lo, rtol=0.1)
    np.testing.assert_allclose((hi + lo) / 2, m, atol=0.05)


def test_bootstrap_is_deterministic_per_seed(rng: np.random.Generator) -> None:
    x = rng.normal(size=(6, 4))
    a = bootstrap_ci(x, seed=3)
    b = bootstrap_ci(x, seed=3)
    c = bootstrap_ci(x, seed=4)
    for u, v in zip(a, b, strict=True):
        np.testing.assert_array_equal(u, v)
    assert not np.array_equal(a[1], c[1])
    g1, g2 = np.random.default_rng(9), np.random.default_rng(9)
    np.testing.assert_array_equal(bootstrap_ci(x, seed=g1)[2], bootstrap_ci(x, seed=g2)[2])


def test_bootstrap_edge_cases_and_bad_input() -> None:
    m, lo, hi = bootstrap_ci(np.full((4, 3), 2.5))
    np.testing.assert_array_equal(lo, m)
    np.testing.assert_array_equal(hi, m)
    m, lo, hi = bootstrap_ci([[1.0, 2.0]], allow_single=True)
    assert np.all(np.isinf(lo)) and np.all(np.isinf(hi))
    with pytest.raises(ParameterError, match="at least 2 runs"):
        bootstrap_ci([1.0])
    with pytest.raises(ParameterError, match="n_resamples"):
        bootstrap_ci([1.0, 2.0], n_resamples=10)
    with pytest.raises(ParameterError, match="seed"):
        bootstrap_ci([1.0, 2.0], seed=-1)
    with pytest.raises(ParameterError, match="confidence"):
        bootstrap_ci([1.0, 2.0], confidence=1.5)
    with pytest.raises(NonFiniteError):
        bootstrap_ci([1.0, np.nan])
    with pytest.raises(EmptyDataError):
        bootstrap_ci(np.zeros((0, 3)))
    with pytest.raises(ShapeError):
        bootstrap_ci(3.0)


def test_curve_stats_bounds_clip_the_band() -> None:
    xs = [np.arange(3.0)] * 3
    ys = [np.array([-3.0, -3.0, -3.0]), np.array([-0.1, -0.1, -0.1]), np.array([0.0, 0.0, 0.0])]
    t = CurveStats.from_runs(xs, ys, method="t")
    assert np.all(t.hi > 0)
    clipped = CurveStats.from_runs(xs, ys, method="t", bounds=(None, 0.0))
    assert np.all(clipped.hi <= 0) and np.all(clipped.lo == t.lo)
    with pytest.raises(ParameterError, match="bounds"):
        CurveStats.from_runs(xs, ys, bounds=(1.0, 0.0))
    with pytest.raises(ParameterError, match="method"):
        CurveStats.from_runs(xs, ys, method="normal")  # type: ignore[arg-type]
    d = CurveStats.from_runs(xs, ys).to_dict()
    assert d["method"] == "bootstrap" and d["n_runs"] == 3


def test_curve_stats_validates_its_shapes() -> None:
    g = np.arange(3.0)
    with pytest.raises(ShapeError, match="values"):
        CurveStats(g, np.zeros((2, 4)), g, g, g, 0.95)
    with pytest.raises(ShapeError, match="lo"):
        CurveStats(g, np.zeros((2, 3)), g, g[:2], g, 0.95)


@settings(max_examples=30, deadline=None)
@given(runs)
# Found by hypothesis: the float mean of equal values can differ from them by an ulp.
@example(np.full(6, 6.946781322598875e-102))
@example(np.full(3, 6.946781322598875e-102))
def test_bootstrap_interval_never_leaves_the_values_range(x: np.ndarray) -> None:
    m, lo, hi = bootstrap_ci(x, n_resamples=200)
    assert x.min() <= float(lo) <= float(m) + 1e-9 * (1 + abs(float(m)))
    assert float(m) - 1e-9 * (1 + abs(float(m))) <= float(hi) <= x.max()


def test_seed_ci_stays_in_range_where_student_t_does_not() -> None:
    # Steps to the goal of 3 seeds (the irl-mountaincar case): the t-interval goes negative.
    steps = [120.0, 150.0, 999.0]
    assert float(mean_ci(steps)[1]) < 0.0
    m, lo, hi = seed_ci(steps)
    assert lo is not None and hi is not None
    assert m == pytest.approx(423.0) and 120.0 <= lo <= m <= hi <= 999.0


def test_seed_ci_is_the_seeded_bootstrap_and_handles_degenerate_input() -> None:
    x = [0.3, 1.2, 2.0, 2.5, 7.0]
    m, lo, hi = seed_ci(x)
    bm, blo, bhi = bootstrap_ci(x, seed=0)
    assert (m, lo, hi) == (float(bm), float(blo), float(bhi))
    assert seed_ci(x) == seed_ci(x)  # deterministic
    assert seed_ci(x, seed=1) != seed_ci(x, seed=0)
    assert seed_ci([4.0]) == (4.0, None, None)
    assert seed_ci([2.0, 2.0, 2.0]) == (2.0, 2.0, 2.0)
    with pytest.raises(EmptyDataError, match="no seeds"):
        seed_ci([])
    with pytest.raises(NonFiniteError):
        seed_ci([1.0, np.nan])
    with pytest.raises(ParameterError, match="confidence"):
        seed_ci([1.0, 2.0], confidence=1.5)


def test_seed_ci_label_names_the_method() -> None:
    assert seed_ci_label(10) == "95 % bootstrap CI over 10 seeds"
    assert seed_ci_label(1, 0.9) == "90 % bootstrap CI over 1 seed"
