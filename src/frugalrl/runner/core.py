"""Run an experiment's units on a backend, store each as it finishes, then write its outputs.

Backends: ``serial`` (in this process), ``local`` (a process pool of ``workers`` processes, each
with its own torch thread setting) and ``ray`` (Ray tasks on a local Ray started here or on the
cluster at ``ray_address``; needs ``pip install 'frugalrl[ray]'``). A unit's randomness depends only
on the experiment name, its key and its seed, so every backend gives identical results.

The output folder is locked for the whole run (:class:`~frugalrl.runner.RunStore`); a run that
fails before it saved a unit leaves the folder as it found it. Local-pool
workers end with the parent even when it is killed (:mod:`frugalrl.runner.workers`), and an
interrupted run (Ctrl-C, an error in a unit) stops its workers instead of waiting for the queue.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import platform
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Any, Literal

import numpy as np
from tqdm.auto import tqdm

from frugalrl._io import atomic_write_bytes, atomic_write_text, to_jsonable
from frugalrl._prose import markdown_prose
from frugalrl.config import memory_guard
from frugalrl.errors import ConfigError, FrugalError, OutputError
from frugalrl.experiments.base import (
    PRESETS,
    Experiment,
    Outcome,
    Preset,
    Unit,
    UnitContext,
    UnitResult,
    get_experiment,
    unit_seed_sequence,
    verdict_label,
)
from frugalrl.experiments.config import config_from_dict, config_hash, config_to_dict
from frugalrl.runner.store import RunStore
from frugalrl.runner.workers import init_worker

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
    with memory_guard(f"unit {unit.key} of {name}"):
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
    preset: Preset = "full"
    """The preset of the run (``"quick"`` verdicts are only indicative)."""
    verdict: str = ""
    """The verdict written to the outputs (:func:`~frugalrl.experiments.base.verdict_label`)."""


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
    preset: Preset | None = None,
) -> RunSummary:
    """Run experiment ``name`` with ``config`` into ``out_dir`` and write its outputs.

    Args:
        seeds: run seeds; default ``range(experiment.default_seeds)``.
        preset: ``"quick"`` or ``"full"``, recorded in the manifest, ``results.json``,
            ``summary.md`` and the report; a quick run's verdict is only "indicative". Default:
            ``"quick"`` when ``config`` equals the experiment's quick preset (and, for a quick
            preset that only cuts the seeds, no more than its seeds are run), else ``"full"``.
        backend: ``"serial"``, ``"local"`` (process pool) or ``"ray"``.
        workers: processes (local) or CPUs for a local Ray; default: the number of cores.
        resume: skip units already stored in ``out_dir``.
        force: discard what ``out_dir`` holds and start again.
        threads_per_worker: torch/OpenMP threads in each worker.
    """
    start = time.perf_counter()
    exp = get_experiment(name)
    plan = _check_run_args(
        exp,
        name,
        config,
        seeds,
        backend=backend,
        workers=workers,
        threads_per_worker=threads_per_worker,
        preset=preset,
        resume=resume,
        ray_address=ray_address,
        progress=progress,
    )
    units = exp.units(config, plan.seeds)
    _check_units(units)
    cfg_dict = config_to_dict(config)
    store = RunStore(out_dir)
    manifest = _new_manifest(exp, name, config, cfg_dict, plan)
    previous = store.open(manifest, resume=resume, force=force)
    sessions = _past_sessions(previous, store.root)
    outcome, n_computed = _run_guarded(
        exp, config, cfg_dict, units, store, manifest, plan, start=start, sessions=sessions
    )
    return RunSummary(
        out_dir=Path(out_dir),
        outcome=outcome,
        n_units=len(units),
        n_computed=n_computed,
        seconds=time.perf_counter() - start,
        preset=plan.preset,
        verdict=verdict_label(outcome.reproduced, plan.preset),
    )


@dataclass(frozen=True)
class _RunPlan:
    """The checked arguments of :func:`run_experiment`."""

    seeds: list[int]
    """The run seeds (at least one)."""
    workers: int
    """Processes (local) or CPUs for a local Ray (at least one)."""
    preset: Preset
    """The preset recorded for the run (given or detected)."""
    backend: Backend
    """Where the units run."""
    threads_per_worker: int
    """Torch/OpenMP threads in each worker (at least one)."""
    resume: bool
    """Skip units already stored in the output folder."""
    ray_address: str | None
    """Address of an existing Ray cluster (``None``: a local Ray)."""
    progress: bool
    """Show a progress bar."""


def _check_run_args(
    exp: Experiment,
    name: str,
    config: Any,
    seeds: Sequence[int] | None,
    *,
    backend: Backend,
    workers: int | None,
    threads_per_worker: int,
    preset: Preset | None,
    resume: bool,
    ray_address: str | None,
    progress: bool,
) -> _RunPlan:
    """Check the arguments of :func:`run_experiment` (in this order: config type, seeds,
    backend, workers, threads, preset), filling in the default seeds, workers and preset."""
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
    if threads_per_worker < 1:
        raise ConfigError(f"threads_per_worker must be >= 1, got {threads_per_worker}")
    if preset is None:
        preset = _detect_preset(exp, config, len(seeds))
    if preset not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; use one of {', '.join(PRESETS)}")
    return _RunPlan(
        seeds=seeds,
        workers=workers,
        preset=preset,
        backend=backend,
        threads_per_worker=threads_per_worker,
        resume=resume,
        ray_address=ray_address,
        progress=progress,
    )


def _run_guarded(
    exp: Experiment,
    config: Any,
    cfg_dict: dict[str, Any],
    units: list[Unit],
    store: RunStore,
    manifest: dict[str, Any],
    plan: _RunPlan,
    *,
    start: float,
    sessions: list[dict[str, Any]],
) -> tuple[Outcome, int]:
    """:func:`_run_locked` in the opened ``store``, which is closed after it (and discarded if
    it failed); a failure after units were saved first records the unfinished session."""
    timed: list[bool] = []  # set once the manifest holds this session's timing
    failed = True
    try:
        outcome, n_computed = _run_locked(
            exp,
            config,
            cfg_dict,
            units,
            store,
            manifest,
            resume=plan.resume,
            backend=plan.backend,
            workers=plan.workers,
            ray_address=plan.ray_address,
            progress=plan.progress,
            threads_per_worker=plan.threads_per_worker,
            start=start,
            sessions=sessions,
            timed=timed,
        )
        failed = False
    except BaseException:
        _record_unfinished_session(store, manifest, start, sessions, timed)
        raise
    finally:
        # A run that fails before it saved a unit removes what it created (the manifest, an
        # empty units/, the folder), so the corrected rerun is not refused.
        store.close(discard=failed)
    return outcome, n_computed


def _new_manifest(
    exp: Experiment, name: str, config: Any, cfg_dict: dict[str, Any], plan: _RunPlan
) -> dict[str, Any]:
    """The manifest of a new session of the run: what is run, and where and when."""
    return {
        "experiment": name,
        "config": cfg_dict,
        "config_hash": config_hash(config),
        "preset": plan.preset,
        "overrides": _overrides(exp, config, plan.preset),
        "seeds": plan.seeds,
        "default_seeds": exp.quick_seeds if plan.preset == "quick" else exp.default_seeds,
        **_provenance(),
    }


def _record_unfinished_session(
    store: RunStore,
    manifest: Mapping[str, Any],
    start: float,
    sessions: list[dict[str, Any]],
    timed: list[bool],
) -> None:
    """After a failure: if units were saved, or earlier sessions are on record (a resume), and
    the manifest does not hold this session's timing yet, record the session, unfinished, so its
    time counts and a resume interrupted before its first unit keeps the earlier sessions' time;
    errors are ignored."""
    if (store.n_saved or sessions) and not timed:
        with contextlib.suppress(Exception):
            session = _session(manifest, start, store.n_saved, finished=False)
            store.write_manifest({**manifest, **_timing([*sessions, session])})


def _session(
    manifest: Mapping[str, Any], start: float, n_computed: int, *, finished: bool = True
) -> dict[str, Any]:
    """One session of a run (the first, or one ``--resume``): when it started, its wall time."""
    session: dict[str, Any] = {
        "started": manifest.get("time"),
        "wall_seconds": round(time.perf_counter() - start, 3),
        "n_computed": int(n_computed),
    }
    if not finished:
        session["finished"] = False
    return session


def _timing(sessions: list[dict[str, Any]]) -> dict[str, Any]:
    """The run's wall time: the sum over its sessions, so a ``--resume`` that only re-aggregates
    adds its few seconds to the original run's time instead of replacing it."""
    total = sum(float(s.get("wall_seconds") or 0.0) for s in sessions)
    return {
        "wall_seconds": round(total, 3),
        "session_wall_seconds": sessions[-1]["wall_seconds"],
        "sessions": sessions,
    }


