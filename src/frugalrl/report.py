"""``frugalrl report DIR``: one self-contained HTML page for the runs found under a folder.

For every run (a folder with ``results.json``) the page shows the thesis's claim, the measured
outcome and verdict, the key numbers, every figure (embedded as base64 PNG, so the page needs no
other file), the notes, and the run's config and provenance.
"""

from __future__ import annotations

import base64
import html
import json
import os
from pathlib import Path
from typing import Any

from frugalrl._io import atomic_write_text
from frugalrl.errors import DataFormatError

__all__ = ["find_runs", "render_report", "write_report"]

_CSS = """
body{font-family:system-ui,-apple-system,Segoe UI,sans-serif;max-width:1100px;margin:2em auto;
padding:0 1em;color:#222;line-height:1.45}
h1{border-bottom:2px solid #444}h2{margin-top:2.2em;border-bottom:1px solid #bbb}
.claim{background:#f4f6fb;border-left:4px solid #4a6fd1;padding:.6em 1em}
.measured{background:#f6faf3;border-left:4px solid #3d9a3d;padding:.6em 1em}
.verdict-true{color:#2a7a2a;font-weight:bold}.verdict-false{color:#b02a2a;font-weight:bold}
.verdict-none{color:#666;font-weight:bold}
table{border-collapse:collapse;margin:.8em 0}td,th{border:1px solid #ccc;padding:.25em .6em;
text-align:left}th{background:#eee}img{max-width:100%;border:1px solid #ddd;margin:.5em 0}
details{margin:.6em 0}pre{background:#f7f7f7;padding:.6em;overflow-x:auto;font-size:.85em}
nav li{margin:.15em 0}
"""


def find_runs(root: str | os.PathLike[str]) -> list[Path]:
    """Folders at or below ``root`` that hold a ``results.json``, sorted."""
    root = Path(root)
    if not root.is_dir():
        raise DataFormatError(f"{root} is not a folder")
    return sorted(p.parent for p in root.rglob("results.json"))


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return html.escape(str(value))


def _section(run_dir: Path, anchor: str) -> str:
    try:
        doc = json.loads((run_dir / "results.json").read_text())
    except (OSError, ValueError) as exc:
        raise DataFormatError(f"{run_dir / 'results.json'} is not valid JSON: {exc}") from None
    verdict = doc.get("reproduced")
    vclass = {True: "verdict-true", False: "verdict-false"}.get(verdict, "verdict-none")
    vtext = {True: "reproduced", False: "not reproduced"}.get(verdict, "see measured outcome")
    parts = [
        f'<h2 id="{anchor}">{html.escape(str(doc.get("title", run_dir.name)))} '
        f"<small>({html.escape(str(doc.get('thesis_ref', '')))})</small></h2>",
        f'<p class="claim"><b>Thesis claim.</b> {html.escape(str(doc.get("claim", "")))}</p>',
        f'<p class="measured"><b>Measured.</b> {html.escape(str(doc.get("measured", "")))}</p>',
        f'<p>Verdict: <span class="{vclass}">{vtext}</span></p>',
    ]
    numbers = doc.get("key_numbers") or {}
    if numbers:
        rows = "".join(
            f"<tr><td>{html.escape(str(k))}</td><td>{_fmt(v)}</td></tr>" for k, v in numbers.items()
        )
        parts.append(f"<table><tr><th>quantity</th><th>value</th></tr>{rows}</table>")
    if doc.get("notes"):
        parts.append(f"<p><b>Notes.</b> {html.escape(str(doc['notes']))}</p>")
    for fig in doc.get("figures", []):
        path = run_dir / fig
        if not path.exists():
            raise DataFormatError(f"figure {path} named in results.json is missing")
        data = base64.b64encode(path.read_bytes()).decode()
        parts.append(f'<img alt="{html.escape(fig)}" src="data:image/png;base64,{data}">')
    config = json.dumps(doc.get("config", {}), indent=2)
    prov = json.dumps(doc.get("provenance", {}), indent=2)
    parts.append(f"<details><summary>Config</summary><pre>{html.escape(config)}</pre></details>")
    parts.append(f"<details><summary>Provenance</summary><pre>{html.escape(prov)}</pre></details>")
    return "\n".join(parts)


def render_report(root: str | os.PathLike[str], *, title: str = "frugalrl report") -> str:
    """The HTML text of the report for the runs under ``root``."""
    runs = find_runs(root)
    if not runs:
        raise DataFormatError(f"no run (results.json) found under {root}")
    anchors = [f"run-{i}" for i in range(len(runs))]
    toc = "".join(
        f'<li><a href="#{a}">{html.escape(str(r.relative_to(root)) or r.name)}</a></li>'
        for a, r in zip(anchors, runs, strict=True)
    )
    body = "\n".join(_section(r, a) for r, a in zip(runs, anchors, strict=True))
    return (
        f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>"
        f"<title>{html.escape(title)}</title><style>{_CSS}</style></head><body>"
        f"<h1>{html.escape(title)}</h1><nav><ul>{toc}</ul></nav>{body}</body></html>\n"
    )


def write_report(root: str | os.PathLike[str], out: str | os.PathLike[str] | None = None) -> Path:
    """Write ``report.html`` (or ``out``) for the runs under ``root``; returns its path."""
    path = Path(out) if out is not None else Path(root) / "report.html"
    atomic_write_text(path, render_report(root))
    return path
