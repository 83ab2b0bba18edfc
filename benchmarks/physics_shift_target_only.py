"""The target-only classes that ``tl-physics-shift``'s default run does not fit, on exactly its
rows (issue 17: "every target-only class").

    python benchmarks/physics_shift_target_only.py [--shifts g11,g14,m1.3,ip-pole3,mc-power]
        [--seeds 0,1,2,3,4] [--out results/transfer/physics_shift_target_only.jsonl]

For each (shift, seed) of the recorded run (``results/tl-physics-shift/results.json``, the
experiment's defaults), ``target_only_extra_errors`` of
:mod:`frugalrl.experiments.transfer_physics_shift` fits a linear + residual MLP and a bootstrap
ensemble of five Δs MLPs on the first L rows of the unit's own random-exploration pool, at
every L, and scores them on the unit's own three test sets (the same rows as the record: every
draw has its own derived seed). One JSON line per (shift, seed) is appended to ``--out``; pairs
already there are skipped (resumable). Then a table: per shift and L, the mean uniform-box error
over seeds of each extra class [95 % bootstrap CI], the recorded best target-only and best
transfer model, the ratio best transfer / best target-only with the extra classes counted
as target-only candidates, and whether the two models' CIs are separated.
``ip-pole3`` needs the ``[mujoco]`` extra.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

from frugalrl.evaluation.stats import seed_ci
from frugalrl.experiments.config import config_hash
from frugalrl.experiments.transfer_physics_shift import (
    TARGET_ONLY,
    TARGET_ONLY_EXTRA,
    TEST_SETS,
    PhysicsShiftConfig,
    target_only_extra_errors,
)

REPO = Path(__file__).resolve().parents[1]
RECORD = REPO / "results" / "tl-physics-shift" / "results.json"
OUT = REPO / "results" / "transfer" / "physics_shift_target_only.jsonl"


def recorded_run(config: PhysicsShiftConfig) -> tuple[dict[str, Any], str]:
    """The recorded run's ``results.json`` and the config hash of ``config``; exits when the
    record was not made at that config (its rows would not be the ones measured here)."""
    digest = config_hash(config)
    record: dict[str, Any] = json.loads(RECORD.read_text(encoding="utf-8"))
    if record["provenance"]["config_hash"] != digest:
        raise SystemExit(
            f"the recorded run's config hash {record['provenance']['config_hash']} is not the "
            f"defaults' {digest}: re-record tl-physics-shift first"
        )
    return record, digest


def lines(path: Path, digest: str) -> list[dict[str, Any]]:
    """The JSON lines of ``path`` measured at config hash ``digest`` (none if no file)."""
    if not path.is_file():
        return []
    rows = [json.loads(t) for t in path.read_text(encoding="utf-8").splitlines() if t.strip()]
    return [r for r in rows if r["config_hash"] == digest]


def append_line(path: Path, row: dict[str, Any]) -> None:
    """Append ``row`` to the JSON-lines file ``path`` (made with its folder if missing)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("a", encoding="utf-8") as f:
        f.write(json.dumps(row) + "\n")


def ci_cell(values: Any) -> str:
    """``mean [low, high]`` of one value per seed (:func:`seed_ci`; one seed: its value)."""
    mean, low, high = seed_ci(values)
    lo, hi = (mean if b is None else b for b in (low, high))
    return f"{mean:.3g} [{lo:.3g}, {hi:.3g}]"


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--shifts", default="g11,g14,m1.3,ip-pole3,mc-power")
    p.add_argument("--seeds", default="0,1,2,3,4")
    p.add_argument("--out", type=Path, default=OUT)
    a = p.parse_args()
    torch.set_num_threads(1)
    config = PhysicsShiftConfig()
    record, digest = recorded_run(config)
    shifts = a.shifts.split(",")
    seeds = [int(s) for s in a.seeds.split(",")]
    done = {(r["shift"], int(r["seed"])): r for r in lines(a.out, digest)}
    for shift in shifts:
        for seed in seeds:
            if (shift, seed) in done:
                continue
            t0 = time.perf_counter()
            errors = target_only_extra_errors(config, shift, seed)
            row = {
                "shift": shift,
                "seed": seed,
                "config_hash": digest,
                "target_sizes": list(config.target_sizes),
                "models": list(TARGET_ONLY_EXTRA),
                "test_sets": list(TEST_SETS),
                "errors": errors.tolist(),
                "seconds": round(time.perf_counter() - t0, 1),
            }
            append_line(a.out, row)
            done[(shift, seed)] = row
            print(f"{shift} seed {seed}: {row['seconds']} s", flush=True)
    _table(record["results"], done, shifts, seeds, list(config.target_sizes))


def _table(
    recorded: dict[str, Any],
    done: dict[tuple[str, int], dict[str, Any]],
    shifts: list[str],
    seeds: list[int],
    sizes: list[int],
) -> None:
    box = TEST_SETS.index("uniform_box")
    print(
        "| pair | L | "
        + " | ".join(TARGET_ONLY_EXTRA)
        + " | recorded best target-only | recorded best transfer | ratio (all target-only)"
        + " | CIs separated |"
    )
    print("|" + "---|" * (6 + len(TARGET_ONLY_EXTRA)))
    for shift in shifts:
        rows = [done[(shift, s)] for s in seeds if (shift, s) in done]
        if not rows:
            continue
        err = np.asarray([r["errors"] for r in rows])  # seeds × models × sizes × tests
        rec = recorded["box_error"][shift]  # model → per L [mean, low, high]
        for j, L in enumerate(sizes):
            cells = []
            target = {m: tuple(rec[m][j]) for m in TARGET_ONLY}
            for i, lab in enumerate(TARGET_ONLY_EXTRA):
                mean, low, high = seed_ci(err[:, i, j, box])
                lo, hi = (mean if b is None else b for b in (low, high))
                target[lab] = (mean, lo, hi)
                cells.append(ci_cell(err[:, i, j, box]))
            tname = min(TARGET_ONLY, key=lambda m: target[m][0])
            best = min(target, key=lambda m: target[m][0])
            transfer = {m: v[j] for m, v in rec.items() if m not in TARGET_ONLY}
            xname = min(transfer, key=lambda m: transfer[m][0])
            cells += [
                f"{tname} {target[tname][0]:.3g}",
                f"{xname} {transfer[xname][0]:.3g}",
                f"{transfer[xname][0] / target[best][0]:.3g}",
                "yes" if transfer[xname][2] < target[best][1] else "no",
            ]
            print(f"| {shift} | {L} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