def _past_sessions(previous: Mapping[str, Any] | None, root: Path) -> list[dict[str, Any]]:
    """The sessions of the run a ``--resume`` continues, from its stored manifest. A manifest
    written before sessions were kept (issue 20) holds no timing; its last finished session's wall
    time is then read from the folder's ``results.json``, if that belongs to the same config."""
    if previous is None:
        return []
    stored = previous.get("sessions")
    if isinstance(stored, list):
        return [dict(s) for s in stored if isinstance(s, Mapping)]
    path = root / "results.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8")) if path.is_file() else None
    except (OSError, ValueError):
        doc = None
    prov = doc.get("provenance") if isinstance(doc, dict) else None
    wall = doc.get("wall_seconds") if isinstance(doc, dict) else None
    if (
        not isinstance(prov, dict)
        or prov.get("config_hash") != previous.get("config_hash")
        or not isinstance(wall, int | float)
    ):
        return []
    return [
        {
            "started": prov.get("time"),
            "wall_seconds": float(wall),
            "n_computed": prov.get("n_computed"),
            "source": "results.json of a session before issue 20 (earlier sessions not counted)",
        }
    ]


def _detect_preset(exp: Experiment, config: Any, n_seeds: int) -> Preset:
    """``"quick"`` for the quick preset's config, or, when the quick preset changes no field,
    for the thesis config run on no more than the quick preset's number of seeds."""
    try:
        from frugalrl.experiments.config import resolve_config

        quick: Any = resolve_config(exp.config_cls, preset=exp.quick)
    except (FrugalError, ImportError, TypeError):
        return "full"
    if config_to_dict(quick) != config_to_dict(config):
        return "full"
    if exp.quick:
        return "quick"
    return "quick" if n_seeds <= exp.quick_seeds < exp.default_seeds else "full"


