"""The reproduction record: one committed entry per registered experiment (issue 11).

The record lives in the repository, not in a run folder: ``results/records.json`` holds one
:class:`RecordEntry` per experiment, ``results/<name>/`` the key figure and a compact copy of the
run's ``results.json``, and ``docs/reproduction.md`` is rendered from the JSON. An entry is
*current* when its config hash equals the hash of the experiment's current default config; an
entry that no longer matches (or an experiment never run at full size) must say why it is stale,
and :func:`check_records` (run by the test suite) lists every experiment that does neither.

``frugalrl record RUN_DIR`` adds a finished run; ``frugalrl record --stale NAME --why TEXT``
marks an experiment as stale; ``frugalrl record --render`` rewrites the markdown.

Only generated numbers enter the record (issue 20): the wall time and the unit compute time come
from the run's own ``manifest.json``, where the runner sums the wall time over the run's sessions
(a ``--resume`` that only re-aggregates keeps the original run's time). ``wall_source`` says where
an entry's wall time came from. A run folder from before issue 20, whose manifest holds no
session timing, gives its ``results.json`` wall time: that run's last session only, labelled so.
"""

from __future__ import annotations

import json
import os
import platform
import shutil
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

from frugalrl._io import atomic_write_json, atomic_write_text, read_json, to_jsonable
from frugalrl._prose import markdown_prose
from frugalrl.errors import ConfigError, DataFormatError
from frugalrl.experiments.base import get_experiment, list_experiments
from frugalrl.experiments.config import config_hash

__all__ = [
    "DOC_FILE",
    "RECORD_FILE",
    "WALL_FROM_MANIFEST",
    "WALL_FROM_RESULTS",
    "RecordEntry",
    "add_run",
    "check_records",
    "default_config_hash",
    "entry_from_run",
    "load_records",
    "mark_stale",
    "render_markdown",
    "save_records",
]

RECORD_FILE = Path("results") / "records.json"
"""Where the record lives, relative to the repository root."""
DOC_FILE = Path("docs") / "reproduction.md"
"""The rendered record, relative to the repository root."""
_FORMAT = "frugalrl-reproduction-record"
_VERSION = 1
_MAX_RESULTS_BYTES = 400_000
"""A run's ``results.json`` larger than this is stored without its bulky ``results`` field."""
_MAX_FIGURE_BYTES = 600_000

Status = Literal["measured", "stale"]

WALL_FROM_MANIFEST = "manifest"
"""``wall_source`` of a wall time read from the run's ``manifest.json``."""
WALL_FROM_RESULTS = "results.json (a run folder from before issue 20: its last session only)"
"""``wall_source`` of a run folder whose manifest holds no timing (written before issue 20)."""


@dataclass(frozen=True)
class RecordEntry:
    """What one experiment's full-size run measured, or why there is none that is current."""

    experiment: str
    """Registered experiment name."""
    thesis_ref: str
    """Thesis figure or section it reproduces."""
    claim: str
    """The thesis's claim."""
    status: Status
    """``"measured"``: a run at the recorded config hash; ``"stale"``: see ``stale_reason``."""
    config_hash: str | None = None
    """Hash of the config the recorded run used (None if never run)."""
    measured: str = ""
    """The run's measured outcome, as its summary states it."""
    verdict: str = ""
    """reproduced / NOT reproduced / see measured outcome / indicative (quick preset)."""
    preset: str = ""
    """``full`` (the defaults), ``quick``, or ``custom`` (overrides)."""
    command: str = ""
    """The command that produced the run."""
    seeds: tuple[int, ...] = ()
    """Seeds of the run."""
    wall_seconds: float | None = None
    """Wall time of the run (summed over its sessions), when known."""
    compute_seconds: float | None = None
    """Sum of the units' own run times (CPU-seconds of work at one thread per unit)."""
    wall_source: str | None = None
    """Where ``wall_seconds`` came from: ``"manifest"`` (the run's own ``manifest.json``),
    or :data:`WALL_FROM_RESULTS` (a run folder from before issue 20: its last session only)."""
    machine: str = ""
    """Platform and core count of the machine that ran it."""
    versions: Mapping[str, str] = field(default_factory=dict)
    """frugalrl, Python and numpy versions of the run."""
    key_numbers: Mapping[str, Any] = field(default_factory=dict)
    """The run's key numbers."""
    figure: str | None = None
    """Key figure, relative to ``results/``."""
    data: str | None = None
    """Compact ``results.json`` copy, relative to ``results/``."""
    stale_reason: str | None = None
    """Why the entry is not current (required when ``status == "stale"``)."""
    recorded: str = ""
    """When the run started (ISO time from its manifest)."""

    def __post_init__(self) -> None:
        if self.status not in ("measured", "stale"):
            raise ConfigError(f"record status must be measured or stale, got {self.status!r}")
        if self.status == "stale" and not (self.stale_reason or "").strip():
            raise ConfigError(f"a stale record entry for {self.experiment} needs a reason")
        object.__setattr__(self, "seeds", tuple(int(s) for s in self.seeds))


