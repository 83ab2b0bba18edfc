"""Imports run one way: ``frugalrl.models`` (learned dynamics models) never loads
``frugalrl.transfer`` (the mappings), so control and transfer can both build on it."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import frugalrl.models

MODELS = Path(frugalrl.models.__file__).parent


def test_importing_models_loads_no_transfer_module() -> None:
    code = (
        "import sys, frugalrl.models; "
        "print(sorted(m for m in sys.modules if m.startswith('frugalrl.transfer')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "[]"


def test_no_models_source_names_transfer() -> None:
    """Function-level imports count too (the subprocess check only sees module-level ones)."""
    for path in sorted(MODELS.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module:
                assert not node.module.startswith("frugalrl.transfer"), (path.name, node.module)
            if isinstance(node, ast.Import):
                for alias in node.names:
                    assert not alias.name.startswith("frugalrl.transfer"), (path.name, alias.name)
