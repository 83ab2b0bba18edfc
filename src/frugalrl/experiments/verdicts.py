"""The verdict of an experiment: the rule that sets its measured numbers beside the thesis's claim.

Each experiment module summarizes its unit results into a small frozen dataclass of the statistics
its rule uses (e.g. :class:`~frugalrl.experiments.transfer_control.ControlStats`) and passes them to
a pure, documented verdict function (e.g.
:func:`~frugalrl.experiments.transfer_control.control_verdict`) that returns a :class:`Verdict`.
Each module's :class:`~frugalrl.experiments.base.Aggregation` runs the three steps in order
(``summarize`` → ``decide`` → ``render``); the rendering (figures, tables, prose) decides nothing,
and only the verdict function decides, so the rule can be read and tested on tiny hand-made
statistics.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

__all__ = ["Verdict"]


@dataclass(frozen=True)
class Verdict:
    """What a verdict function decides."""

    reproduced: bool | None
    """Whether the measured numbers meet the thesis's claim; ``None`` when the rule gives no
    verdict (e.g. overlapping confidence intervals, a failed reference, or no yes/no claim).
    Becomes :attr:`~frugalrl.experiments.base.Outcome.reproduced`."""
    reason: str
    """One short sentence: why the rule decided so."""
    checks: Mapping[str, bool] = field(default_factory=dict)
    """The named sub-conditions the rule combined (e.g. ``{"small_target_fails": True}``), so the
    rendering can report them without deciding anything itself."""
    aim_met: bool | None = None
    """For an outcome that is not a thesis yes/no claim (``reproduced`` None), whether the
    project's own aim is met (e.g. issue 9's ≥ 5× advantage of sample-aware IRL, issue 8's
    ≤ 0.5× error of a mapping); None when there is no such aim or it is not decidable. Not the
    runner's ``claim_met`` key of ``results.json``, which is ``reproduced`` kept in a quick run."""
