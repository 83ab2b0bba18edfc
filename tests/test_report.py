"""report.html: self-contained, and it renders in a real headless browser with every figure."""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from frugalrl.cli import main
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


def test_verdict_table_comes_first_with_preset_seeds_and_wall_time(two_runs: Path) -> None:
    page = render_report(two_runs)
    table = page[page.index("<h2>Verdicts</h2>") : page.index('<h2 id="run-0"')]
    for head in ("experiment", "thesis", "verdict", "preset", "seeds", "wall time"):
        assert f"<th>{head}</th>" in table
    rows = table.split("</tr>")[1:-1]
    assert len(rows) == 2
    assert "selftest" in rows[0] and "[0, 1, 2]" in rows[0] and " s</td>" in rows[0]
    assert "[5, 6]" in rows[1]
    assert "<td>full</td>" in rows[0]


def test_figures_outside_the_run_folder_are_not_embedded(two_runs: Path, tmp_path: Path) -> None:
    secret = tmp_path.parent / f"{tmp_path.name}-secret.png"
    secret.write_bytes(b"\x89PNG\r\n\x1a\n" + b"TOP-SECRET" * 50)
    (two_runs / "a" / "link.png").symlink_to(secret)
    (two_runs / "a" / "notes.png").write_text("not a png")
    doc = json.loads((two_runs / "a" / "results.json").read_text())
    rel = os.path.relpath(secret, two_runs / "a")
    doc["figures"] = ["line.png", rel, str(secret), "link.png", "notes.png", "../b/summary.md"]
    (two_runs / "a" / "results.json").write_text(json.dumps(doc))
    page = render_report(two_runs)
    encoded = base64.b64encode(secret.read_bytes()).decode()
    assert encoded[:40] not in page
    assert page.count("data:image/png;base64,") == 1  # line.png only
    assert page.count("it is outside the run folder") == 4
    assert "it is not a PNG file" in page
    secret.unlink()


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{broken", "cannot be read as JSON"),
        ("[1, 2]", "a JSON object is expected"),
        ("[" * 50_000 + "]" * 50_000, "nested too deeply"),
        ('{"experiment": "x", "figures": "a.png"}', "field 'figures' must be a list"),
        ('{"experiment": "x", "key_numbers": [1]}', "field 'key_numbers' must be a dict"),
        ('{"experiment": "x", "figures": [3]}', "a figure entry must be a file name"),
    ],
)
def test_malformed_results_json_is_a_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, message: str
) -> None:
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "results.json").write_text(content)
    with pytest.raises(DataFormatError, match=message):
        render_report(tmp_path)
    assert main(["report", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("frugalrl: error: ") and err.count("\n") == 1
    assert not (tmp_path / "report.html").exists()


def _png(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2, 2))
    ax.plot([0, 1], [1, 0])
    fig.savefig(path)
    plt.close(fig)


def test_irl_and_transfer_results_get_their_sections(tmp_path: Path) -> None:
    """results.json in the layouts ``frugalrl irl`` and ``frugalrl transfer`` write (the slow
    test below runs both commands for real)."""
    irl, tl = tmp_path / "irl", tmp_path / "tl"
    irl.mkdir()
    tl.mkdir()
    _png(irl / "history.png")
    _png(tl / "errors.png")
    irl_doc = {
        "theta": [0.05, 0.95],
        "reward_feature_names": ["-s²-a²", "Q"],
        "gamma": 0.0,
        "eta": [-0.575],
        "value": 3.9e-6,
        "multiplier": "inf",
        "converged": True,
        "stop_reason": "gtol",
        "n_iterations": 3,
        "grid_argmin": {"gamma": 0.0, "theta": [0.0, 1.0], "value": 1e-5},
        "data": {"data": "demo.npz", "n_lstd": 200},
        "config": {"solver": {"seed": 7}},
        "files": ["irl_result.json", "irl_result.npz", "history.png", "summary.md"],
    }
    (irl / "results.json").write_text(json.dumps(irl_doc))
    err = {"median": 0.01, "q25": 0.005, "q75": 0.02, "mean": 0.012}
    tl_doc = {
        "command": "frugalrl transfer",
        "seed": 3,
        "target": {"origin": "tgt.npz", "rows": 40, "train_rows": 32, "held_out_rows": 8},
        "sources": [{"origin": "src.npz", "rows": 60, "name": "src"}],
        "errors": {"persistence": err, "linear LS": err, "target only": err, "target + src": err},
        "best_model": "target + src",
        "beats_persistence": {"target only": False, "target + src": True},
        "beats_linear": {"target only": False, "target + src": True},
        "transfer_helps": {"target + src": True},
        "outputs": {"figure": "errors.png"},
        "seconds": 2.5,
    }
    (tl / "results.json").write_text(json.dumps(tl_doc))
    page = render_report(tmp_path)
    rows = page[: page.index('<h2 id="run-0"')].split("</tr>")[1:-1]
    assert "frugalrl irl" in rows[0] and "§3.4" in rows[0] and "<td>7</td>" in rows[0]
    assert "frugalrl transfer" in rows[1] and "<td>3</td>" in rows[1] and "2.5 s" in rows[1]
    irl_part = page[page.index('<h2 id="run-0"') : page.index('<h2 id="run-1"')]
    assert "γ* (discount to learn with)" in irl_part and "[0.05, 0.95]" in irl_part
    assert irl_part.count("data:image/png;base64,") == 1
    tl_part = page[page.index('<h2 id="run-1"') :]
    assert "linear LS" in tl_part and "best model" in tl_part and "tgt.npz" in tl_part
    assert tl_part.count("data:image/png;base64,") == 1


@pytest.mark.slow
def test_irl_and_transfer_outputs_are_rendered(tmp_path: Path) -> None:
    """The outputs of ``frugalrl irl`` and ``frugalrl transfer``, run through the CLI on tiny
    inputs, get their own sections and rows."""
    from frugalrl.data import Triplets, save_npz
    from frugalrl.irl.entry import write_scalar_lqg_demo

    write_scalar_lqg_demo(tmp_path / "demo.npz")
    cfg = tmp_path / "irl.toml"
    cfg.write_text(IRL_TOML, encoding="utf-8")
    assert main(["irl", "--config", str(cfg), "--out", str(tmp_path / "runs" / "irl")]) == 0
    rng = np.random.default_rng(0)
    for name, n, d in (("src", 60, 3), ("tgt", 40, 2)):
        s, a = rng.uniform(-1, 1, (n, d)), rng.uniform(-1, 1, (n, 1))
        save_npz(tmp_path / f"{name}.npz", Triplets(s, a, 0.9 * s + 0.1 * a))
    sets = [x for k, v in TRANSFER_TINY.items() for x in ("--set", f"{k}={v}")]
    argv = ["transfer", "--source", str(tmp_path / "src.npz"), "--target"]
    argv += [str(tmp_path / "tgt.npz"), "--out", str(tmp_path / "runs" / "tl"), "--no-progress"]
    assert main([*argv, *sets]) == 0
    page = render_report(tmp_path / "runs")
    rows = page[: page.index('<h2 id="run-0"')].split("</tr>")[1:-1]
    assert "frugalrl irl" in rows[0] and "§3.4" in rows[0]
    assert "frugalrl transfer" in rows[1] and "§4.3" in rows[1] and " s</td>" in rows[1]
    irl = page[page.index('<h2 id="run-0"') : page.index('<h2 id="run-1"')]
    assert "γ* (discount to learn with)" in irl and "stop reason" in irl
    assert irl.count("data:image/png;base64,") >= 1  # history.png (and the landscape)
    tl = page[page.index('<h2 id="run-1"') :]
    assert "persistence" in tl and "linear LS" in tl and "best model" in tl
    assert tl.count("data:image/png;base64,") == 1  # errors.png


IRL_TOML = """
[data]
path = "demo.npz"

[reward_features]
name = "frugalrl.irl.entry:lqg_reward_features"
A = 1.0
B = 1.0
Q = 1.0
R = 1.0

[q_features]
name = "quadratic"

[solver]
n_gammas = 8
n_thetas = 6
"""

TRANSFER_TINY = {
    "autoencoder.epochs": "1",
    "adversarial_iterations": "1",
    "transition.train.epochs": "2",
    "discriminator_pretrain.epochs": "1",
    "discriminator_adversarial.epochs": "1",
}
