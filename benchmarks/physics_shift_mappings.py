"""The library's other mappings as the prior on ``tl-physics-shift``'s cross-domain pair, on
exactly its rows (issue 17: every method, judged beside the thesis's GAAN).

    python benchmarks/physics_shift_mappings.py [--seeds 0,1,2,3,4] [--sizes 50,200]
        [--kinds structured,gw] [--out results/transfer/physics_shift_mappings.jsonl]

For each seed of the recorded run (``results/tl-physics-shift/results.json``, the experiment's
defaults) and the cross-domain pair ``mc-power`` (Pendulum → Mountain Car with power 0.0025),
``mapping_prior_errors`` of :mod:`frugalrl.experiments.transfer_physics_shift` maps the unit's
own 10 000 source rows into the target with the dynamics-consistent affine map (``structured``)
and the Gromov–Wasserstein correspondence (``gw``), each fitted on the first L rows of the
unit's target pool, fits a Δs MLP on the mapped rows and scores it alone and corrected by the L
rows (linear, MLP residual) on the unit's own three test sets. One JSON line per seed is
appended to ``--out``; seeds already there are skipped (resumable). Then a table of the mean
uniform-box error over seeds [95 % bootstrap CI] beside the recorded GAAN versions, linear LS
and the target-only linear + residual of ``physics_shift_target_only.py`` (when its lines exist).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from physics_shift_target_only import append_line, ci_cell, lines, recorded_run

from frugalrl.experiments.transfer_physics_shift import (
    MAPPING_PRIORS,
    PRIOR_MODELS,
    TARGET_ONLY_EXTRA,
    TEST_SETS,
    PhysicsShiftConfig,
    mapping_prior_errors,
)

REPO = Path(__file__).resolve().parents[1]
EXTRA = REPO / "results" / "transfer" / "physics_shift_target_only.jsonl"
OUT = REPO / "results" / "transfer" / "physics_shift_mappings.jsonl"
SHIFT = "mc-power"
GAAN = {
    PRIOR_MODELS[0]: "GAAN-mapped source model alone",
    PRIOR_MODELS[1]: "GAAN mapping + linear correction",
    PRIOR_MODELS[2]: "GAAN mapping + MLP correction",
}
"""The recorded GAAN model of each :data:`PRIOR_MODELS` entry."""


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", default="0,1,2,3,4")
    p.add_argument("--sizes", default="50,200")
    p.add_argument("--kinds", default=",".join(MAPPING_PRIORS))
    p.add_argument("--out", type=Path, default=OUT)
    a = p.parse_args()
    torch.set_num_threads(1)
    config = PhysicsShiftConfig()
    record, digest = recorded_run(config)
    sizes = [int(x) for x in a.sizes.split(",")]
    kinds = a.kinds.split(",")
    done = {
        int(r["seed"]): r
        for r in lines(a.out, digest)
        if r["sizes"] == sizes and r["kinds"] == kinds
    }
    for seed in (int(s) for s in a.seeds.split(",")):
        if seed in done:
            continue
        t0 = time.perf_counter()
        errors = mapping_prior_errors(config, SHIFT, seed, kinds, sizes)
        row = {
            "shift": SHIFT,
            "seed": seed,
            "config_hash": digest,
            "sizes": sizes,
            "kinds": kinds,
            "test_sets": list(TEST_SETS),
            "errors": {k: v.tolist() for k, v in errors.items()},
            "seconds": round(time.perf_counter() - t0, 1),
        }
        append_line(a.out, row)
        done[seed] = row
        print(f"{SHIFT} seed {seed}: {row['seconds']} s", flush=True)
    _table(record["results"], list(done.values()), kinds, sizes, list(config.target_sizes), digest)


def _table(
    recorded: dict[str, Any],
    rows: list[dict[str, Any]],
    kinds: list[str],
    sizes: list[int],
    all_sizes: list[int],
    digest: str,
) -> None:
    if not rows:
        return
    box = TEST_SETS.index("uniform_box")
    rec = recorded["box_error"][SHIFT]  # model → per L [mean, low, high]
    extra = [r for r in lines(EXTRA, digest) if r["shift"] == SHIFT]
    residual = TARGET_ONLY_EXTRA.index("linear + residual MLP (target)")
    print(f"{SHIFT}, uniform-box error, mean over {len(rows)} seeds [95 % bootstrap CI]")
    print("| L | model | " + " | ".join(["GAAN (recorded)", *kinds]) + " |")
    print("|---|---|" + "---|" * (1 + len(kinds)))
    for j, L in enumerate(sizes):
        jj = all_sizes.index(L)
        for m in PRIOR_MODELS:
            g = rec[GAAN[m]][jj]
            cells = [f"{g[0]:.3g} [{g[1]:.3g}, {g[2]:.3g}]"]
            cells += [
                ci_cell(np.asarray([r["errors"][f"{k} {m}"][j][box] for r in rows])) for k in kinds
            ]
            print(f"| {L} | {m} | " + " | ".join(cells) + " |")
        lin = rec["linear LS"][jj]
        print(f"| {L} | linear LS (target only, recorded) | {lin[0]:.3g} |")
        if extra:
            vals = np.asarray([r["errors"][residual][jj][box] for r in extra])
            print(f"| {L} | linear + residual MLP (target only) | {ci_cell(vals)} |")


if __name__ == "__main__":
    main()
