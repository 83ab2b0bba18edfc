"""Imports run one way: ``frugalrl.models`` (learned dynamics models) never loads
``frugalrl.transfer`` (the mappings), so control and transfer can both build on it; the low
packages ``frugalrl.data`` and ``frugalrl.evaluation`` (the dataset cache, time to goal, the
protocol tables) import only the packages below them, never ``models``, ``transfer`` or
``experiments``; ``frugalrl.control`` never names ``frugalrl.transfer`` either."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import frugalrl.data
import frugalrl.evaluation
import frugalrl.models

MODELS = Path(frugalrl.models.__file__).parent

_BASE = ("frugalrl._io", "frugalrl._validation", "frugalrl.errors", "frugalrl.envs")
ALLOWED = {
    "data": (*_BASE, "frugalrl.data"),
    "evaluation": (*_BASE, "frugalrl.data", "frugalrl.evaluation"),
}
"""The ``frugalrl`` modules each low package may import (``from frugalrl import __version__``
aside)."""


def _frugalrl_imports(path: Path) -> list[str]:
    """Every ``frugalrl`` module ``path`` imports, function-level imports included."""
    names: list[str] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
        elif isinstance(node, ast.Import):
            names.extend(alias.name for alias in node.names)
    return [n for n in names if n == "frugalrl" or n.startswith("frugalrl.")]


def test_importing_models_loads_no_transfer_module() -> None:
    code = (
        "import sys, frugalrl.models; "
        "print(sorted(m for m in sys.modules if m.startswith('frugalrl.transfer')))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize("package", [MODELS, MODELS.parent / "control"], ids=["models", "control"])
def test_no_models_or_control_source_names_transfer(package: Path) -> None:
    """Function-level imports count too (the subprocess check only sees module-level ones);
    control plans on learned models and needs nothing from the mappings."""
    paths = sorted(package.glob("*.py"))
    assert paths, package
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module:
                assert not node.module.startswith("frugalrl.transfer"), (path.name, node.module)
            if isinstance(node, ast.Import):
                for alias in node.names:
                    assert not alias.name.startswith("frugalrl.transfer"), (path.name, alias.name)


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_low_packages_import_only_lower_ones(package: str) -> None:
    root = Path({"data": frugalrl.data, "evaluation": frugalrl.evaluation}[package].__file__).parent
    allowed = ALLOWED[package]
    for path in sorted(root.glob("*.py")):
        for name in _frugalrl_imports(path):
            ok = name == "frugalrl" or any(name == a or name.startswith(a + ".") for a in allowed)
            assert ok, (package, path.name, name)


def test_importing_low_packages_loads_no_higher_module() -> None:
    code = (
        "import sys, frugalrl.data, frugalrl.evaluation; "
        "print(sorted(m for m in sys.modules if m.startswith(("
        "'frugalrl.models', 'frugalrl.transfer', 'frugalrl.experiments', 'frugalrl.control'))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout
    assert out.strip() == "[]"
