"""The README stays true (issue 20): its Python example runs, its test command is the one CI
runs, and every measured number it quotes is in the committed reproduction record."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
README = (REPO / "README.md").read_text(encoding="utf-8")


def _python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README, flags=re.DOTALL)


def test_the_readme_python_example_runs(tmp_path: Path) -> None:
    blocks = _python_blocks()
    assert len(blocks) == 1, "the README has one Python example, run here"
    script = tmp_path / "readme_example.py"
    script.write_text(blocks[0], encoding="utf-8")
    out = subprocess.run(
        [sys.executable, str(script)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=900,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    value = float(out.stdout.strip().splitlines()[-1])  # the mean return it prints
    assert value < 0.0  # LQG rewards are costs


def test_the_readme_test_command_is_the_ci_command() -> None:
    command = (
        'python3 -m venv .venv && .venv/bin/pip install -e ".[dev]" && .venv/bin/python -m pytest'
    )
    assert command in README


def test_the_readme_measured_numbers_are_in_the_record() -> None:
    section = README.split("## What it measures", 1)[1].split("\n## ", 1)[0]
    record = (REPO / "results" / "records.json").read_text(encoding="utf-8") + (
        REPO / "docs" / "reproduction.md"
    ).read_text(encoding="utf-8")
    rows = [line for line in section.splitlines() if line.startswith("| ") and "---" not in line]
    assert len(rows) >= 3  # header + one row per method (the two thesis methods and beyond)
    measured = [row.split(" | ")[2] for row in rows[1:]]
    numbers = [n for cell in measured for n in re.findall(r"\d[\d .e-]*\d|\d", cell)]
    for number in numbers:
        number = number.strip()
        assert number in record, f"README number {number!r} is not in the reproduction record"
    assert len(README.splitlines()) < 200
