"""Fingerprint every experiment's ``--quick`` results, to show a refactor changes no behaviour.

Runs each registered experiment's quick preset serially into a temporary folder and prints one
sha256 per experiment over its unit results and its ``results.json``, with run-time figures
left out (``wall_seconds``, ``wall_s``, ``provenance``, every key naming ``seconds`` or a time
in ms such as ``plan_ms_median``,
and the summary's prose, which quotes them). Run it before and after a change and compare:

    python benchmarks/quick_fingerprint.py --json before.json
    ... change the code ...
    python benchmarks/quick_fingerprint.py --compare before.json

``--only NAME`` (repeatable) runs a subset. Exit status 1 when ``--compare`` finds a difference.
``--prose DIR`` also writes each experiment's rendered text (measured prose, notes, key numbers,
tables) to ``DIR/NAME.txt`` with run times masked, so a change to the rendering can be diffed.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import re
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from frugalrl.experiments import get_experiment, list_experiments
from frugalrl.experiments.config import resolve_config
from frugalrl.runner import run_experiment

_DROPPED = {"wall_seconds", "wall_s", "provenance", "seconds", "measured", "notes", "summary"}
_DROPPED_ARRAYS = {"wall", "seconds", "wall_seconds"}
"""Unit arrays of run times (irl-baselines stores each method's wall time as ``wall``)."""


def _clean(value: Any) -> Any:
    """``value`` without run-time figures; floats rounded to 12 significant digits."""
    if isinstance(value, dict):
        return {
            k: _clean(v)
            for k, v in sorted(value.items())
            if k not in _DROPPED
            and "seconds" not in str(k)
            and not str(k).endswith("_ms")
            and "_ms_" not in str(k)
        }
    if isinstance(value, list):
        return [_clean(v) for v in value]
    if isinstance(value, float):
        return float(f"{value:.12g}")
    return value


_TIMES = re.compile(
    r"\d[\d.,\u202f ]*\s?(?:s|ms|min|h)\b|\d+(?:\.\d+)? ?(?:CPU-)?(?:seconds|hours)"
)


def _csv_without_times(path: Path) -> str:
    """The table at ``path`` with its run-time columns (``wall_s``, ``plan_ms_…``, ``…seconds``)
    blanked."""
    rows = list(csv.reader(io.StringIO(path.read_text(encoding="utf-8"))))
    if not rows:
        return ""
    timed = [i for i, h in enumerate(rows[0]) if re.search(r"wall|seconds|(^|_)ms(_|$)", h)]
    for row in rows[1:]:
        for i in timed:
            if i < len(row):
                row[i] = "<time>"
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerows(rows)
    return buffer.getvalue()


def rendered_text(out: Path) -> str:
    """The run's rendered text (measured, notes, key numbers, tables) with run times masked."""
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    parts = [str(results.get(k, "")) for k in ("measured", "notes")]
    parts.append(json.dumps(_clean(results.get("key_numbers", {})), sort_keys=True, indent=1))
    parts += [f"{p.name}\n{_csv_without_times(p)}" for p in sorted(out.glob("*.csv"))]
    return _TIMES.sub("<time>", "\n\n".join(parts)) + "\n"


def fingerprint(name: str, root: Path, prose: Path | None = None) -> str:
    """sha256 of the cleaned unit results and results.json of ``name``'s quick preset."""
    exp = get_experiment(name)
    out = root / name
    run_experiment(
        name,
        resolve_config(exp.config_cls, preset=exp.quick),
        out,
        seeds=list(range(exp.quick_seeds)),
        backend="serial",
        progress=False,
        preset="quick",
    )
    digest = hashlib.sha256()
    for unit in sorted((out / "units").glob("*.json")):
        doc = json.loads(unit.read_text(encoding="utf-8"))
        digest.update(json.dumps(_clean(doc["result"]), sort_keys=True).encode())
        with np.load(unit.with_suffix(".npz"), allow_pickle=False) as arrays:
            for key in sorted(arrays.files):
                if key not in _DROPPED_ARRAYS:
                    digest.update(key.encode() + np.ascontiguousarray(arrays[key]).tobytes())
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    digest.update(json.dumps(_clean(results), sort_keys=True).encode())
    if prose is not None:
        prose.mkdir(parents=True, exist_ok=True)
        (prose / f"{name}.txt").write_text(rendered_text(out), encoding="utf-8")
    return digest.hexdigest()[:16]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", action="append", default=None, help="experiment name")
    parser.add_argument("--json", type=Path, default=None, help="write the fingerprints here")
    parser.add_argument("--prose", type=Path, default=None, help="write rendered text here")
    parser.add_argument("--compare", type=Path, default=None, help="compare with this file")
    args = parser.parse_args()
    names = args.only or [e.name for e in list_experiments()]
    prints: dict[str, str] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for name in names:
            start = time.perf_counter()
            prints[name] = fingerprint(name, Path(tmp), args.prose)
            print(f"{name:<24} {prints[name]}  ({time.perf_counter() - start:.1f} s)", flush=True)
    if args.json is not None:
        args.json.write_text(json.dumps(prints, indent=2) + "\n", encoding="utf-8")
    if args.compare is not None:
        before = json.loads(args.compare.read_text(encoding="utf-8"))
        differ = [n for n in prints if before.get(n) != prints[n]]
        print("identical" if not differ else f"DIFFERENT: {', '.join(differ)}")
        return 1 if differ else 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
