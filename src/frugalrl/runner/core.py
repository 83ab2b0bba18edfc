"""Run an experiment's units on a backend, store each as it finishes, then write its outputs.

Backends: ``serial`` (in this process), ``local`` (a process pool of ``workers`` processes, each
with its own torch thread setting) and ``ray`` (Ray tasks on a local Ray started here or on the
cluster at ``ray_address``; needs ``pip install 'frugalrl[ray]'``). A unit's randomness depends only
on the experiment name, its key and its seed, so every backend gives identical results.
"""

from __future__ import annotations

import csv
import io
import os
import platform
import sys
import time
from collections.abc import Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Literal

import numpy as np
from tqdm.auto import tqdm

from frugalrl._io import atomic_write_bytes, atomic_write_json, atomic_write_text, to_jsonable
from frugalrl.errors import ConfigError
from frugalrl.experiments.base import (
    Experiment,
    Outcome,
    Unit,
    UnitContext,
    UnitResult,
    get_experiment,
    unit_seed_sequence,
)
from frugalrl.experiments.config import config_from_dict, config_hash, config_to_dict
from frugalrl.runner.store import RunStore

__all__ = ["Backend", "RunSummary", "run_experiment", "run_unit_by_name", "write_outcome"]

Backend = Literal["serial", "local", "ray"]


def _set_threads(threads: int) -> None:
    # torch reads OMP_NUM_THREADS when it is first imported; set it now if already imported.
    os.environ["OMP_NUM_THREADS"] = str(threads)
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(threads)


def run_unit_by_name(
    name: str,
    config_dict: Mapping[str, Any],
    unit: Unit,
    *,
    threads: int = 1,
    progress: bool = False,
) -> tuple[UnitResult, float]:
    """Run one unit of experiment ``name`` (the worker entry point of every backend).

    Returns the result and the wall time in seconds.
    """
    _set_threads(threads)
    exp = get_experiment(name)
    config: Any = config_from_dict(exp.config_cls, config_dict)
    seq = unit_seed_sequence(name, unit)
    ctx = UnitContext(
        rng=np.random.default_rng(seq),
        seed=int(seq.generate_state(1)[0]),
        progress=progress,
    )
    start = time.perf_counter()
    result = exp.run_unit(config, unit, ctx)
    return result, time.perf_counter() - start


@dataclass(frozen=True)
class RunSummary:
    """What :func:`run_experiment` did."""

    out_dir: Path
    """Where the outputs are."""
    outcome: Outcome
    """The aggregated outcome."""
    n_units: int
    """Number of units of the run."""
    n_computed: int
    """Units computed now (the rest were resumed from disk)."""
    seconds: float
    """Wall time of the whole run."""