def default_config_hash(name: str) -> str:
    """Hash of the current default config of experiment ``name``."""
    return config_hash(get_experiment(name).config_cls())


def _read_json(path: Path) -> Any:
    if not path.exists():
        raise DataFormatError(f"{path} does not exist")
    return read_json(path)


def load_records(root: str | Path = ".") -> dict[str, RecordEntry]:
    """The record under repository ``root`` (empty if there is none yet)."""
    path = Path(root) / RECORD_FILE
    if not path.exists():
        return {}
    doc = _read_json(path)
    if not isinstance(doc, dict) or doc.get("format") != _FORMAT:
        raise DataFormatError(f"{path} is not a frugalrl reproduction record")
    if doc.get("version") != _VERSION:
        raise DataFormatError(f"{path} has record version {doc.get('version')!r}, want {_VERSION}")
    entries = doc.get("entries")
    if not isinstance(entries, list):
        raise DataFormatError(f"{path}: 'entries' must be a list")
    out: dict[str, RecordEntry] = {}
    for raw in entries:
        try:
            entry = RecordEntry(**raw)
        except (TypeError, ConfigError) as exc:
            raise DataFormatError(f"{path}: bad entry {raw!r:.80} ({exc})") from None
        out[entry.experiment] = entry
    return out


def save_records(root: str | Path, records: Mapping[str, RecordEntry]) -> Path:
    """Write the record (sorted by experiment) and re-render ``docs/reproduction.md``."""
    root = Path(root)
    doc = {
        "format": _FORMAT,
        "version": _VERSION,
        "entries": [to_jsonable(asdict(records[k])) for k in sorted(records)],
    }
    path = root / RECORD_FILE
    atomic_write_json(path, doc)
    atomic_write_text(root / DOC_FILE, render_markdown(records))
    return path


def _verdict(results: Mapping[str, Any], preset: str) -> str:
    if "verdict" in results and isinstance(results["verdict"], str):
        return results["verdict"]
    if preset == "quick":
        return "indicative (quick preset)"
    reproduced = results.get("reproduced")
    if reproduced is True:
        return "reproduced"
    return "NOT reproduced" if reproduced is False else "see measured outcome"


def _preset(name: str, manifest: Mapping[str, Any], results: Mapping[str, Any]) -> str:
    for doc in (manifest, results, results.get("provenance") or {}):
        value = doc.get("preset") if isinstance(doc, Mapping) else None
        if isinstance(value, str) and value:
            return value
    return "full" if manifest.get("config_hash") == default_config_hash(name) else "custom"


def _number(doc: Any, key: str) -> float | None:
    value = doc.get(key) if isinstance(doc, Mapping) else None
    return float(value) if isinstance(value, int | float) and not isinstance(value, bool) else None