def _overrides(exp: Experiment, config: Any, preset: Preset) -> dict[str, Any]:
    """Fields of ``config`` that differ from the preset's own values (what ``--set`` changed)."""
    try:
        from frugalrl.experiments.config import resolve_config

        base = config_to_dict(
            resolve_config(exp.config_cls, preset=exp.quick if preset == "quick" else None)
        )
    except (FrugalError, ImportError, TypeError):
        return {}
    now = config_to_dict(config)
    return {k: v for k, v in now.items() if base.get(k, object()) != v}


def _terminate_pool(pool: ProcessPoolExecutor) -> None:
    """Stop a pool now: cancel what is queued and end the running workers (by default leaving a
    ``with ProcessPoolExecutor`` block waits for every queued unit)."""
    procs = list(getattr(pool, "_processes", {}).values())  # no public API for this
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    for proc in procs:
        proc.join(timeout=5)
        if proc.is_alive():
            proc.kill()


def _run_locked(
    exp: Experiment,
    config: Any,
    cfg_dict: dict[str, Any],
    units: list[Unit],
    store: RunStore,
    manifest: dict[str, Any],
    *,
    resume: bool,
    backend: Backend,
    workers: int,
    ray_address: str | None,
    progress: bool,
    threads_per_worker: int,
    start: float,
    sessions: list[dict[str, Any]],
    timed: list[bool],
) -> tuple[Outcome, int]:
    """Run the units not already stored (all of them without ``resume``) on ``backend``, saving
    each as it finishes, then aggregate and write the timed manifest and the outputs; returns
    the outcome and the number of units computed now. ``timed`` gets an entry once the manifest
    holds this session's timing."""
    results, todo = _split_stored(units, store, resume=resume)

    def finish(unit: Unit, result: UnitResult, seconds: float) -> None:
        store.save_unit(
            unit.key, result, {"seed": unit.seed, "params": dict(unit.params), "seconds": seconds}
        )
        results[unit.key] = result

    bar = tqdm(
        total=len(units),
        initial=len(units) - len(todo),
        desc=exp.name,
        unit="unit",
        disable=not progress,
        leave=False,
    )
    try:
        _compute_units(
            exp.name,
            cfg_dict,
            todo,
            finish,
            bar,
            backend=backend,
            workers=workers,
            ray_address=ray_address,
            progress=progress,
            threads_per_worker=threads_per_worker,
        )
    finally:
        bar.close()

    ordered = {u.key: results[u.key] for u in units}
    outcome = exp.aggregate(config, ordered)
    timing = _run_timing(units, store, manifest, start, sessions, n_computed=len(todo))
    store.write_manifest({**manifest, **timing})
    timed.append(True)
    write_outcome(exp, config, outcome, store.root, {**manifest, **timing})
    return outcome, len(todo)


