"""Each experiment's verdict rule, on tiny hand-made statistics (no unit results)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from frugalrl.experiments.irl_baselines import (
    BaselinesStats,
    ComparisonStats,
    baselines_verdict,
    comparison_verdict,
)
from frugalrl.experiments.irl_landscape import LandscapeConfig, LandscapeStats, landscape_verdict
from frugalrl.experiments.irl_mountaincar import MountainCarStats, mountaincar_verdict
from frugalrl.experiments.irl_pitch import PitchStats, pitch_verdict, r1_ahead
from frugalrl.experiments.irl_sample_efficiency import (
    SampleEfficiencyStats,
    sample_efficiency_verdict,
)
from frugalrl.experiments.irl_vs_real import IRLvsRealStats, irl_vs_real_verdict
from frugalrl.experiments.lqg_basics import LQGBasicsConfig, LQGBasicsStats, lqg_basics_verdict
from frugalrl.experiments.transfer_control import ControlConfig, ControlStats, control_verdict
from frugalrl.experiments.transfer_mappings import MappingsStats, mappings_verdict
from frugalrl.experiments.transfer_physics_shift import (
    PhysicsShiftStats,
    PhysicsShiftVerdict,
    physics_shift_verdict,
)
from frugalrl.experiments.transfer_prediction import PredictionStats, prediction_verdict
from frugalrl.experiments.transfer_synthetic_budget import (
    SyntheticBudgetStats,
    synthetic_budget_verdict,
)
from frugalrl.experiments.transfer_target_budget import TargetBudgetStats, target_budget_verdict
from frugalrl.experiments.verdicts import Verdict

# --- tl-control (Fig 4.7) -------------------------------------------------------------------


def _control(
    small: float | None = 0.0,
    large: float | None = 0.9,
    transfer: tuple[float | None, ...] = (0.9, 0.85, 0.8),
    real: float | None = 1.0,
) -> Verdict:
    stats = ControlStats(
        small_success=small, large_success=large, transfer_success=transfer, real_success=real
    )
    return control_verdict(stats, ControlConfig())


def test_control_reproduced_when_small_fails_and_transfer_like_large() -> None:
    v = _control()
    assert v.reproduced is True
    assert v.checks == {
        "small_target_fails": True,
        "transfer_like_large": True,
        "reference_failed": False,
    }


def test_control_not_reproduced_when_small_model_succeeds() -> None:
    v = _control(small=0.5)  # not below fail_below = 0.5
    assert v.reproduced is False
    assert v.checks["small_target_fails"] is False


def test_control_not_reproduced_when_a_transfer_model_lags_the_large_one() -> None:
    # target = max(0.5, 0.9 - 0.1) = 0.8: 0.79 misses it, 0.8 meets it.
    assert _control(transfer=(0.9, 0.79, 0.9)).reproduced is False
    assert _control(transfer=(0.9, 0.8, 0.9)).reproduced is True


def test_control_transfer_must_not_fail_even_if_large_fails() -> None:
    # T_5000 at 0.3: the target is fail_below = 0.5, not 0.2.
    assert _control(large=0.3, transfer=(0.45, 0.6, 0.6)).reproduced is False
    assert _control(large=0.3, transfer=(0.5, 0.6, 0.6)).reproduced is True


def test_control_failed_reference_is_no_verdict() -> None:
    v = _control(real=0.2)
    assert v.reproduced is None
    assert v.checks["reference_failed"] is True
    assert v.checks["small_target_fails"] is True  # still reported


def test_control_missing_policy_is_no_verdict() -> None:
    assert _control(small=None).reproduced is None
    assert _control(transfer=(0.9, None, 0.9)).reproduced is None
    v = _control(real=None)  # the reference missing does not withhold the verdict
    assert v.reproduced is True
    assert v.checks["reference_failed"] is False


# --- lqg-basics ((3.58)) --------------------------------------------------------------------


def test_lqg_basics_verdict() -> None:
    cfg = LQGBasicsConfig()
    good = LQGBasicsStats(expert_gain=0.5884, final_eta_mean=-0.58, optimal_eta=-0.5884)
    assert lqg_basics_verdict(good, cfg).reproduced is True
    wrong_gain = LQGBasicsStats(expert_gain=0.59, final_eta_mean=-0.59, optimal_eta=-0.59)
    assert lqg_basics_verdict(wrong_gain, cfg).reproduced is False
    far = LQGBasicsStats(
        expert_gain=0.588, final_eta_mean=-0.588 + cfg.tolerance, optimal_eta=-0.588
    )
    assert lqg_basics_verdict(far, cfg).reproduced is False  # the tolerance is strict


# --- irl-landscape (Fig 3.1) ----------------------------------------------------------------


def test_landscape_verdict_needs_both_claims_in_the_share_of_seeds() -> None:
    cfg = LandscapeConfig()
    assert landscape_verdict(LandscapeStats(0.5, 0.5), cfg).reproduced is True  # >= share
    assert landscape_verdict(LandscapeStats(1.0, 0.49), cfg).reproduced is False
    v = landscape_verdict(LandscapeStats(0.3, 1.0), cfg)
    assert v.reproduced is False
    assert v.checks == {"goal0_claim": False, "claim_goal_claim": True}


# --- irl-mountaincar (Fig 3.6) --------------------------------------------------------------


def test_mountaincar_verdict() -> None:
    assert mountaincar_verdict(MountainCarStats(-50.0, -80.0, "crossover")).reproduced is True
    # r₁ not strictly ahead early
    assert mountaincar_verdict(MountainCarStats(-80.0, -80.0, "crossover")).reproduced is False
    # r₀ never overtakes for good
    v = mountaincar_verdict(MountainCarStats(-50.0, -80.0, "never"))
    assert v.reproduced is False
    assert v.checks == {"r1_early": True, "r0_overtakes": False}


# --- irl-pitch (Fig 3.5) --------------------------------------------------------------------


def _pitch(
    r1_small: tuple[float, float, float],
    r1_large: tuple[float, float, float],
    *,
    single: bool = False,
) -> bool | None:
    r0 = (0.0, -1.0, 1.0)
    return pitch_verdict(
        PitchStats(
            r1_small=r1_small, r0_small=r0, r1_large=r1_large, r0_large=r0, single_budget=single
        )
    ).reproduced


def test_pitch_r1_ahead() -> None:
    assert r1_ahead((2.0, 1.5, 2.5), (0.0, -1.0, 1.0)) == (True, True)
    assert r1_ahead((0.5, -0.5, 1.5), (0.0, -1.0, 1.0)) == (True, False)  # intervals overlap
    assert r1_ahead((-0.5, -1.5, 0.5), (0.0, -1.0, 1.0)) == (False, False)


def test_pitch_verdict_cases() -> None:
    clearly, overlapping, behind = (5.0, 2.0, 8.0), (0.5, -0.5, 1.5), (-5.0, -8.0, -2.0)
    assert _pitch(clearly, behind) is True
    assert _pitch(clearly, (0.0, -1.0, 1.0)) is True  # equal means: r₁ not above at large M
    assert _pitch(behind, behind) is False  # r₁ behind at the small budget
    assert _pitch(clearly, clearly) is False  # r₁ still clearly ahead at the large budget
    # means on the claim's side with overlapping intervals: no verdict
    assert _pitch(overlapping, behind) is None
    assert _pitch(clearly, overlapping) is None


def test_pitch_single_budget_ignores_the_large_one() -> None:
    clearly, overlapping = (5.0, 2.0, 8.0), (0.5, -0.5, 1.5)
    assert _pitch(clearly, clearly, single=True) is True
    assert _pitch(overlapping, overlapping, single=True) is None


# --- irl-sample-efficiency (Fig 3.3) --------------------------------------------------------


def test_sample_efficiency_verdict() -> None:
    def v(n: int, irl: float, real: tuple[float, ...]) -> bool | None:
        return sample_efficiency_verdict(SampleEfficiencyStats(n, 10, irl, real)).reproduced

    assert v(5, 100.0, (200.0, 300.0, math.inf)) is True  # half the runs is enough
    assert v(4, 100.0, (200.0, 300.0, 400.0)) is False  # fewer than half reach
    assert v(10, 100.0, (200.0, 100.0, 400.0)) is False  # not faster at H = 6 (tie)
    assert v(10, math.inf, (math.inf,)) is False  # neither reaches: not faster


# --- irl-vs-real (Fig 3.2) ------------------------------------------------------------------


def _vs_real(**kw: object) -> Verdict:
    base: dict[str, object] = {
        "same_irl_recovers": True,
        "same_real_recovers": True,
        "same_irl_median_samples": 1e3,
        "same_real_median_samples": 1e5,
        "perturbed_real_recovers": True,
        "perturbed_irl_recovers": False,
        "perturbed_irl_early_return": -1.0,
        "perturbed_real_early_return": -5.0,
        "perturbed_crossover_kind": "crossover",
    }
    base.update(kw)
    return irl_vs_real_verdict(IRLvsRealStats(**base))  # type: ignore[arg-type]


def test_irl_vs_real_verdict() -> None:
    v = _vs_real()
    assert v.reproduced is True
    assert v.checks["irl_biased"] is True
    # the IRL reward's bias is reported, not required
    assert _vs_real(perturbed_irl_recovers=True).reproduced is True
    for kw in (
        {"same_real_recovers": False},
        {"same_irl_median_samples": 1e5},  # equal: not fewer
        {"perturbed_real_recovers": False},
        {"perturbed_irl_early_return": -5.0},  # equal: not better early
        {"perturbed_crossover_kind": "never"},
    ):
        assert _vs_real(**kw).reproduced is False, kw


# --- irl-baselines (issue 9) ----------------------------------------------------------------


def _cmp(sa: float, **baselines: tuple[float, float]) -> tuple[str, float, str, bool | None]:
    v = comparison_verdict(
        ComparisonStats(sample_aware_median_samples=sa, baselines=dict(baselines))
    )
    assert v.reproduced is None
    return v.best_baseline, v.ratio, v.label, v.aim_met


def test_comparison_verdict_picks_the_best_baseline() -> None:
    # fewest samples wins; ties broken by the smaller final gap
    assert _cmp(100.0, bc=(600.0, 0.1), maxent=(500.0, 0.5), gail=(500.0, 0.2))[:3] == (
        "gail",
        5.0,
        "sample-aware IRL wins",
    )


def test_comparison_verdict_cases() -> None:
    inf = math.inf
    assert _cmp(100.0, bc=(500.0, 0.0))[1:] == (5.0, "sample-aware IRL wins", True)
    assert _cmp(100.0, bc=(499.0, 0.0))[3] is False  # below the 5x aim
    assert _cmp(100.0, bc=(100.0, 0.0))[1:3] == (1.0, "tie")
    assert _cmp(100.0, bc=(50.0, 0.0))[1:3] == (0.5, "the baseline wins")
    assert _cmp(inf, bc=(50.0, 0.0))[1:] == (0.0, "the baseline wins", False)
    assert _cmp(100.0, bc=(inf, 0.0))[1:] == (
        inf,
        "sample-aware IRL wins (the baseline never reaches)",
        True,
    )
    _, ratio, label, met = _cmp(inf, bc=(inf, 0.0))
    assert math.isnan(ratio) and label == "neither reaches" and met is None
    assert _cmp(0.0, bc=(10.0, 0.0))[1] == inf  # zero samples for sample-aware IRL
    assert _cmp(0.0, bc=(0.0, 0.0))[1:3] == (1.0, "tie")


def test_baselines_verdict_aim() -> None:
    win = comparison_verdict(ComparisonStats(100.0, {"bc": (1000.0, 0.0)}))
    lose = comparison_verdict(ComparisonStats(100.0, {"bc": (200.0, 0.0)}))
    none = comparison_verdict(ComparisonStats(math.inf, {"bc": (math.inf, 0.0)}))
    v = baselines_verdict(BaselinesStats({"lqg": win, "pitch": lose, "mc": none}))
    assert v.reproduced is None
    assert v.aim_met is True
    assert v.checks == {"lqg": True, "pitch": False, "mc": False}
    v = baselines_verdict(BaselinesStats({"pitch": lose}))
    assert v.aim_met is False


# --- tl-mappings (issue 8) ------------------------------------------------------------------


def test_mappings_verdict_chooses_on_random_exploration_not_on_the_box() -> None:
    stats = MappingsStats(
        target_only_box={100: 1.0, 200: 1.0},
        pool_random={100: {"a": 0.1, "b": 0.2}, 200: {"a": 0.3, "b": 0.2}},
        pool_box={100: {"a": 0.5, "b": 0.1}, 200: {"a": 0.2, "b": 0.9}},
    )
    v = mappings_verdict(stats)
    assert v.reproduced is None
    assert dict(v.chosen) == {100: "a", 200: "b"}
    assert dict(v.oracle) == {100: "b", 200: "a"}
    assert dict(v.aim_met_per_size) == {100: True, 200: False}  # 0.5 <= 0.5x; 0.9 > 0.5x
    assert dict(v.oracle_aim_met_per_size) == {100: True, 200: True}
    assert v.aim_met is False
    assert v.checks["beats_target_only"] is True


def test_mappings_verdict_no_gain() -> None:
    stats = MappingsStats(
        target_only_box={100: 1.0}, pool_random={100: {"a": 0.1}}, pool_box={100: {"a": 1.0}}
    )
    v = mappings_verdict(stats)
    assert v.checks["beats_target_only"] is False  # equal is not below
    assert v.aim_met is False


# --- tl-prediction (Fig 4.3) ----------------------------------------------------------------

_MODELS = ("T_300", "T_5000", "T_pend", "T_cp", "T_multi")


def _prediction(**med: float) -> tuple[bool | None, dict[str, bool], str, str]:
    medians = {"T_300": 1.0, "T_5000": 0.1, "T_pend": 0.5, "T_cp": 0.4, "T_multi": 0.2}
    medians.update(med)
    v = prediction_verdict(
        PredictionStats(
            median_error=medians,
            models=_MODELS,
            mixed=("T_pend", "T_cp", "T_multi"),
            transfer=("T_pend", "T_cp", "T_multi"),
            small_target="T_300",
            large_target="T_5000",
        )
    )
    return v.reproduced, dict(v.checks), v.best_transfer, v.best_model


def test_prediction_verdict() -> None:
    reproduced, checks, best_transfer, best_model = _prediction()
    assert reproduced is True
    assert (best_transfer, best_model) == ("T_multi", "T_5000")
    assert _prediction(T_pend=1.0)[0] is False  # a mixed model not below T_300 (equal)
    reproduced, checks, best_transfer, _ = _prediction(T_cp=0.15)
    assert reproduced is False and best_transfer == "T_cp"
    assert checks["multi_best_transfer"] is False
    reproduced, checks, _, best_model = _prediction(T_multi=0.05)
    assert reproduced is False and best_model == "T_multi"
    assert checks == {
        "mixed_below_target_only": True,
        "multi_best_transfer": True,
        "large_target_best": False,
    }


def test_prediction_without_multi_source_model() -> None:
    v = prediction_verdict(
        PredictionStats(
            median_error={"T_300": 1.0, "T_5000": 0.1, "T_pend": 0.5},
            models=("T_300", "T_5000", "T_pend"),
            mixed=("T_pend",),
            transfer=("T_pend",),
            small_target="T_300",
            large_target="T_5000",
        )
    )
    assert v.reproduced is False
    assert v.checks["multi_best_transfer"] is False


# --- tl-synthetic-budget (Fig 4.4) ----------------------------------------------------------


def _synthetic(
    *curves: list[float], budgets: tuple[float, ...] = (0.0, 100.0, 1000.0)
) -> tuple[bool | None, dict[str, bool], dict[str, bool]]:
    v = synthetic_budget_verdict(
        SyntheticBudgetStats(
            budgets=np.asarray(budgets),
            mean_error={f"s{i}": np.asarray(c) for i, c in enumerate(curves)},
        )
    )
    return v.reproduced, dict(v.helps), dict(v.early)


def test_synthetic_budget_verdict() -> None:
    assert _synthetic([1.0, 0.4, 0.3], [2.0, 1.0, 0.9])[0] is True
    # the gain comes late: 1.0 → 0.9 is less than half of the drop to 0.3
    reproduced, helps, early = _synthetic([1.0, 0.9, 0.3])
    assert (reproduced, helps, early) == (False, {"s0": True}, {"s0": False})
    # exactly half of the drop counts as early
    assert _synthetic([1.0, 0.6, 0.2])[2] == {"s0": True}
    # a later budget not below S = 0 does not help
    assert _synthetic([1.0, 0.4, 1.0])[1] == {"s0": False}
    # no S = 0 baseline: transfer cannot be shown to help
    assert _synthetic([1.0, 0.4, 0.3], budgets=(10.0, 100.0, 1000.0))[0] is False
    # no settings at all, and a single budget: not reproduced
    assert _synthetic()[0] is False
    assert _synthetic([1.0], budgets=(0.0,))[0] is False


# --- tl-target-budget (Fig 4.5) -------------------------------------------------------------


def _target(
    *curves: list[float], sizes: tuple[float, ...] = (100.0, 300.0, 1000.0, 3000.0)
) -> tuple[bool | None, dict[str, bool]]:
    v = target_budget_verdict(
        TargetBudgetStats(
            target_sizes=np.asarray(sizes),
            mean_error={f"c{i}": np.asarray(c) for i, c in enumerate(curves)},
        )
    )
    return v.reproduced, dict(v.decreasing)


def test_target_budget_verdict() -> None:
    assert _target([1.0, 0.5, 0.3, 0.2], [2.0, 1.5, 1.0, 0.5]) == (
        True,
        {"c0": True, "c1": True},
    )
    # last below first but not monotone enough (Spearman ρ = 0, then ρ = -0.4; need <= -0.8)
    assert _target([1.0, 0.5, 1.2, 0.9]) == (False, {"c0": False})
    assert _target([1.0, 0.5, 0.3, 0.6]) == (False, {"c0": False})
    # one curve not decreasing spoils the verdict
    assert _target([1.0, 0.5, 0.3, 0.2], [1.0, 1.1, 1.2, 1.3])[0] is False
    # with two sizes only the endpoints decide
    assert _target([1.0, 0.5], sizes=(100.0, 1000.0)) == (True, {"c0": True})
    assert _target([1.0, 1.0], sizes=(100.0, 1000.0))[0] is False
    assert _target()[0] is False


# --- tl-physics-shift (issue 17) -------------------------------------------------------------


def _shift(
    transfer: list[tuple[float, float | None, float | None]],
    only: list[tuple[float, float | None, float | None]],
    *,
    sizes: tuple[int, ...] = (50, 200, 300),
    control: dict[str, dict[str, float]] | None = None,
) -> PhysicsShiftVerdict:
    return physics_shift_verdict(
        PhysicsShiftStats(
            target_sizes=sizes,
            box_error={
                "g14": {"tr": transfer, "other tr": [(9.0, 8.0, 10.0)] * len(sizes), "only": only}
            },
            transfer_models=("tr", "other tr"),
            target_only_models=("only",),
            control_return=control or {},
        )
    )


def test_physics_shift_verdict_halves_at_some_small_budget() -> None:
    # at L = 200: 0.4 <= 0.5 x 1.0 and [0.3, 0.45] lies below [0.9, 1.1]
    v = _shift(
        [(0.8, 0.7, 0.9), (0.4, 0.3, 0.45), (0.1, 0.05, 0.15)],
        [(1.0, 0.9, 1.1), (1.0, 0.9, 1.1), (1.0, 0.9, 1.1)],
    )
    assert v.reproduced is None and v.aim_met is True
    assert v.halves == {"g14": True} and v.halves_at == {"g14": [200]}
    assert v.best["g14"][200] == ("tr", "only", 0.4)
    assert v.checks == {"every_shift_halved": True}


def test_physics_shift_verdict_needs_the_ratio_separated_cis_and_l_at_most_200() -> None:
    only = [(1.0, 0.9, 1.1)] * 3
    # ratio 0.6 everywhere up to L = 200; halving only at L = 300 does not count
    v = _shift([(0.6, 0.55, 0.65), (0.6, 0.55, 0.65), (0.1, 0.05, 0.15)], only)
    assert v.aim_met is False and v.halves == {"g14": False}
    # ratio 0.5 but overlapping intervals
    assert _shift([(0.5, 0.2, 0.95)] * 3, only).aim_met is False
    # one seed: no interval, never separated
    assert _shift([(0.1, None, None)] * 3, [(1.0, None, None)] * 3).aim_met is False


def test_physics_shift_control_line() -> None:
    good = [(0.4, 0.3, 0.45)] * 3
    only = [(1.0, 0.9, 1.1)] * 3
    near = _shift(good, only, control={"g14": {"transfer": -165.0, "ceiling": -150.0}})
    assert near.control_within == {"g14": True} and near.checks["control_within_10pct"]
    far = _shift(good, only, control={"g14": {"transfer": -170.0, "ceiling": -150.0}})
    assert far.control_within == {"g14": False} and not far.checks["control_within_10pct"]
    assert far.aim_met is True  # the control line is reported, it does not decide the aim


@pytest.mark.parametrize(
    "verdict",
    [
        Verdict(reproduced=True, reason="x"),
        Verdict(reproduced=None, reason="x", aim_met=False),
    ],
)
def test_verdict_is_frozen(verdict: Verdict) -> None:
    with pytest.raises(AttributeError):
        verdict.reproduced = False  # type: ignore[misc]


def test_comparison_verdict_decides_seed_by_seed_when_paired() -> None:
    from frugalrl.experiments.irl_baselines import paired_counts

    inf = math.inf
    # BC reaches at 0 samples in 6 of 10 seeds, never in 4; the arm needs 500 in every seed.
    bc = [0.0] * 6 + [inf] * 4
    arm = [500.0] * 10
    counts = paired_counts(arm, bc)
    assert counts == (4, 0, 6)
    v = comparison_verdict(ComparisonStats(500.0, {"bc": (0.0, 0.0)}, paired={"bc": counts}))
    assert v.label == "the baseline wins (fewer samples in 4/10 seeds, more in 6/10)"
    assert v.paired == (4, 0, 6) and v.aim_met is False
    # the same seeds with BC's median at inf (3 of 10 reaching): the medians would say the
    # arm wins by an infinite ratio, the paired count says it wins in 7/10 seeds
    bc3 = [0.0] * 3 + [inf] * 7
    v = comparison_verdict(
        ComparisonStats(500.0, {"bc": (inf, 0.0)}, paired={"bc": paired_counts(arm, bc3)})
    )
    assert v.label.startswith("sample-aware IRL wins (fewer samples in 7/10 seeds")
    assert v.aim_met is True
    tie = comparison_verdict(ComparisonStats(10.0, {"bc": (10.0, 0.0)}, paired={"bc": (2, 1, 2)}))
    assert tie.label.startswith("tie") and tie.aim_met is False
