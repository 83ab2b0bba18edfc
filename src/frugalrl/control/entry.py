"""The ``frugalrl control`` command: model-predictive control of a real system from a learned
model of it (issue 16; ``docs/control.md``).

``frugalrl control --env ENV_ID (--model DIR | --data T.npz) [--planner mppi|cem] [--shaping NAME]
[--episodes N] [--seed S] [--out DIR] [--set FIELD=VALUE …] [--config FILE.toml]``;
:func:`run_control` is the same in Python.

1. The task is ``--env``'s built-in :class:`~frugalrl.models.TaskSpec`
   (:func:`~frugalrl.models.task_for`, with the named ``--shaping``, off by default).
2. The model is either the bundle ``--model DIR`` (:func:`~frugalrl.models.load_predictor`; one
   recording another task, or of other dimensions, is refused), or fitted on ``--data`` exactly as
   ``frugalrl transfer`` fits its target-only models: the rows are split by episode
   (:func:`~frugalrl.models.target_data.split_target`: 20 % held out for the report, a quarter
   of the rest for validation), every target-only class is fitted on the training rows
   (:func:`~frugalrl.models.recommend.fit_candidates`), the one with the lowest validation
   median error is chosen (:func:`~frugalrl.models.recommend.recommend`) and refitted on the
   training and validation rows, and saved, recording the task, to ``OUT/model``.
3. :class:`~frugalrl.control.MPCPolicy` plans with the :class:`~frugalrl.control.PlannerConfig`
   (``--planner``, ``--config``, ``--set``) on one torch thread, for ``--episodes`` real episodes
   of ``gymnasium.make(ENV_ID)`` (:func:`~frugalrl.control.run_episodes`, with a progress bar).
4. ``OUT/results.json`` (success rate, episodes, median steps, mean return with its 95 %
   bootstrap CI, real transitions the model was fitted on, the planner config, the objective,
   the shaping, the model, per-step planning time), ``OUT/summary.md`` and
   ``OUT/trajectories.png`` (the real trajectories in the first two state dimensions) are written
   atomically.

Bad input — an unknown env id, an env without a known task or without a continuous (Box) action
space, neither or both of ``--model`` / ``--data``, a bundle of another task or other dimensions,
a bad ``--set`` value or config file — raises a :class:`~frugalrl.errors.FrugalError` before
anything is written (the CLI prints it as one line and exits with status 2). ``--out`` is refused
when it holds files that are not a previous ``frugalrl control`` output (unless ``--force``), and
is locked for the whole run.
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import json
import math
import os
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from frugalrl._folders import LOCK_NAME, check_out_folder, hold_out_folders
from frugalrl._io import atomic_write_bytes, atomic_write_json, atomic_write_text
from frugalrl.config import (
    add_config_arguments,
    apply_overrides,
    check_file_types,
    describe,
    parse_overrides,
    read_toml,
    validate,
)
from frugalrl.control.config import PLANNERS, PlannerConfig
from frugalrl.control.evaluate import EpisodeBatch, run_episodes, summarize_episodes
from frugalrl.control.online import control_with_refits
from frugalrl.control.planners import MPCPolicy
from frugalrl.errors import ConfigError, ParameterError, ShapeError
from frugalrl.models._torch import check_seed, child_seeds, torch_threads
from frugalrl.models.config import TransitionModelConfig
from frugalrl.models.recommend import fit_candidates, recommend
from frugalrl.models.target_data import load_domain, split_target
from frugalrl.models.target_models import TargetModel, fit_predictor, load_predictor, save_predictor
from frugalrl.models.tasks import TaskSpec, task_for

__all__ = [
    "DEFAULT_EPISODES",
    "DEFAULT_OUT",
    "add_arguments",
    "check_out_dir",
    "main",
    "planner_config_from",
    "run_control",
]

PathLike = str | os.PathLike[str]

DEFAULT_EPISODES = 20
"""Real episodes evaluated without ``--episodes``."""
DEFAULT_OUT = Path("runs") / "control"
"""Output folder without ``--out``."""
MAX_EPISODES = 100_000
"""Upper bound of ``--episodes``."""
COMMAND = "frugalrl control"


# --------------------------------------------------------------------------------------------
# the planner config


def planner_config_from(
    overrides: Mapping[str, Any] | None = None,
    *,
    config_file: PathLike | None = None,
    allow_large: bool = False,
) -> PlannerConfig:
    """The default :class:`PlannerConfig`, then the fields of ``config_file`` (TOML, ``field =
    value`` lines, e.g. ``horizon = 40``), then ``overrides`` (``{"horizon": "40"}``; strings
    are parsed by the field's type), validated by :func:`frugalrl.config.validate`.

    Raises:
        ConfigError: an unknown field, an ill-typed or out-of-range value, ``elites`` above
            ``samples``, a size above its bound without ``allow_large``.
    """
    data: dict[str, Any] = dataclasses.asdict(PlannerConfig())
    if config_file is not None:
        doc = read_toml(config_file)
        check_file_types(PlannerConfig, doc, where=f"{config_file}: ")
        data.update(doc)
    data = apply_overrides(PlannerConfig, data, overrides or {})
    return validate(PlannerConfig, data, allow_large=allow_large)


# --------------------------------------------------------------------------------------------
# checks of the input


def _check_env(env_id: object, task: TaskSpec) -> Any:
    """``gymnasium.make(env_id)`` after checking that it fits ``task`` (a Box action space of
    the task's dimension, observations of the task's dimension)."""
    import gymnasium as gym

    from frugalrl.envs.ids import make_env

    env = make_env(str(env_id))
    try:
        act, obs = env.action_space, env.observation_space
        if not isinstance(act, gym.spaces.Box):
            raise ParameterError(
                f"{env_id} has the action space {act}; planning needs a continuous (Box) one"
            )
        if int(np.prod(act.shape)) != task.act_dim or obs.shape != (task.obs_dim,):
            raise ShapeError(
                f"{env_id} has observations of shape {obs.shape} and actions of shape "
                f"{act.shape}, but its task {task.name!r} has {task.obs_dim} state and "
                f"{task.act_dim} action dimension(s)"
            )
    except BaseException:
        env.close()
        raise
    return env


def _load_model(path: PathLike, env_id: str, task: TaskSpec) -> TargetModel:
    """The bundle at ``path``, refused if it records another task or has other dimensions."""
    model = load_predictor(path, obs_dim=task.obs_dim, act_dim=task.act_dim)
    if not isinstance(model, TargetModel):  # pragma: no cover - load_predictor returns one
        raise ParameterError(f"{path} is not a frugalrl model bundle")
    if model.task is not None and model.task != env_id:
        raise ParameterError(
            f"the model {os.fspath(path)!r} was fitted for the task {model.task!r}, not "
            f"{env_id!r}; fit one on {env_id} data (--data) or pass the matching --env"
        )
    return model


def _real_rows(info: Mapping[str, Any]) -> int | None:
    """Real target rows a bundle was fitted on, from its provenance (None: not recorded)."""
    for key in ("target_rows", "train_rows"):
        value = info.get(key)
        if isinstance(value, int) and not isinstance(value, bool) and value >= 0:
            return value
    return None


# --------------------------------------------------------------------------------------------
# fitting on --data (target only, as frugalrl transfer)


def _fit_on_data(
    data: PathLike,
    env_id: str,
    task: TaskSpec,
    *,
    seed: int,
    held_out_fraction: float,
    allow_import: bool,
) -> tuple[TargetModel, dict[str, Any], Any]:
    """Fit every target-only class on the training split of ``data``, choose on validation,
    refit the choice on training + validation rows; returns it, the report of the choice and
    all rows of ``data`` (env units)."""
    from frugalrl.data.types import Triplets

    domain = load_domain(data, role="--data", allow_import=allow_import)
    rows = domain.triplets
    if (rows.obs_dim, rows.act_dim) != (task.obs_dim, task.act_dim):
        raise ShapeError(
            f"the --data rows have {rows.obs_dim} state and {rows.act_dim} action column(s), but "
            f"the task {env_id!r} has {task.obs_dim} and {task.act_dim}"
        )
    if domain.env_id is not None and domain.env_id != env_id:
        raise ParameterError(
            f"the --data file says it comes from {domain.env_id!r} (its metadata env_id), not "
            f"{env_id!r}; pass the matching --env"
        )
    split_seed, fit_seed = child_seeds(seed, 2)
    parts = split_target(domain, held_out_fraction, rng=np.random.default_rng(split_seed))
    candidates = fit_candidates(
        parts.train, [], [], parts.normalizer, TransitionModelConfig(), seed=fit_seed
    )
    rec = recommend(candidates, parts.val, {"held_out": parts.test})
    chosen = next(c for c in candidates if c.label == rec["recommended"])
    final_rows = Triplets.concatenate([parts.train, parts.val])
    model = fit_predictor(
        chosen.spec,
        final_rows,
        seed=fit_seed,
        normalizer=parts.normalizer,
        train_is_normalized=True,
        info={
            "label": chosen.label,
            "chosen_on": "validation split of the target data",
            "target_rows": len(final_rows),
            "synthetic_sources": [],
            "seed": seed,
        },
        task=env_id,
    )
    report = {
        "origin": domain.origin,
        "rows": len(rows),
        "train_rows": len(parts.train),
        "validation_rows": len(parts.val),
        "held_out_rows": len(parts.test),
        "split": "by episode" if parts.split.by_episode else "trailing blocks of one trajectory",
        "normalizer_source": parts.normalizer_source,
        "chosen": chosen.label,
        "validation_median_error": {k: v["median"] for k, v in rec["validation"].items()},
        "held_out_median_error": {k: v["median"] for k, v in rec["tests"]["held_out"].items()},
    }
    return model, report, rows


# --------------------------------------------------------------------------------------------
# the command


def run_control(
    env_id: str,
    *,
    model: PathLike | None = None,
    data: PathLike | None = None,
    out: PathLike = DEFAULT_OUT,
    config: PlannerConfig | None = None,
    overrides: Mapping[str, Any] | None = None,
    shaping: str = "none",
    episodes: int = DEFAULT_EPISODES,
    seed: int = 0,
    held_out_fraction: float = 0.2,
    progress: bool = False,
    force: bool = False,
    allow_large: bool = False,
    allow_import: bool = False,
    refit: bool = False,
) -> dict[str, Any]:
    """Plan on a learned model of ``env_id`` (the bundle ``model``, or one fitted on ``data``)
    and evaluate it on ``episodes`` real episodes; writes ``out`` (see the module docstring)
    and returns the report (the content of ``results.json``). ``refit`` (with ``data`` only):
    before every real episode after the first, refit the chosen model class on all rows so far,
    the episodes' own transitions included (:func:`frugalrl.control.online.control_with_refits`).
    ``config`` (an already validated
    :class:`PlannerConfig`) replaces ``overrides`` (``--set`` fields). Same seed → same result.

    Raises:
        FrugalError: any bad input (module docstring), before anything is written.
    """
    started = time.perf_counter()
    seed, frac, cfg = _check_control_args(
        model, data, config, overrides, episodes, seed, held_out_fraction, allow_large, refit
    )
    out_dir = Path(out)
    check_out_dir(out_dir, force=force)
    from frugalrl.envs.ids import check_env_id

    env_id = check_env_id(env_id, allow_import=allow_import, what="--env")
    task = task_for(env_id, shaping=shaping)
    plan_seed = child_seeds(seed, 3)[2]
    env = _check_env(env_id, task)
    try:
        # Load and check everything before writing anything.
        prepared = _prepare_model(
            model, data, env_id, task, cfg, seed, frac, plan_seed, allow_import=allow_import
        )
        can_terminate = task.terminates
        with hold_out_folders([out_dir]):
            if prepared.fitted is not None:
                save_predictor(out_dir / "model", prepared.bundle)
            bundle, batch, refits = _control_episodes(
                env, task, cfg, prepared, env_id, episodes, seed, plan_seed, progress, refit
            )
            summary = _control_summary(batch, refits, can_terminate=can_terminate, seed=seed)
            seconds = time.perf_counter() - started
            report = _report(
                env_id, task, cfg, bundle, summary, prepared.fitted, model, seed, seconds
            )
            _write_control_outputs(out_dir, report, batch, env_id, can_terminate)
    finally:
        env.close()
    return report


def _check_control_args(
    model: PathLike | None,
    data: PathLike | None,
    config: PlannerConfig | None,
    overrides: Mapping[str, Any] | None,
    episodes: int,
    seed: int,
    held_out_fraction: float,
    allow_large: bool,
    refit: bool,
) -> tuple[int, float, PlannerConfig]:
    """Check the arguments of :func:`run_control` that need no env (in this order: ``refit``,
    ``model`` / ``data``, ``episodes``, ``seed``, ``held_out_fraction``, the planner config);
    returns the checked seed, held-out fraction and planner config."""
    if refit and data is None:
        raise ConfigError(f"{COMMAND} --refit needs --data (the rows to refit on)")
    if (model is None) == (data is None):
        raise ConfigError(
            f"{COMMAND} needs exactly one of --model DIR (a saved model bundle) or --data "
            "FILE.npz (target rows to fit one on)" + (", not both" if model is not None else "")
        )
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ParameterError(f"--episodes must be a positive integer, got {episodes!r}")
    if episodes > MAX_EPISODES and not allow_large:
        raise ParameterError(
            f"--episodes {episodes} is above {MAX_EPISODES}; pass --allow-large to run it"
        )
    seed = check_seed(seed)
    frac = float(held_out_fraction)
    if not (math.isfinite(frac) and 0.0 < frac < 1.0):
        raise ParameterError(f"held_out_fraction must lie in (0, 1), got {held_out_fraction!r}")
    cfg = config if config is not None else planner_config_from(overrides, allow_large=allow_large)
    if not isinstance(cfg, PlannerConfig):
        raise ParameterError(f"config must be a PlannerConfig, got {type(cfg).__name__}")
    return seed, frac, cfg


@dataclasses.dataclass(frozen=True)
class _PreparedModel:
    """The model :func:`run_control` plans with, loaded or fitted and checked."""

    bundle: TargetModel
    """The model bundle (loaded with ``--model`` or fitted on ``--data``)."""
    fitted: dict[str, Any] | None
    """The report of the fit on ``--data`` (``None``: loaded with ``--model``)."""
    all_rows: Any
    """Every row of ``--data`` in env units (``None`` with ``--model``)."""
    policy: MPCPolicy
    """The MPC policy planning on ``bundle``."""


def _prepare_model(
    model: PathLike | None,
    data: PathLike | None,
    env_id: str,
    task: TaskSpec,
    cfg: PlannerConfig,
    seed: int,
    frac: float,
    plan_seed: int,
    *,
    allow_import: bool,
) -> _PreparedModel:
    """Load the bundle ``model`` or fit one on ``data``, and build the MPC policy on it (on one
    torch thread; it checks the dimensions and probes the model)."""
    fitted: dict[str, Any] | None = None
    all_rows: Any = None
    if model is not None:
        bundle = _load_model(model, env_id, task)
    else:
        assert data is not None
        bundle, fitted, all_rows = _fit_on_data(
            data,
            env_id,
            task,
            seed=seed,
            held_out_fraction=frac,
            allow_import=allow_import,
        )
    with torch_threads(1):
        policy = MPCPolicy(bundle, task, cfg, seed=plan_seed)  # checks dims, probes it
    return _PreparedModel(bundle=bundle, fitted=fitted, all_rows=all_rows, policy=policy)


def _control_episodes(
    env: Any,
    task: TaskSpec,
    cfg: PlannerConfig,
    prepared: _PreparedModel,
    env_id: str,
    episodes: int,
    seed: int,
    plan_seed: int,
    progress: bool,
    refit: bool,
) -> tuple[TargetModel, EpisodeBatch, list[dict[str, Any]] | None]:
    """Run the real episodes on one torch thread: with the prepared policy, or (``refit``)
    refitting the model before every episode after the first. Returns the last model, the
    episodes and the refit records (``None`` without ``refit``)."""
    bundle = prepared.bundle
    refits: list[dict[str, Any]] | None = None
    with torch_threads(1):
        if refit:
            records, bundle, batch = control_with_refits(
                env,
                task,
                prepared.all_rows,
                spec=bundle.spec,
                episodes=episodes,
                config=cfg,
                seed=plan_seed,
                progress=progress,
            )
            refits = [dataclasses.asdict(r) for r in records]
        else:
            batch = run_episodes(
                prepared.policy,
                env,
                episodes,
                seed=seed,
                progress=progress,
                label=f"control {env_id}",
            )
    return bundle, batch, refits


def _control_summary(
    batch: EpisodeBatch,
    refits: list[dict[str, Any]] | None,
    *,
    can_terminate: bool,
    seed: int,
) -> dict[str, Any]:
    """The episodes' summary, with the refit records and the real transitions in total when
    the model was refitted."""
    summary = summarize_episodes(batch, can_terminate=can_terminate, seed=seed)
    if refits is not None:
        summary["refits"] = refits
        summary["real_transitions_total"] = refits[-1]["model_rows"] + refits[-1]["steps"]
    return summary


def _write_control_outputs(
    out_dir: Path,
    report: Mapping[str, Any],
    batch: EpisodeBatch,
    env_id: str,
    can_terminate: bool,
) -> None:
    """Write ``results.json``, ``summary.md`` and ``trajectories.png`` into ``out_dir``."""
    # Everything is rendered before the first of the three files is written.
    figure = _figure_png(batch, env_id, can_terminate)
    text = _summary_md(report)
    atomic_write_json(out_dir / "results.json", report)
    atomic_write_text(out_dir / "summary.md", text)
    atomic_write_bytes(out_dir / "trajectories.png", figure)


def _report(
    env_id: str,
    task: TaskSpec,
    cfg: PlannerConfig,
    bundle: TargetModel,
    summary: Mapping[str, Any],
    fitted: dict[str, Any] | None,
    model_path: PathLike | None,
    seed: int,
    seconds: float,
) -> dict[str, Any]:
    info = dict(bundle.info)
    model_info = {
        "label": str(info.get("label", bundle.spec.label)),
        "kind": bundle.spec.kind,
        "ensemble_size": bundle.spec.ensemble_size,
        "prediction_target": bundle.prediction_target,
        "source": "fitted on --data" if fitted is not None else "loaded with --model",
        "path": "model" if model_path is None else os.fspath(model_path),
        "task": bundle.task,
    }
    return {
        "command": COMMAND,
        "env_id": env_id,
        "seed": seed,
        **summary,
        "real_transitions": _real_rows(info),
        "refit": bool(summary.get("refits")),
        "planner": dataclasses.asdict(cfg),
        "objective": task.objective,
        "shaping": task.shaping,
        "model": model_info,
        "data": fitted,
        "outputs": {
            "results": "results.json",
            "summary": "summary.md",
            "figure": "trajectories.png",
            "model": "model" if fitted is not None else None,
        },
        "seconds": round(seconds, 3),
    }


def _figure_png(batch: EpisodeBatch, env_id: str, can_terminate: bool) -> bytes:
    """The real trajectories in the first two state dimensions (one dimension: against the
    step), episodes that reached a terminal state in another colour."""
    from frugalrl.evaluation.plotting import new_figure

    fig, axes = new_figure()
    ax = axes[0]
    dims = batch.trajectories[0].shape[1] if batch.trajectories else 2
    labelled: set[str] = set()
    for traj, ok in zip(batch.trajectories, batch.terminated, strict=True):
        if not can_terminate:
            kind, color = "episode", "tab:blue"
        elif ok:
            kind, color = "reached the goal", "tab:green"
        else:
            kind, color = "did not reach the goal", "tab:red"
        x, y = (traj[:, 0], traj[:, 1]) if dims > 1 else (np.arange(len(traj)), traj[:, 0])
        ax.plot(x, y, color=color, lw=0.9, alpha=0.7, label=None if kind in labelled else kind)
        ax.plot(x[:1], y[:1], "o", color=color, ms=3)
        labelled.add(kind)
    ax.set_xlabel("state[0]" if dims > 1 else "step")
    ax.set_ylabel("state[1]" if dims > 1 else "state[0]")
    ax.set_title(f"{env_id}: {batch.episodes} real episode(s)")
    ax.legend(loc="best", fontsize=8)
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def _fmt(value: Any, spec: str = ".3g") -> str:
    return "n/a" if value is None else format(value, spec)


def _ci_text(ci: Any) -> str:
    lo, hi = ci if ci is not None else (None, None)
    if lo is None or hi is None:
        return "[95% CI n/a: one episode]"
    return f"[{lo:.4g}, {hi:.4g}]"


def _summary_md(report: Mapping[str, Any]) -> str:
    ci = _ci_text(report["mean_return_ci95"])
    rate = report["success_rate"]
    head = (
        f"success {rate:.0%} ({report['successes']}/{report['episodes']} episodes)"
        if rate is not None
        else f"{report['episodes']} episodes (the task has no terminal state)"
    )
    m, plan = report["model"], report["planner"]
    rows = [
        ("env", f"`{report['env_id']}`"),
        ("objective", report["objective"]),
        ("model", f"{m['label']} ({m['source']})"),
        ("real transitions fitted on", _fmt(report["real_transitions"], "d")),
        (
            "planner",
            f"{plan['planner']}, horizon {plan['horizon']}, {plan['samples']} samples × "
            f"{plan['iterations']} iterations",
        ),
        ("median steps", _fmt(report["median_steps"], "g")),
        ("mean return [95% CI]", f"{report['mean_return']:.4g} {ci}"),
        (
            "plan ms per step (median / p95)",
            f"{_fmt(report['plan_ms_median'])} / {_fmt(report['plan_ms_p95'])}",
        ),
        ("seed", str(report["seed"])),
    ]
    lines = [
        f"**{COMMAND}: {head}, mean return {report['mean_return']:.4g} {ci}** on "
        f"`{report['env_id']}`.",
        "",
        "| | |",
        "|---|---|",
        *(f"| {k} | {v} |" for k, v in rows),
        "",
        "![real trajectories](trajectories.png)",
    ]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------------
# output folder and CLI


def _is_control_output(folder: Path) -> bool:
    try:
        results = json.loads((folder / "results.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        # A run stopped after saving its model and before its report.
        try:
            names = {p.name for p in folder.iterdir()} - {LOCK_NAME}
        except OSError:
            return False
        return names == {"model"} and (folder / "model").is_dir()
    return isinstance(results, dict) and results.get("command") == COMMAND


def check_out_dir(out_dir: Path, *, force: bool) -> None:
    """Refuse ``out_dir`` when it is a file (:class:`ParameterError`), or an existing non-empty
    folder (a lock file aside) that is not a previous ``frugalrl control`` output, unless
    ``force`` (:class:`ConfigError`): its files would be overwritten."""
    if out_dir.exists() and not out_dir.is_dir():
        raise ParameterError(f"--out {out_dir} exists and is not a folder; choose another path")
    check_out_folder(out_dir, force=force, is_own=_is_control_output, what=COMMAND)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``frugalrl control`` to ``parser``."""
    parser.add_argument("--env", default=None, metavar="ENV_ID", help="the real Gymnasium env")
    parser.add_argument("--model", default=None, metavar="DIR", help="a saved model bundle")
    parser.add_argument(
        "--data",
        default=None,
        metavar="T.npz",
        help="target rows (frugalrl .npz or minari:ID) to fit the target-only models on",
    )
    parser.add_argument(
        "--planner", choices=PLANNERS, default=None, help="cem or mppi (default: the config's)"
    )
    parser.add_argument(
        "--shaping",
        default="none",
        help="a named planning shaping of the task, e.g. height or energy for Mountain Car "
        "(default: none)",
    )
    parser.add_argument(
        "--episodes",
        type=int,
        default=DEFAULT_EPISODES,
        help=f"real episodes evaluated (default {DEFAULT_EPISODES})",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of everything (default 0)")
    parser.add_argument(
        "--out", default=None, help=f"output folder (default: {DEFAULT_OUT.as_posix()})"
    )
    parser.add_argument(
        "--force",
        action="store_true",
        help="write into an existing folder that is not a previous frugalrl control output",
    )
    add_config_arguments(
        parser,
        config_help="PlannerConfig fields as 'field = value' lines (TOML)",
        set_help="set a PlannerConfig field, e.g. horizon=40 (repeatable)",
    )
    parser.add_argument(
        "--refit",
        action="store_true",
        help="with --data: after every real episode, add its transitions and refit the chosen "
        "model class before the next (plan, act, refit)",
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    parser.add_argument(
        "--allow-import",
        action="store_true",
        dest="allow_import",
        help="let --env (or the data's metadata env_id) be an unregistered or 'module:Env' id",
    )


def main(args: argparse.Namespace) -> int:
    """Run ``frugalrl control`` from parsed arguments; prints a short summary. A bad input
    raises :class:`~frugalrl.errors.FrugalError` (the CLI prints it as one line) before anything
    is written."""
    overrides: dict[str, Any] = {}
    if getattr(args, "planner", None) is not None:
        overrides["planner"] = args.planner
    overrides.update(parse_overrides(getattr(args, "set", None) or []))
    allow_large = getattr(args, "allow_large", False)
    cfg = planner_config_from(
        overrides, config_file=getattr(args, "config", None), allow_large=allow_large
    )
    if getattr(args, "show_config", False):
        print(f"{COMMAND}: planner config (PlannerConfig)")
        print("\n".join(describe(cfg)))
        return 0
    if not getattr(args, "env", None):
        raise ConfigError(f"{COMMAND} needs --env ENV_ID (see --help)")
    raw_out = getattr(args, "out", None)
    if raw_out is not None and not str(raw_out).strip():
        raise ConfigError("--out is empty; give a folder path")
    out = Path(raw_out) if raw_out is not None else DEFAULT_OUT
    report = run_control(
        args.env,
        model=getattr(args, "model", None),
        data=getattr(args, "data", None),
        out=out,
        config=cfg,
        shaping=getattr(args, "shaping", "none"),
        episodes=getattr(args, "episodes", DEFAULT_EPISODES),
        seed=getattr(args, "seed", 0),
        progress=not getattr(args, "no_progress", False),
        force=getattr(args, "force", False),
        allow_large=allow_large,
        allow_import=getattr(args, "allow_import", False),
        refit=getattr(args, "refit", False),
    )
    rate = report["success_rate"]
    ci = _ci_text(report["mean_return_ci95"])
    print(
        f"{COMMAND}: {report['env_id']}, "
        + (f"success {rate:.0%}, " if rate is not None else "")
        + f"mean return {report['mean_return']:.4g} {ci} over "
        f"{report['episodes']} episode(s); {report['model']['label']} fitted on "
        f"{_fmt(report['real_transitions'], 'd')} real transitions; {report['objective']}"
    )
    print(
        f"  plan {_fmt(report['plan_ms_median'])} ms per step (median); outputs in {out} "
        f"({report['seconds']:.1f} s)"
    )
    return 0