def _split_stored(
    units: list[Unit], store: RunStore, *, resume: bool
) -> tuple[dict[str, UnitResult], list[Unit]]:
    """The results already stored (by key; none without ``resume``) and the units to compute."""
    results: dict[str, UnitResult] = {}
    todo: list[Unit] = []
    for unit in units:
        stored = store.load_unit(unit.key) if resume else None
        if stored is None:
            todo.append(unit)
        else:
            results[unit.key] = stored
    return results, todo


_Finish = Callable[[Unit, UnitResult, float], None]


def _compute_units(
    name: str,
    cfg_dict: dict[str, Any],
    todo: list[Unit],
    finish: _Finish,
    bar: Any,
    *,
    backend: Backend,
    workers: int,
    ray_address: str | None,
    progress: bool,
    threads_per_worker: int,
) -> None:
    """Compute ``todo`` on ``backend`` (in this process when serial, or local with one worker
    or at most one unit), calling ``finish`` and advancing ``bar`` as each unit finishes."""
    if backend == "serial" or (backend == "local" and (workers == 1 or len(todo) <= 1)):
        for unit in todo:
            res, secs = run_unit_by_name(
                name, cfg_dict, unit, threads=threads_per_worker, progress=progress
            )
            finish(unit, res, secs)
            bar.update(1)
    elif backend == "local":
        _compute_on_pool(name, cfg_dict, todo, finish, bar, workers, threads_per_worker)
    else:
        _compute_on_ray(name, cfg_dict, todo, finish, bar, ray_address, workers, threads_per_worker)


def _compute_on_pool(
    name: str,
    cfg_dict: dict[str, Any],
    todo: list[Unit],
    finish: _Finish,
    bar: Any,
    workers: int,
    threads_per_worker: int,
) -> None:
    """Compute ``todo`` on a local pool of spawned workers; an error or interrupt stops them."""
    pool = ProcessPoolExecutor(
        max_workers=min(workers, len(todo)),
        mp_context=get_context("spawn"),
        initializer=init_worker,
        initargs=(os.getpid(), threads_per_worker),
    )
    try:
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
    except BaseException:
        _terminate_pool(pool)
        raise
    pool.shutdown(wait=True)


def _compute_on_ray(
    name: str,
    cfg_dict: dict[str, Any],
    todo: list[Unit],
    finish: _Finish,
    bar: Any,
    ray_address: str | None,
    workers: int,
    threads_per_worker: int,
) -> None:
    """Compute ``todo`` as Ray tasks (:func:`_ray_runner` connects or starts Ray)."""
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


def _run_timing(
    units: list[Unit],
    store: RunStore,
    manifest: Mapping[str, Any],
    start: float,
    sessions: list[dict[str, Any]],
    *,
    n_computed: int,
) -> dict[str, Any]:
    """The timing fields of the finished run's manifest: its sessions (this one included), the
    summed wall time of its units as stored, and its unit counts."""
    unit_seconds = 0.0
    for u in units:
        meta = store.unit_meta(u.key) or {}
        took = meta.get("seconds")
        unit_seconds += float(took) if isinstance(took, int | float) else 0.0
    return {
        **_timing([*sessions, _session(manifest, start, n_computed)]),
        "unit_seconds": round(unit_seconds, 3),
        "n_units": len(units),
        "n_computed": n_computed,
    }


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|")


def write_outcome(
    exp: Experiment, config: Any, outcome: Outcome, out_dir: Path, manifest: Mapping[str, Any]
) -> None:
    """Write one PNG per figure, one CSV per table, ``summary.md`` and ``results.json``.

    Every file is rendered in memory first, so an output that cannot be serialized (e.g. nested
    too deeply) writes nothing; ``results.json`` is written last. ``manifest["preset"]`` decides
    the verdict (:func:`~frugalrl.experiments.base.verdict_label`).
    """
    plt = _pyplot()
    preset: Preset = manifest.get("preset", "full")
    verdict = verdict_label(outcome.reproduced, preset)
    files: dict[str, bytes] = {}
    figure_files = _render_figures(plt, outcome, files)
    table_files = _render_tables(outcome, files)
    seeds = list(manifest.get("seeds", []))
    doc = {
        "experiment": exp.name,
        "title": exp.title,
        "thesis_ref": exp.thesis_ref,
        "claim": exp.claim,
        "measured": outcome.measured,
        "preset": preset,
        "verdict": verdict,
        # A quick run reproduces nothing: its yes/no is kept as claim_met only.
        "reproduced": outcome.reproduced if preset == "full" else None,
        "claim_met": outcome.reproduced,
        "seeds": seeds,
        "wall_seconds": manifest.get("wall_seconds"),
        "key_numbers": outcome.key_numbers,
        "results": outcome.results,
        "notes": outcome.notes,
        "figures": figure_files,
        "tables": table_files,
        "config": config_to_dict(config),
        "provenance": {k: v for k, v in manifest.items() if k != "config"},
    }
    try:
        results_text = json.dumps(to_jsonable(doc), indent=2, allow_nan=False) + "\n"
    except (TypeError, ValueError) as exc:
        raise OutputError(f"the results of {exp.name} cannot be written as JSON: {exc}") from None
    lines = _summary_lines(exp, outcome, manifest, preset, verdict, seeds, figure_files)
    files["summary.md"] = ("\n".join(lines) + "\n").encode()
    for fname, data in files.items():
        atomic_write_bytes(out_dir / fname, data)
    atomic_write_text(out_dir / "results.json", results_text)