def entry_from_run(run_dir: str | Path, *, command: str = "") -> RecordEntry:
    """A :class:`RecordEntry` for the finished run in ``run_dir`` (``manifest.json``,
    ``results.json`` and the per-unit records written by the runner). The wall and compute times
    are the manifest's (``wall_seconds`` summed over the run's sessions, ``unit_seconds``); a
    run folder from before issue 20, whose manifest holds no timing, falls back on its
    ``results.json`` (the last session's wall time) and on the unit files' times."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        raise ConfigError(f"{run_dir} is not a run folder")
    manifest = _read_json(run_dir / "manifest.json")
    results = _read_json(run_dir / "results.json")
    if not isinstance(manifest, dict) or not isinstance(results, dict):
        raise DataFormatError(f"{run_dir}: manifest.json and results.json must be JSON objects")
    name = manifest.get("experiment")
    if not isinstance(name, str) or results.get("experiment") != name:
        raise DataFormatError(f"{run_dir}: manifest and results name different experiments")
    exp = get_experiment(name)
    compute = _number(manifest, "unit_seconds") or 0.0
    run_seeds = set(manifest.get("seeds") or ())
    unit_files = () if "unit_seconds" in manifest else (run_dir / "units").rglob("*.json")
    for unit_json in unit_files:
        meta = _read_json(unit_json)
        if isinstance(meta, dict):
            unit_meta = meta.get("meta") or {}
            seed = unit_meta.get("seed")
            if run_seeds and seed is not None and seed not in run_seeds:
                continue  # a unit of a larger seed set that shared the folder (--resume)
            secs = meta.get("seconds", unit_meta.get("seconds"))
            if isinstance(secs, int | float):
                compute += float(secs)
    wall_seconds = _number(manifest, "wall_seconds")
    wall_source: str | None = WALL_FROM_MANIFEST
    if wall_seconds is None:
        wall_seconds = _number(results, "wall_seconds")
        wall_source = WALL_FROM_RESULTS if wall_seconds is not None else None
    preset = _preset(name, manifest, results)

    return RecordEntry(
        experiment=name,
        thesis_ref=exp.thesis_ref,
        claim=exp.claim,
        status="measured",
        config_hash=str(manifest.get("config_hash")),
        measured=str(results.get("measured", "")),
        verdict=_verdict(results, preset),
        preset=preset,
        command=command,
        seeds=tuple(manifest.get("seeds") or ()),
        wall_seconds=wall_seconds,
        compute_seconds=round(compute, 1) if compute else None,
        wall_source=wall_source,
        machine=f"{manifest.get('platform', platform.platform())}, {os.cpu_count()} cores",
        versions={
            k: str(manifest[k]) for k in ("frugalrl_version", "python", "numpy") if k in manifest
        },
        key_numbers=dict(results.get("key_numbers") or {}),
        recorded=_first_start(manifest),
    )


def _first_start(manifest: Mapping[str, Any]) -> str:
    """When the run's first session started: a resumed run's manifest ``time`` is its last
    session's start."""
    sessions = manifest.get("sessions")
    first = sessions[0] if isinstance(sessions, list) and sessions else None
    if isinstance(first, dict) and first.get("started"):
        return str(first["started"])
    return str(manifest.get("time", ""))


def add_run(
    root: str | Path,
    run_dir: str | Path,
    *,
    command: str = "",
) -> RecordEntry:
    """Add (or replace) the entry of the run in ``run_dir``: copy its key figure and a compact
    ``results.json`` to ``results/<name>/`` and rewrite the record and its markdown. Its wall
    time is the run's own (:func:`entry_from_run`); there is no way to type one in."""
    root, run_dir = Path(root), Path(run_dir)
    entry = entry_from_run(run_dir, command=command)
    dest = root / "results" / entry.experiment
    dest.mkdir(parents=True, exist_ok=True)
    results = _read_json(run_dir / "results.json")
    figures = [f for f in results.get("figures") or [] if isinstance(f, str)]
    figure = None
    for fname in figures:
        src = (run_dir / fname).resolve()
        if src.parent != run_dir.resolve() or not src.is_file():
            continue  # only files inside the run folder
        if src.stat().st_size <= _MAX_FIGURE_BYTES:
            shutil.copyfile(src, dest / src.name)
            figure = f"{entry.experiment}/{src.name}"
            break
    # The copy names only the figure copied with it, so `frugalrl report results` finds them all.
    compact = {**results, "figures": [] if figure is None else [Path(figure).name]}
    if len(json.dumps(compact)) > _MAX_RESULTS_BYTES:
        compact.pop("results", None)
        compact["results_omitted"] = "bulky per-unit results left in the run folder"
    atomic_write_json(dest / "results.json", to_jsonable(compact))
    entry = RecordEntry(
        **{**asdict(entry), "figure": figure, "data": f"{entry.experiment}/results.json"}
    )
    records = load_records(root)
    records[entry.experiment] = entry
    save_records(root, records)
    return entry


def mark_stale(root: str | Path, name: str, reason: str) -> RecordEntry:
    """Mark experiment ``name``'s entry as stale (keeping what it measured) with ``reason``."""
    exp = get_experiment(name)
    records = load_records(root)
    old = records.get(name)
    base = asdict(old) if old else {"experiment": name, "thesis_ref": exp.thesis_ref}
    base.update(claim=exp.claim, status="stale", stale_reason=reason)
    entry = RecordEntry(**base)
    records[name] = entry
    save_records(root, records)
    return entry


