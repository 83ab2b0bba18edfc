"""``frugalrl report DIR``: one self-contained HTML page for the runs found under a folder.

The page opens with a verdict table (experiment, thesis figure, verdict, preset, seeds, wall time),
one row per run, then one section per run:

- an experiment run (``frugalrl run``): the thesis's claim, the measured outcome and verdict (a
  quick preset's verdict is only "indicative"), the key numbers, every figure, the notes, the
  config and provenance;
- a ``frugalrl irl`` result: θ*, γ*, η*, F*, the solver's stop reason, the data, its figures;
- a ``frugalrl transfer`` report: the target and sources, the held-out prediction errors beside
  the persistence and linear baselines, the best model, its figure.

Figures are embedded as base64 PNG, so the page needs no other file. Only PNG files inside the
run's own folder are embedded: a figure path leaving the folder (``../``, an absolute path, a
symbolic link pointing out) is refused with a note on the page, so a crafted ``results.json``
cannot copy other files into the report. A missing figure or a malformed ``results.json`` is a
one-line :class:`~frugalrl.errors.DataFormatError`: every ``results.json`` must be one of the three
kinds above (an ``experiment`` name, or the ``command`` of ``frugalrl irl`` / ``frugalrl
transfer``), with the fields the report shows of the types the runs write (:func:`check_results`),
so a file that is ``{}`` or has ``"seeds": "0,1"`` is refused instead of rendered.
"""

from __future__ import annotations

import base64
import html
import json
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from frugalrl._io import atomic_write_text, read_bounded, read_json
from frugalrl._prose import prose_lines
from frugalrl.errors import DataFormatError