def _provenance() -> dict[str, Any]:
    from frugalrl import __version__

    return {
        "frugalrl_version": __version__,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "platform": platform.platform(),
        "time": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def _check_units(units: Sequence[Unit]) -> None:
    keys = [u.key for u in units]
    if len(set(keys)) != len(keys):
        raise ConfigError("the experiment produced duplicate unit keys")
    if not units:
        raise ConfigError("the experiment has no units for this config")


def _probe_ray_address(address: str, timeout: float = 5.0) -> None:
    """Fail fast on an unreachable ``host:port`` (Ray itself retries for minutes)."""
    import socket

    target = address.removeprefix("ray://")
    host, sep, port = target.rpartition(":")
    if not sep or not port.isdigit():
        if address == "auto":
            return
        raise ConfigError(
            f"--ray-address must be host:port, ray://host:port or auto, got {address!r}"
        )
    try:
        with socket.create_connection((host, int(port)), timeout=timeout):
            pass
    except OSError as exc:
        raise ConfigError(f"cannot connect to Ray at {address}: {exc}") from None


def _ray_runner(address: str | None, workers: int) -> Any:
    try:
        import ray
    except ImportError:
        raise ConfigError("the ray backend needs Ray: pip install 'frugalrl[ray]'") from None
    if not ray.is_initialized():
        if address:
            _probe_ray_address(address)
        try:
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                # A private local cluster on the loopback interface only.
                ray.init(
                    num_cpus=workers,
                    log_to_driver=False,
                    include_dashboard=False,
                    _node_ip_address="127.0.0.1",
                )
        except Exception as exc:  # ray raises ConnectionError, RuntimeError, ...
            raise ConfigError(f"cannot connect to Ray at {address or 'local'}: {exc}") from None
    return ray


def run_experiment(
    name: str,
    config: Any,
    out_dir: str | os.PathLike[str],
    *,
    seeds: Sequence[int] | None = None,
    backend: Backend = "local",
    workers: int | None = None,
    ray_address: str | None = None,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
    threads_per_worker: int = 1,
) -> RunSummary:
    """Run experiment ``name`` with ``config`` into ``out_dir`` and write its outputs.

    Args:
        seeds: run seeds; default ``range(experiment.default_seeds)``.
        backend: ``"serial"``, ``"local"`` (process pool) or ``"ray"``.
        workers: processes (local) or CPUs for a local Ray; default: the number of cores.
        resume: skip units already stored in ``out_dir``.
        force: discard what ``out_dir`` holds and start again.
        threads_per_worker: torch/OpenMP threads in each worker.
    """
    start = time.perf_counter()
    exp = get_experiment(name)
    if not isinstance(config, exp.config_cls):
        raise ConfigError(f"{name} takes a {exp.config_cls.__name__}, got {type(config).__name__}")
    seeds = list(range(exp.default_seeds)) if seeds is None else [int(s) for s in seeds]
    if not seeds:
        raise ConfigError("at least one seed is needed")
    if backend not in ("serial", "local", "ray"):
        raise ConfigError(f"unknown backend {backend!r}; use serial, local or ray")
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers < 1:
        raise ConfigError(f"--workers must be >= 1, got {workers}")
    units = exp.units(config, seeds)
    _check_units(units)
    cfg_dict = config_to_dict(config)
    store = RunStore(out_dir)
    manifest = {
        "experiment": name,
        "config": cfg_dict,
        "config_hash": config_hash(config),
        "seeds": seeds,
        **_provenance(),
    }
    store.open(manifest, resume=resume, force=force)

    results: dict[str, UnitResult] = {}
    todo: list[Unit] = []
    for unit in units:
        stored = store.load_unit(unit.key) if resume else None
        if stored is None:
            todo.append(unit)
        else:
            results[unit.key] = stored

    def finish(unit: Unit, result: UnitResult, seconds: float) -> None:
        store.save_unit(
            unit.key, result, {"seed": unit.seed, "params": dict(unit.params), "seconds": seconds}
        )
        results[unit.key] = result

    bar = tqdm(
        total=len(units),
        initial=len(units) - len(todo),
        desc=name,
        unit="unit",
        disable=not progress,
        leave=False,
    )
    try:
        if backend == "serial" or (backend == "local" and (workers == 1 or len(todo) <= 1)):
            for unit in todo:
                res, secs = run_unit_by_name(
                    name, cfg_dict, unit, threads=threads_per_worker, progress=progress
                )
                finish(unit, res, secs)
                bar.update(1)
        elif backend == "local":
            ctx = get_context("spawn")
            with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx) as pool:
                pending: dict[Future[tuple[UnitResult, float]], Unit] = {
                    pool.submit(run_unit_by_name, name, cfg_dict, u, threads=threads_per_worker): u
                    for u in todo
                }
                while pending:
                    done, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in done:
                        unit = pending.pop(fut)
                        res, secs = fut.result()
                        finish(unit, res, secs)
                        bar.update(1)
        else:
            ray = _ray_runner(ray_address, workers)
            remote = ray.remote(num_cpus=threads_per_worker)(run_unit_by_name)
            refs = {remote.remote(name, cfg_dict, u, threads=threads_per_worker): u for u in todo}
            while refs:
                done, _ = ray.wait(list(refs), num_returns=1)
                for ref in done:
                    unit = refs.pop(ref)
                    res, secs = ray.get(ref)
                    finish(unit, res, secs)
                    bar.update(1)
    finally:
        bar.close()

    ordered = {u.key: results[u.key] for u in units}
    outcome = exp.aggregate(config, ordered)
    write_outcome(exp, config, outcome, Path(out_dir), manifest)
    return RunSummary(
        out_dir=Path(out_dir),
        outcome=outcome,
        n_units=len(units),
        n_computed=len(todo),
        seconds=time.perf_counter() - start,
    )


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|")


def write_outcome(
    exp: Experiment, config: Any, outcome: Outcome, out_dir: Path, manifest: Mapping[str, Any]
) -> None:
    """Write ``results.json``, one CSV per table, one PNG per figure and ``summary.md``."""
    import matplotlib

    matplotlib.use("Agg")
    figure_files = []
    for fname, fig in outcome.figures.items():
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
        atomic_write_bytes(out_dir / f"{fname}.png", buf.getvalue())
        figure_files.append(f"{fname}.png")
        import matplotlib.pyplot as plt

        plt.close(fig)
    table_files = []
    for tname, (header, rows) in outcome.tables.items():
        sio = io.StringIO()
        writer = csv.writer(sio)
        writer.writerow(list(header))
        for row in rows:
            writer.writerow([to_jsonable(v) for v in row])
        atomic_write_text(out_dir / f"{tname}.csv", sio.getvalue())
        table_files.append(f"{tname}.csv")
    doc = {
        "experiment": exp.name,
        "title": exp.title,
        "thesis_ref": exp.thesis_ref,
        "claim": exp.claim,
        "measured": outcome.measured,
        "reproduced": outcome.reproduced,
        "key_numbers": outcome.key_numbers,
        "results": outcome.results,
        "notes": outcome.notes,
        "figures": figure_files,
        "tables": table_files,
        "config": config_to_dict(config),
        "provenance": {k: v for k, v in manifest.items() if k != "config"},
    }
    atomic_write_json(out_dir / "results.json", to_jsonable(doc))
    verdict = {True: "reproduced", False: "NOT reproduced", None: "see measured outcome"}[
        outcome.reproduced
    ]
    lines = [
        f"# {exp.title} ({exp.thesis_ref})",
        "",
        f"**Thesis claim.** {exp.claim}",
        "",
        f"**Measured.** {outcome.measured}",
        "",
        f"**Verdict.** {verdict}",
        "",
    ]
    if outcome.key_numbers:
        lines += ["| quantity | value |", "|---|---|"]
        lines += [
            f"| {_md_cell(k)} | {_md_cell(_fmt(v))} |" for k, v in outcome.key_numbers.items()
        ]
        lines.append("")
    if outcome.notes:
        lines += ["**Notes.** " + outcome.notes, ""]
    lines += [f"![{f}]({f})" for f in figure_files]
    lines += [
        "",
        f"Config hash `{manifest.get('config_hash')}`, seeds {manifest.get('seeds')}, "
        f"frugalrl {manifest.get('frugalrl_version')}.",
    ]
    atomic_write_text(out_dir / "summary.md", "\n".join(lines) + "\n")