def check_records(records: Mapping[str, RecordEntry]) -> list[str]:
    """Problems with the record: a registered experiment without an entry, or a measured entry
    whose config hash is not its current defaults' (it must then be marked stale)."""
    problems = []
    for exp in list_experiments():
        if exp.name == "selftest":
            continue
        entry = records.get(exp.name)
        if entry is None:
            problems.append(f"{exp.name}: no entry in {RECORD_FILE}")
        elif entry.status == "measured" and entry.config_hash != default_config_hash(exp.name):
            problems.append(
                f"{exp.name}: recorded config hash {entry.config_hash} is not the current "
                f"defaults' {default_config_hash(exp.name)}; re-run it or mark it stale"
            )
    return problems


def _cell(value: Any) -> str:
    text = f"{value:.4g}" if isinstance(value, float) else str(value)
    return text.replace("|", "\\|").replace("\n", " ")


def render_markdown(records: Mapping[str, RecordEntry]) -> str:
    """``docs/reproduction.md``: the verdict table, then one section per experiment."""
    lines = [
        "# Reproduction record",
        "",
        "One entry per registered experiment, generated from `results/records.json` by `frugalrl "
        "record` (do not edit by hand). *measured* entries ran at the config hash shown; an entry "
        "is *stale* when the experiment's defaults changed since (or it never ran at full size), "
        "with the reason. The test suite checks that every experiment has an entry whose hash "
        "matches its current defaults or is marked stale.",
        "",
        "Wall times come from the run's own manifest (summed over its sessions); one marked "
        "*last session* comes from the `results.json` of a run folder written before the runner "
        "kept session timing (issue 20), and covers only the session that finished the run. No "
        "wall time is typed by hand.",
        "",
        "A run is deterministic on one machine. Numbers of models trained adversarially (the "
        "GAAN, the mappings) also depend on the machine's float kernels: a re-run elsewhere gives "
        "the same verdicts with other digits (measured in docs/transfer.md, tl-prediction).",
        "",
        "| experiment | thesis | status | verdict | preset | seeds | wall time |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in sorted(records):
        e = records[name]
        wall = f"{e.wall_seconds / 60:.1f} min" if e.wall_seconds else "—"
        if e.wall_seconds and e.wall_source == WALL_FROM_RESULTS:
            wall += " (last session)"
        lines.append(
            f"| [{name}](#{name}) | {_cell(e.thesis_ref)} | {e.status} | {_cell(e.verdict or '—')}"
            f" | {e.preset or '—'} | {len(e.seeds) or '—'} | {wall} |"
        )
    for name in sorted(records):
        e = records[name]
        lines += ["", f"## {name}", "", f"**Thesis ({e.thesis_ref}).** {e.claim}", ""]
        if e.status == "stale":
            lines += [f"**Stale.** {e.stale_reason}", ""]
        if e.measured:
            lines += [*markdown_prose("Measured", e.measured), "", f"**Verdict.** {e.verdict}", ""]
        if e.key_numbers:
            lines += ["| quantity | value |", "|---|---|"]
            lines += [f"| {_cell(k)} | {_cell(v)} |" for k, v in e.key_numbers.items()]
            lines.append("")
        facts = []
        if e.command:
            facts.append(f"command `{e.command}`")
        if e.seeds:
            facts.append(f"seeds {list(e.seeds)}")
        if e.config_hash:
            facts.append(f"config hash `{e.config_hash}`")
        if e.wall_seconds:
            source = f" ({e.wall_source})" if e.wall_source else ""
            facts.append(f"wall time {e.wall_seconds:.0f} s{source}")
        if e.compute_seconds:
            facts.append(f"unit compute {e.compute_seconds:.0f} s")
        if e.machine:
            facts.append(f"machine {e.machine}")
        if e.versions:
            facts.append(", ".join(f"{k} {v}" for k, v in e.versions.items()))
        if e.recorded:
            facts.append(f"started {e.recorded}")
        if facts:
            lines += ["; ".join(facts) + ".", ""]
        if e.figure:
            lines += [f"![{name}](../results/{e.figure})", ""]
        if e.data:
            lines += [f"Data: [`results/{e.data}`](../results/{e.data}).", ""]
    return "\n".join(lines).rstrip() + "\n"
