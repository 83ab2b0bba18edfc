"""Long measured-outcome prose as short lines (issue 20 item 6).

An experiment states what it measured as one string (:attr:`frugalrl.experiments.base.Outcome.
measured`, kept whole in ``results.json`` and the record); every page that shows it to a reader
(``summary.md``, ``docs/reproduction.md``, the HTML report) renders it through
:func:`prose_lines` as one line per sentence, and a long sentence as its ``;``-separated parts,
so nobody has to read a 2 000-character line.
"""

from __future__ import annotations

import re

__all__ = ["LONG_SENTENCE", "markdown_prose", "prose_lines"]

LONG_SENTENCE = 300
"""A sentence longer than this many characters is cut further at its semicolons."""

_ABBREVIATIONS = ("e.g.", "i.e.", "vs.", "cf.", "Fig.", "Figs.", "Eq.", "approx.", "resp.", "al.")
_BOUNDARY = re.compile(r"(?<=[.!?])\s+(?=[A-Z(*`\[])")


def _sentences(text: str) -> list[str]:
    out: list[str] = []
    start = 0
    for m in _BOUNDARY.finditer(text):
        head = text[start : m.start()]
        if head.endswith(_ABBREVIATIONS):
            continue
        out.append(head.strip())
        start = m.end()
    out.append(text[start:].strip())
    return [s for s in out if s]


def _top_level_parts(sentence: str) -> list[str]:
    """``sentence`` cut at the ``"; "`` that lie outside every bracket: a ``;`` inside
    ``(…)`` or ``[…]`` belongs to its parenthesis and stays with it."""
    parts: list[str] = []
    depth, start = 0, 0
    for i, ch in enumerate(sentence):
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth = max(depth - 1, 0)
        elif ch == ";" and depth == 0 and sentence.startswith("; ", i):
            parts.append(sentence[start:i].strip())
            start = i + 2
    parts.append(sentence[start:].strip())
    return parts


def prose_lines(text: str) -> list[tuple[int, str]]:
    """``text`` as ``(depth, line)`` pairs: each sentence at depth 0; a sentence longer than
    :data:`LONG_SENTENCE` characters becomes its first ``;``-part at depth 0 and the other parts
    at depth 1 (a ``;`` inside brackets does not cut). Joining the lines back (sentences with a
    space, parts with ``"; "``) gives the text with its whitespace normalized."""
    lines: list[tuple[int, str]] = []
    for sentence in _sentences(" ".join(str(text).split())):
        parts = _top_level_parts(sentence) if len(sentence) > LONG_SENTENCE else []
        if len(parts) > 1:
            lines.append((0, parts[0]))
            lines += [(1, p) for p in parts[1:] if p]
        else:
            lines.append((0, sentence))
    return lines


def markdown_prose(label: str, text: str) -> list[str]:
    """Markdown lines: ``**label.**`` then :func:`prose_lines` as a (nested) bullet list; a text
    of one short sentence stays on the label's line."""
    lines = prose_lines(text)
    if not lines:
        return [f"**{label}.**"]
    if len(lines) == 1:
        return [f"**{label}.** {lines[0][1]}"]
    return [f"**{label}.**", "", *(("  " * depth) + f"- {line}" for depth, line in lines)]
