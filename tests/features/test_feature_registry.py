"""Tests of frugalrl.features.make_features: short names, specs, import paths, bad configs."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from frugalrl.errors import ConfigError
from frugalrl.features import (
    FEATURE_NAMES,
    ActionBlockFeatures,
    CallableFeatures,
    ConcatFeatures,
    LinearFeatures,
    PolynomialFeatures,
    QuadraticFeatures,
    RBFFeatures,
    make_features,
)


def sum_and_product(s: np.ndarray, a: np.ndarray) -> np.ndarray:
    """A plain feature function for the import-path tests."""
    return np.hstack([s + a, s * a])


PREBUILT = QuadraticFeatures(constant=True)


def not_features() -> int:
    return 3


def test_short_names() -> None:
    assert set(FEATURE_NAMES) == {
        "linear",
        "quadratic",
        "polynomial",
        "rbf",
        "rbf_grid",
        "concat",
        "action_block",
        "lqg_reward",
    }
    assert make_features("quadratic", linear=True) == QuadraticFeatures(linear=True)
    assert make_features("linear") == LinearFeatures()
    assert make_features("polynomial", degree=3) == PolynomialFeatures(3)
    rbf = make_features("rbf", centers=[[0.0], [1.0]], widths=0.5)
    assert isinstance(rbf, RBFFeatures) and rbf.n_centers == 2
    grid = make_features("rbf_grid", low=[-1, -1], high=[1, 1], n_per_dim=3)
    assert isinstance(grid, RBFFeatures) and grid.n_centers == 9


def test_specs_for_concat_and_action_block() -> None:
    cat = make_features("concat", parts=["linear", {"name": "quadratic", "constant": True}])
    assert isinstance(cat, ConcatFeatures)
    s, a = np.array([[2.0]]), np.array([[3.0]])
    np.testing.assert_array_equal(cat(s, a), [[2.0, 3.0, 4.0, 9.0, 6.0, 1.0]])
    block = make_features("action_block", state={"name": "linear", "constant": True}, n_actions=2)
    assert isinstance(block, ActionBlockFeatures)
    np.testing.assert_array_equal(block(s, np.array([1.0])), [[0.0, 0.0, 2.0, 1.0]])


def test_import_paths() -> None:
    f = make_features(f"{__name__}:sum_and_product", dim=2, allow_import=True)
    assert isinstance(f, CallableFeatures)
    np.testing.assert_array_equal(f(np.array([[2.0]]), np.array([[3.0]])), [[5.0, 6.0]])
    assert make_features(f"{__name__}:PREBUILT", allow_import=True) is PREBUILT
    poly = make_features(
        "frugalrl.features:PolynomialFeatures", degree=2, constant=True, allow_import=True
    )
    assert poly == PolynomialFeatures(2, constant=True)
    grid = make_features(
        "frugalrl.features:RBFFeatures.grid", low=0, high=1, n_per_dim=4, allow_import=True
    )
    assert isinstance(grid, RBFFeatures)
    part = {"name": f"{__name__}:sum_and_product", "dim": 2}
    cat = make_features("concat", parts=[part], allow_import=True)
    assert cat(np.array([[2.0]]), np.array([[3.0]])).shape == (1, 2)


def test_import_paths_are_refused_without_allow_import(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # A module whose import creates a file: without allow_import it is never imported.
    marker = tmp_path / "imported.txt"
    (tmp_path / "evil_features_mod.py").write_text(
        f"open({str(marker)!r}, 'w').close()\ndef f(*parts):\n    return parts[0]\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    for name, kwargs in [
        ("evil_features_mod:f", {"dim": 1}),
        ("os:system", {"command": f"touch {marker}"}),
    ]:
        with pytest.raises(ConfigError, match=r"import path.*--allow-import"):
            make_features(name, **kwargs)
        with pytest.raises(ConfigError, match="--allow-import"):
            make_features("concat", parts=[{"name": name, **kwargs}])
        with pytest.raises(ConfigError, match="--allow-import"):
            make_features("action_block", state={"name": name, **kwargs}, n_actions=2)
    assert not marker.exists()
    assert "evil_features_mod" not in sys.modules
    # frugalrl's own factories need no permission (the shipped IRL example uses this path).
    phi = make_features("frugalrl.irl.entry:lqg_reward_features", A=1.0, B=1.0, Q=1.0, R=1.0)
    assert phi.out_dim(1, 1) == 2
    assert make_features("lqg_reward", A=1.0, B=1.0, Q=1.0, R=1.0).out_dim(1, 1) == 2
    new_path = "frugalrl.irl.lqg_features:lqg_reward_features"
    assert make_features(new_path, A=1.0, B=1.0, Q=1.0, R=1.0).out_dim(1, 1) == 2


def test_features_imports_nothing_from_irl() -> None:
    """Issue 20, circle 1: the low ``features`` package does not reach into ``irl`` (nor its CLI
    entry); ``lqg_reward`` is resolved through an import path only when it is asked for."""
    code = (
        "import frugalrl.features, sys; "
        "print([m for m in sys.modules if m.startswith('frugalrl.irl')])"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "[]"
    # And no import statement of frugalrl.irl anywhere in the package's source.
    import frugalrl.features as features_pkg

    for src in Path(features_pkg.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(src.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom):
                assert not (node.module or "").startswith("frugalrl.irl"), src.name
            elif isinstance(node, ast.Import):
                assert not any(a.name.startswith("frugalrl.irl") for a in node.names), src.name


def test_lqg_reward_old_import_path_is_an_alias() -> None:
    """``frugalrl.irl.entry:lqg_reward_features`` (named by configs in the wild) stays trusted and
    builds the same features as the new home, ``frugalrl.irl.lqg_features``."""
    from frugalrl.features.registry import TRUSTED_IMPORTS, check_import_allowed
    from frugalrl.irl import entry, lqg_features
    from frugalrl.irl import lqg_reward_features as exported

    for path in (
        "frugalrl.irl.entry:lqg_reward_features",
        "frugalrl.irl.lqg_features:lqg_reward_features",
    ):
        assert path in TRUSTED_IMPORTS
        check_import_allowed(path, "features", allow_import=False)
    assert entry.lqg_reward_features is lqg_features.lqg_reward_features is exported
    kw = {"A": 1.0, "B": 1.0, "Q": 1.0, "R": 1.0, "goal": 0.5}
    old = make_features("frugalrl.irl.entry:lqg_reward_features", **kw)
    new = make_features("lqg_reward", **kw)
    s, a = np.array([[1.0], [0.2]]), np.array([[0.0], [-1.0]])
    np.testing.assert_allclose(old(s, a), new(s, a))
    with pytest.raises(ConfigError, match="bad arguments for features 'lqg_reward'"):
        make_features("lqg_reward", A=1.0)


@pytest.mark.parametrize(
    ("name", "kwargs", "match"),
    [
        ("cubic", {}, "unknown features 'cubic'; known: action_block"),
        ("quadratic", {"degree": 2}, "bad arguments for features 'quadratic'"),
        ("polynomial", {}, "bad arguments"),
        ("polynomial", {"degree": 0}, "cannot build features 'polynomial'.*degree"),
        ("concat", {}, "parts="),
        ("concat", {"parts": [{"kind": "linear"}]}, "concat part 0"),
        ("concat", {"parts": ["nope"]}, "unknown features 'nope'"),
        ("action_block", {"state": "linear"}, "n_actions"),
        ("no_such_module_xyz:f", {}, "cannot import module 'no_such_module_xyz'"),
        ("frugalrl.features:nothing", {}, "has no attribute 'nothing'"),
        ("frugalrl.features:", {}, "must look like"),
        (f"{__name__}:sum_and_product", {}, "pass dim="),
        (f"{__name__}:sum_and_product", {"dim": 2, "scale": 3}, "takes only dim"),
        (f"{__name__}:sum_and_product", {"dim": 0}, "cannot wrap.*dim must be"),
        (f"{__name__}:PREBUILT", {"linear": True}, "already a feature map"),
        (f"{__name__}:not_features", {}, "built a int, not a feature map"),
        (f"{__name__}:__doc__", {}, "is a str, not a feature map"),
    ],
)
def test_bad_configs(name: str, kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        make_features(name, allow_import=True, **kwargs)


def test_name_must_be_string() -> None:
    with pytest.raises(ConfigError, match="must be a string"):
        make_features(3)  # type: ignore[arg-type]
