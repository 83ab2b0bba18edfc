"""Measured prose rendered as short lines (frugalrl._prose; issue 20 item 6)."""

from __future__ import annotations

from pathlib import Path

from frugalrl._prose import LONG_SENTENCE, markdown_prose, prose_lines


def test_sentences_become_lines_and_abbreviations_do_not_split() -> None:
    text = "First part, e.g. Fig. 3 says so. Second (η 0.5) holds.  Third: 10/10 vs. BC."
    assert prose_lines(text) == [
        (0, "First part, e.g. Fig. 3 says so."),
        (0, "Second (η 0.5) holds."),
        (0, "Third: 10/10 vs. BC."),
    ]


def test_a_long_sentence_is_cut_at_its_semicolons_and_nothing_is_lost() -> None:
    part = "X" + "x" * (LONG_SENTENCE // 2)
    text = f"Short one. {part}; {part}; last bit."
    lines = prose_lines(text)
    assert lines == [(0, "Short one."), (0, part), (1, part), (1, "last bit.")]
    rebuilt = lines[0][1] + " " + "; ".join(line for _, line in lines[1:])
    assert rebuilt == text
    # a short sentence with semicolons stays whole
    assert prose_lines("a; b; c.") == [(0, "a; b; c.")]


def test_a_semicolon_inside_brackets_does_not_cut() -> None:
    part = "X" + "x" * (LONG_SENTENCE // 2)
    text = f"{part} (ratio 0.1; ceiling 0.2) [a; b]; {part}; end."
    lines = prose_lines(text)
    assert lines == [(0, f"{part} (ratio 0.1; ceiling 0.2) [a; b]"), (1, part), (1, "end.")]
    assert "; ".join(line for _, line in lines) == text


def test_markdown_prose() -> None:
    assert markdown_prose("Measured", "One sentence.") == ["**Measured.** One sentence."]
    assert markdown_prose("Measured", "") == ["**Measured.**"]
    md = markdown_prose("Measured", "A b. C d.")
    assert md == ["**Measured.**", "", "- A b.", "- C d."]


def test_summary_md_shows_measured_as_lines(tmp_path: Path) -> None:
    from frugalrl.experiments import get_experiment
    from frugalrl.experiments.base import Outcome
    from frugalrl.experiments.config import resolve_config
    from frugalrl.runner.core import write_outcome

    exp = get_experiment("selftest")
    outcome = Outcome(results={}, measured="One thing. Another thing.")
    config = resolve_config(exp.config_cls)
    write_outcome(exp, config, outcome, tmp_path, {"preset": "full", "seeds": [0]})
    summary = (tmp_path / "summary.md").read_text(encoding="utf-8")
    assert "- One thing.\n- Another thing." in summary