__all__ = ["RunRow", "check_results", "find_runs", "render_report", "run_row", "write_report"]

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{border-bottom:2px solid #444}h2{margin-top:2.2em;border-bottom:1px solid #bbb}
.claim{background:#f4f6fb;border-left:4px solid #4a6fd1;padding:.6em 1em}
.measured{background:#f6faf3;border-left:4px solid #3d9a3d;padding:.6em 1em}
li.sub{margin-left:1.5em;list-style:circle}
.verdict-true{color:#2a7a2a;font-weight:bold}.verdict-false{color:#b02a2a;font-weight:bold}
.verdict-none{color:#666;font-weight:bold}.verdict-quick{color:#a06000;font-weight:bold}
.refused{color:#b02a2a}
table{border-collapse:collapse;margin:.8em 0}td,th{border:1px solid #ccc;padding:.25em .6em;
text-align:left}th{background:#eee}img{max-width:100%;border:1px solid #ddd;margin:.5em 0}
details{margin:.6em 0}pre{background:#f7f7f7;padding:.6em;overflow-x:auto;font-size:.85em}
"""

_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_MAX_FIGURE_BYTES = 64 * 2**20
"""Largest figure file embedded in report.html."""
_NOT_A_CLAIM = "— (no thesis claim)"


def find_runs(root: str | os.PathLike[str]) -> list[Path]:
    """Folders at or below ``root`` that hold a ``results.json``, sorted."""
    root = Path(root)
    if not root.is_dir():
        raise DataFormatError(f"{root} is not a folder; give the folder that holds the runs")
    return sorted(p.parent for p in root.rglob("results.json") if p.is_file())


def _esc(value: Any) -> str:
    return html.escape(str(value))


def _fmt(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return _esc(value)
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, list) and all(isinstance(v, int | float) for v in value):
        return "[" + ", ".join(_fmt(v) for v in value) + "]"
    if isinstance(value, dict | list):
        return _esc(json.dumps(value))
    return _esc(value)


def _load(run_dir: Path) -> dict[str, Any]:
    path = run_dir / "results.json"
    doc = read_json(path, what="results file")
    if not isinstance(doc, dict):
        raise DataFormatError(f"{path} is not a frugalrl results file: a JSON object is expected")
    return doc


def _get(doc: Mapping[str, Any], key: str, kind: type | tuple[type, ...], path: Path) -> Any:
    """``doc[key]`` if present, checked to be of ``kind`` (None if absent)."""
    value = doc.get(key)
    if value is not None and not isinstance(value, kind):
        names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
        raise DataFormatError(
            f"{path}: field {key!r} must be a {names}, got {type(value).__name__}; "
            "rewrite the run or remove the field"
        )
    return value


def _kind(doc: Mapping[str, Any]) -> str:
    command = doc.get("command")
    if command == "frugalrl transfer":
        return "transfer"
    if command == "frugalrl irl" or all(k in doc for k in ("theta", "gamma", "eta")):
        return "irl"
    if "experiment" in doc:
        return "experiment"
    return "other"


_TEXT_FIELDS = {
    "experiment": ("title", "thesis_ref", "claim", "measured", "notes", "verdict", "preset"),
    "irl": ("stop_reason",),
    "transfer": ("best_model",),
}
"""Fields shown as text, per kind of results file."""


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _check_seeds(path: Path, key: str, value: Any) -> None:
    """Seeds are a list of integers (an experiment run) or one integer (irl, transfer)."""
    ok = (
        _is_int(value)
        if key == "seed"
        else (isinstance(value, list) and all(_is_int(v) for v in value))
    )
    if value is not None and not ok:
        want = "an integer" if key == "seed" else "a list of integers"
        raise DataFormatError(
            f"{path}: field {key!r} must be {want}, got {json.dumps(value)[:60]}; rewrite the run "
            "or remove the field"
        )


def check_results(path: Path, doc: Mapping[str, Any]) -> str:
    """Check that ``doc`` (the ``results.json`` at ``path``) is a results file the report can
    show and return its kind (``"experiment"``, ``"irl"``, ``"transfer"``).

    Raises:
        DataFormatError: it is no kind of frugalrl results file (``{}``, no ``experiment`` and
            no frugalrl ``command``), or a field the report shows has the wrong type.
    """
    kind = _kind(doc)
    if kind == "other":
        raise DataFormatError(
            f"{path} is not a frugalrl results file: it has no 'experiment' (a frugalrl run) "
            "and no 'command' of frugalrl irl or frugalrl transfer; rewrite the run or move the "
            "file out of the folder"
        )
    if kind == "experiment":
        name = doc.get("experiment")
        if not isinstance(name, str) or not name.strip():
            raise DataFormatError(
                f"{path}: field 'experiment' must be the experiment's name, got "
                f"{json.dumps(name)[:60]}; rewrite the run"
            )
        prov = _get(doc, "provenance", dict, path) or {}
        _check_seeds(path, "seeds", doc.get("seeds", prov.get("seeds")))
    else:
        _check_seeds(path, "seed", doc.get("seed"))
    for key in _TEXT_FIELDS[kind]:
        _get(doc, key, str, path)
    _get(doc, "wall_seconds", (int, float), path)
    return kind


@dataclass(frozen=True)
class RunRow:
    """One row of the verdict table."""

    name: str
    """Experiment name, or the command (``frugalrl irl`` / ``frugalrl transfer``)."""
    thesis_ref: str
    """Thesis figure or section."""
    verdict: str
    """The verdict as the run wrote it."""
    verdict_class: str
    """CSS class of the verdict (true, false, none, quick)."""
    preset: str
    """``full``, ``quick``, or ``not recorded`` (runs written before presets were recorded)."""
    seeds: str
    """The run's seeds."""
    wall_seconds: float | None
    """Wall time of the run, if recorded."""


def _legacy_verdict(reproduced: Any) -> str:
    return {True: "reproduced", False: "NOT reproduced"}.get(reproduced, "see measured outcome")


def run_row(run_dir: Path, doc: Mapping[str, Any]) -> RunRow:
    """The verdict-table row of the run in ``run_dir`` whose ``results.json`` is ``doc``."""
    path = run_dir / "results.json"
    kind = check_results(path, doc)
    wall = _get(doc, "wall_seconds", (int, float), path)
    if kind == "experiment":
        prov = _get(doc, "provenance", dict, path) or {}
        preset = _get(doc, "preset", str, path) or "not recorded"
        verdict = _get(doc, "verdict", str, path) or _legacy_verdict(doc.get("reproduced"))
        seeds = doc.get("seeds", prov.get("seeds"))
        if wall is None and isinstance(prov.get("wall_seconds"), int | float):
            wall = prov["wall_seconds"]
        if preset == "quick":
            vclass = "quick"
        else:
            vclass = {"reproduced": "true", "NOT reproduced": "false"}.get(verdict, "none")
        name = str(doc.get("experiment"))
        ref = str(doc.get("thesis_ref", ""))
    else:
        name = {"irl": "frugalrl irl", "transfer": "frugalrl transfer"}.get(kind, run_dir.name)
        ref = {"irl": "§3.4", "transfer": "§4.3"}.get(kind, "")
        verdict, vclass, preset = _NOT_A_CLAIM, "none", "—"
        seeds = doc.get("seed")
        if kind == "irl" and seeds is None:
            solver = (
                (doc.get("config") or {}).get("solver")
                if isinstance(doc.get("config"), dict)
                else None
            )
            seeds = solver.get("seed") if isinstance(solver, dict) else None
        if wall is None:
            wall = _get(doc, "seconds", (int, float), path)
    return RunRow(
        name=name,
        thesis_ref=ref,
        verdict=verdict,
        verdict_class=vclass,
        preset=preset,
        seeds="—" if seeds is None else _fmt(seeds),
        wall_seconds=None if wall is None else float(wall),
    )


def _refused(name: str, why: str) -> str:
    return f'<p class="refused">Figure {_esc(name)} not embedded: {why}.</p>'


def _figure(run_dir: Path, name: Any) -> str:
    """An ``<img>`` with the PNG ``name`` of ``run_dir`` embedded, or a note saying why not."""
    if not isinstance(name, str) or not name:
        raise DataFormatError(
            f"{run_dir / 'results.json'}: a figure entry must be a file name, got {name!r}"
        )
    root = run_dir.resolve()
    path = (run_dir / name).resolve()
    if not path.is_relative_to(root) or Path(name).is_absolute():
        return _refused(name, "it is outside the run folder")
    if not path.is_file():
        raise DataFormatError(
            f"figure {run_dir / name} named in {run_dir / 'results.json'} is missing; rerun the "
            "experiment or remove it from the list"
        )
    data = read_bounded(path, max_bytes=_MAX_FIGURE_BYTES, what="figure")
    if not data.startswith(_PNG_MAGIC):
        return _refused(name, "it is not a PNG file")
    b64 = base64.b64encode(data).decode()
    return f'<img alt="{_esc(name)}" src="data:image/png;base64,{b64}">'


def _table(rows: Mapping[str, Any], head: tuple[str, str] = ("quantity", "value")) -> str:
    if not rows:
        return ""
    body = "".join(f"<tr><td>{_esc(k)}</td><td>{_fmt(v)}</td></tr>" for k, v in rows.items())
    return f"<table><tr><th>{_esc(head[0])}</th><th>{_esc(head[1])}</th></tr>{body}</table>"


def _details(summary: str, value: Any) -> str:
    text = json.dumps(value, indent=2, default=str)
    return f"<details><summary>{_esc(summary)}</summary><pre>{_esc(text)}</pre></details>"


def _measured_html(text: str) -> str:
    """The measured outcome as a list of short lines (:func:`frugalrl._prose.prose_lines`)."""
    lines = prose_lines(text)
    if len(lines) <= 1:
        return f'<p class="measured"><b>Measured.</b> {_esc(text)}</p>'
    items = "".join(
        f"<li{' class=sub' if depth else ''}>{_esc(line)}</li>" for depth, line in lines
    )
    return f'<div class="measured"><b>Measured.</b><ul>{items}</ul></div>'


def _experiment_body(run_dir: Path, doc: Mapping[str, Any], row: RunRow) -> list[str]:
    path = run_dir / "results.json"
    parts = [
        f'<p class="claim"><b>Thesis claim.</b> {_esc(doc.get("claim", ""))}</p>',
        _measured_html(str(doc.get("measured", ""))),
        f'<p>Verdict: <span class="verdict-{row.verdict_class}">{_esc(row.verdict)}</span> '
        f"(preset {_esc(row.preset)}, seeds {row.seeds})</p>",
    ]
    if row.preset == "quick":
        parts.append(
            "<p><i>A quick preset is a small, fast configuration: its numbers are indicative "
            "only and reproduce nothing.</i></p>"
        )
    parts.append(_table(_get(doc, "key_numbers", dict, path) or {}))
    if doc.get("notes"):
        parts.append(f"<p><b>Notes.</b> {_esc(doc['notes'])}</p>")
    parts += [_figure(run_dir, f) for f in _get(doc, "figures", list, path) or []]
    parts.append(_details("Config", doc.get("config", {})))
    parts.append(_details("Provenance", doc.get("provenance", {})))
    return parts


def _irl_body(run_dir: Path, doc: Mapping[str, Any], row: RunRow) -> list[str]:
    path = run_dir / "results.json"
    names = doc.get("reward_feature_names")
    numbers = {
        "θ* (reward weights)": doc.get("theta"),
        "reward features": names,
        "γ* (discount to learn with)": doc.get("gamma"),
        "η* (worst learner compatible with (3.55))": doc.get("eta"),
        "F* (max distance to the expert)": doc.get("value"),
        "λ* (KKT multiplier)": doc.get("multiplier"),
        "converged": doc.get("converged"),
        "stop reason": doc.get("stop_reason"),
        "outer iterations": doc.get("n_iterations"),
    }
    grid = doc.get("grid_argmin")
    if isinstance(grid, dict):
        numbers["grid argmin (γ, θ, F)"] = [grid.get("gamma"), grid.get("theta"), grid.get("value")]
    parts = [
        '<p class="claim">Sample-aware inverse RL on your demonstrations (thesis §3.4): the '
        "reward weights θ* and discount γ* with which a learner reaches expert-like behaviour.</p>",
        _table({k: v for k, v in numbers.items() if v is not None}),
    ]
    data = _get(doc, "data", dict, path)
    if data:
        parts.append("<h3>Data</h3>" + _table(data, ("item", "value")))
    files = _get(doc, "files", list, path) or []
    parts += [_figure(run_dir, f) for f in files if isinstance(f, str) and f.endswith(".png")]
    for key, title in (("problem", "Problem"), ("config", "Config")):
        if key in doc:
            parts.append(_details(title, doc[key]))
    return parts


def _transfer_body(run_dir: Path, doc: Mapping[str, Any], row: RunRow) -> list[str]:
    path = run_dir / "results.json"
    target = _get(doc, "target", dict, path) or {}
    sources = _get(doc, "sources", list, path) or []
    errors = _get(doc, "errors", dict, path) or {}
    bp = _get(doc, "beats_persistence", dict, path) or {}
    bl = _get(doc, "beats_linear", dict, path) or {}
    parts = [
        '<p class="claim">GAAN instance transfer (thesis §4.3): source data mapped into the '
        "target domain, judged by the held-out target prediction error.</p>",
        f"<p>Target <code>{_esc(target.get('origin', '?'))}</code>: {_fmt(target.get('rows'))} "
        f"rows ({_fmt(target.get('train_rows'))} for training, "
        f"{_fmt(target.get('held_out_rows'))} held out). Sources: "
        + ", ".join(
            f"<code>{_esc(s.get('origin', '?'))}</code> ({_fmt(s.get('rows'))} rows)"
            if isinstance(s, dict)
            else _esc(s)
            for s in sources
        )
        + ".</p>",
    ]
    if errors:
        head = "".join(
            f"<th>{h}</th>"
            for h in ("model", "median", "q25", "q75", "mean", "beats persistence", "beats linear")
        )
        body = ""
        for label, s in errors.items():
            s = s if isinstance(s, dict) else {}
            cells = [s.get(k) for k in ("median", "q25", "q75", "mean")]
            cells += [bp.get(label, ""), bl.get(label, "")]
            body += f"<tr><td>{_esc(label)}</td>" + "".join(f"<td>{_fmt(c)}</td>" for c in cells)
            body += "</tr>"
        parts.append(
            "<p>Held-out error ‖T(s,a) − s′‖² on normalized target triplets (lower is better):</p>"
            f"<table><tr>{head}</tr>{body}</table>"
        )
    extra = {
        "best model": doc.get("best_model"),
        "transfer lowers the target-only error": doc.get("transfer_helps"),
        "final discriminator accuracy": doc.get("final_discriminator_accuracy"),
    }
    parts.append(_table({k: v for k, v in extra.items() if v is not None}))
    outputs = _get(doc, "outputs", dict, path) or {}
    if isinstance(outputs.get("figure"), str):
        parts.append(_figure(run_dir, outputs["figure"]))
    for key, title in (("gaan_config", "GAAN config"), ("outputs", "Outputs")):
        if key in doc:
            parts.append(_details(title, doc[key]))
    return parts


_BODIES: dict[str, Callable[[Path, Mapping[str, Any], RunRow], list[str]]] = {
    "experiment": _experiment_body,
    "irl": _irl_body,
    "transfer": _transfer_body,
}


def _title(doc: Mapping[str, Any], kind: str, run_dir: Path) -> str:
    if kind == "experiment":
        ref = _esc(doc.get("thesis_ref", ""))
        return f"{_esc(doc.get('title', run_dir.name))} <small>({ref})</small>"
    label = {"irl": "Sample-aware IRL", "transfer": "Instance transfer"}.get(kind, "Results")
    return f"{label} <small>({_esc(run_dir.name)})</small>"


def render_report(root: str | os.PathLike[str], *, title: str = "frugalrl report") -> str:
    """The HTML text of the report for the runs under ``root``."""
    runs = find_runs(root)
    if not runs:
        raise DataFormatError(f"no run (results.json) found under {root}")
    docs = [_load(r) for r in runs]
    rows = [run_row(r, d) for r, d in zip(runs, docs, strict=True)]
    table = ["<table><tr>"] + [
        f"<th>{h}</th>"
        for h in ("run", "experiment", "thesis", "verdict", "preset", "seeds", "wall time")
    ]
    table.append("</tr>")
    sections = []
    for i, (run_dir, doc, row) in enumerate(zip(runs, docs, rows, strict=True)):
        anchor = f"run-{i}"
        where = str(run_dir.relative_to(root)) if run_dir != Path(root) else run_dir.name
        wall = "—" if row.wall_seconds is None else f"{row.wall_seconds:.1f} s"
        table.append(
            f'<tr><td><a href="#{anchor}">{_esc(where)}</a></td><td>{_esc(row.name)}</td>'
            f"<td>{_esc(row.thesis_ref)}</td>"
            f'<td class="verdict-{row.verdict_class}">{_esc(row.verdict)}</td>'
            f"<td>{_esc(row.preset)}</td><td>{row.seeds}</td><td>{wall}</td></tr>"
        )
        kind = _kind(doc)
        body = _BODIES[kind](run_dir, doc, row)
        sections.append(
            f'<h2 id="{anchor}">{_title(doc, kind, run_dir)}</h2>\n'
            f"<p><small>{_esc(where)}</small></p>\n" + "\n".join(p for p in body if p)
        )
    table.append("</table>")
    return (
        f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        f"<title>{_esc(title)}</title><style>{_CSS}</style></head><body>"
        f"<h1>{_esc(title)}</h1><h2>Verdicts</h2>{''.join(table)}"
        "<p><small>A quick preset's verdict is only indicative; 'reproduced' is said only by a "
        "full run.</small></p>" + "\n".join(sections) + "</body></html>\n"
    )


def write_report(root: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> Path:
    """Write ``report.html`` (or ``out``) for the runs under ``root``; returns its path."""
    path = Path(out) if out is not None else Path(root) / "report.html"
    atomic_write_text(path, render_report(root))
    return path