def _pyplot() -> Any:
    """``matplotlib.pyplot`` on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _render_figures(plt: Any, outcome: Outcome, files: dict[str, bytes]) -> list[str]:
    """Render each figure of ``outcome`` as PNG bytes into ``files`` (closing it with
    ``plt``); returns the file names in order."""
    figure_files = []
    for fname, fig in outcome.figures.items():
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
        plt.close(fig)
        files[f"{fname}.png"] = buf.getvalue()
        figure_files.append(f"{fname}.png")
    return figure_files


def _render_tables(outcome: Outcome, files: dict[str, bytes]) -> list[str]:
    """Render each table of ``outcome`` as CSV bytes into ``files``; returns the file names."""
    table_files = []
    for tname, (header, rows) in outcome.tables.items():
        sio = io.StringIO()
        writer = csv.writer(sio)
        writer.writerow(list(header))
        for row in rows:
            writer.writerow([to_jsonable(v) for v in row])
        files[f"{tname}.csv"] = sio.getvalue().encode()
        table_files.append(f"{tname}.csv")
    return table_files


def _summary_lines(
    exp: Experiment,
    outcome: Outcome,
    manifest: Mapping[str, Any],
    preset: Preset,
    verdict: str,
    seeds: list[Any],
    figure_files: list[str],
) -> list[str]:
    """The lines of ``summary.md``: claim, measured, verdict, preset, key numbers, notes,
    figures and a closing line of config hash, wall time and version."""
    lines = [
        f"# {exp.title} ({exp.thesis_ref})",
        "",
        f"**Thesis claim.** {exp.claim}",
        "",
        *markdown_prose("Measured", outcome.measured),
        "",
        f"**Verdict.** {verdict}",
        "",
        _preset_line(manifest, preset, seeds),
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
    lines += ["", _footer_line(manifest, preset, seeds)]
    return lines


def _preset_line(manifest: Mapping[str, Any], preset: Preset, seeds: list[Any]) -> str:
    """The ``**Preset.**`` line of ``summary.md``: preset, seeds, the thesis's number of runs
    when a full run has fewer, and the overrides."""
    return (
        f"**Preset.** {preset}"
        + (
            " (a small, fast configuration: its numbers are indicative, not a reproduction)"
            if preset == "quick"
            else ""
        )
        + f"; seeds {seeds}"
        + (
            f" (the thesis's setting has {manifest.get('default_seeds')} runs)"
            if preset == "full"
            and isinstance(manifest.get("default_seeds"), int)
            and len(seeds) < manifest["default_seeds"]
            else ""
        )
        + (f"; overrides {manifest.get('overrides')}" if manifest.get("overrides") else "")
        + "."
    )


def _footer_line(manifest: Mapping[str, Any], preset: Preset, seeds: list[Any]) -> str:
    """The last line of ``summary.md``: config hash, preset, seeds, wall time (and sessions)
    when known, and the frugalrl version."""
    wall = manifest.get("wall_seconds")
    return (
        f"Config hash `{manifest.get('config_hash')}`, preset {preset}, seeds {seeds}, "
        + (f"wall time {float(wall):.1f} s" if isinstance(wall, int | float) else "")
        + (
            f" over {len(manifest['sessions'])} sessions"
            if isinstance(wall, int | float) and len(manifest.get("sessions") or ()) > 1
            else ""
        )
        + (", " if isinstance(wall, int | float) else "")
        + f"frugalrl {manifest.get('frugalrl_version')}."
    )
