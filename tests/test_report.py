"""report.html: self-contained, and it renders in a real headless browser with every figure."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from frugalrl.errors import DataFormatError
from frugalrl.experiments.selftest import SelftestConfig
from frugalrl.report import find_runs, render_report, write_report
from frugalrl.runner import run_experiment


def _chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture
def two_runs(tmp_path: Path) -> Path:
    cfg = SelftestConfig()
    run_experiment("selftest", cfg, tmp_path / "a", backend="serial", progress=False)
    run_experiment("selftest", cfg, tmp_path / "b", seeds=[5, 6], backend="serial", progress=False)
    # Give one run a figure, as real experiments have.
    import matplotlib

    matplotlib.use("Agg")
    import json

    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    fig.savefig(tmp_path / "a" / "line.png")
    plt.close(fig)
    doc = json.loads((tmp_path / "a" / "results.json").read_text())
    doc["figures"] = ["line.png"]
    (tmp_path / "a" / "results.json").write_text(json.dumps(doc))
    return tmp_path


def test_report_embeds_everything(two_runs: Path) -> None:
    assert [p.name for p in find_runs(two_runs)] == ["a", "b"]
    page = render_report(two_runs)
    assert page.count("Runner self-test") >= 2
    assert "data:image/png;base64," in page
    assert 'src="line.png"' not in page  # embedded, not linked


def test_missing_figure_or_no_runs_is_a_clear_error(two_runs: Path, tmp_path: Path) -> None:
    (two_runs / "a" / "line.png").unlink()
    with pytest.raises(DataFormatError, match=r"line\.png"):
        render_report(two_runs)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(DataFormatError, match="no run"):
        render_report(empty)


def test_report_renders_in_headless_chromium(two_runs: Path) -> None:
    browser = _chromium()
    if browser is None:
        if os.environ.get("CI"):
            pytest.fail("CI must install chromium (.ci/run does)")
        pytest.skip("no chromium on this machine")
    page = write_report(two_runs)
    probe = page.with_name("probe.html")
    script = (
        "<script>window.addEventListener('load',()=>{const i=[...document.images];"
        "document.body.setAttribute('data-images',"
        "i.filter(x=>x.complete&&x.naturalWidth>0).length+'/'+i.length);});</script>"
    )
    probe.write_text(page.read_text().replace("</body>", script + "</body>"))
    out = subprocess.run(
        [
            browser,
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            f"--user-data-dir={two_runs / 'chrome-profile'}",
            "--virtual-time-budget=5000",
            "--dump-dom",
            probe.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    match = re.search(r'data-images="(\d+)/(\d+)"', out.stdout)
    assert match, "the page did not finish loading in the browser"
    loaded, total = int(match.group(1)), int(match.group(2))
    assert total >= 1 and loaded == total
    assert "Runner self-test" in out.stdout
