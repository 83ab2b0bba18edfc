"""The ``frugalrl`` command line.

``frugalrl envs`` lists the registered environments, ``frugalrl list`` the experiments,
``frugalrl run NAME`` runs one experiment (``--quick``, ``--config FILE.toml``, ``--set
field=value``, ``--show-config``, ``--allow-large``, ``--seeds N | --seed-list 1,2,3``, ``--out
DIR``, ``--workers``, ``--backend``, ``--resume``), ``frugalrl irl`` and ``frugalrl transfer`` run
on the user's own data with the same config and seed options (:mod:`frugalrl.config`),
``frugalrl control --env ID (--model DIR | --data T.npz)`` plans on a learned model of a real
system and evaluates it on real episodes (:mod:`frugalrl.control.entry`), and ``frugalrl demo``
runs the quick presets of the flagship experiments. Errors in the input end with
a one-line message and exit status 2, never a traceback, and nothing is written.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from frugalrl import __version__
from frugalrl.errors import ConfigError, FrugalError

__all__ = ["main"]

#: Flagship experiments the demo runs in their quick presets (those that are registered).
DEMO_EXPERIMENTS = ("lqg-basics", "irl-sample-efficiency", "irl-landscape", "tl-prediction")


def _cmd_envs(_: argparse.Namespace) -> int:
    from frugalrl.envs import ENV_DESCRIPTIONS, GYMNASIUM_THESIS_ENVS

    width = max(len(k) for k in [*ENV_DESCRIPTIONS, *GYMNASIUM_THESIS_ENVS])
    print("registered by frugalrl:")
    for env_id, text in ENV_DESCRIPTIONS.items():
        print(f"  {env_id:<{width}}  {text}")
    print("Gymnasium classic control, used as they are:")
    for env_id, text in GYMNASIUM_THESIS_ENVS.items():
        print(f"  {env_id:<{width}}  {text}")
    return 0


def _cmd_list(_: argparse.Namespace) -> int:
    from frugalrl.experiments import list_experiments

    exps = list_experiments()
    width = max(len(e.name) for e in exps)
    for e in exps:
        print(f"{e.name:<{width}}  {e.thesis_ref:<12} {e.title}")
    return 0


def _run_one(name: str, args: argparse.Namespace, out: Path, quick: bool) -> Path:
    from frugalrl.config import parse_overrides, seeds_from_args
    from frugalrl.experiments import get_experiment
    from frugalrl.experiments.config import describe_config, resolve_config
    from frugalrl.runner import run_experiment

    exp = get_experiment(name)
    config: Any = resolve_config(
        exp.config_cls,
        preset=exp.quick if quick else None,
        config_file=getattr(args, "config", None),
        overrides=parse_overrides(getattr(args, "set", None) or []),
        allow_large=getattr(args, "allow_large", False),
    )
    seeds = seeds_from_args(args)
    if seeds is None:
        seeds = list(range(exp.quick_seeds if quick else exp.default_seeds))
    if getattr(args, "show_config", False):
        preset = " (quick preset)" if quick else ""
        print(f"{name}: {exp.title} ({exp.thesis_ref}){preset}; seeds {seeds}")
        print(describe_config(config))
        return out
    summary = run_experiment(
        name,
        config,
        out,
        seeds=seeds,
        backend=args.backend,
        workers=args.workers,
        ray_address=args.ray_address,
        resume=args.resume,
        force=args.force,
        progress=not args.no_progress,
        preset="quick" if quick else "full",
    )
    print(f"{name}: {summary.outcome.measured}")
    print(f"  verdict: {summary.verdict}")
    print(
        f"  {summary.n_units} units ({summary.n_computed} computed) in "
        f"{summary.seconds:.1f} s -> {summary.out_dir}"
    )
    return out


def _out_path(value: str | None, option: str = "--out") -> Path | None:
    if value is None:
        return None
    if not value.strip():
        raise ConfigError(f"{option} is empty; give a folder path")
    return Path(value)


def _cmd_run(args: argparse.Namespace) -> int:
    out = _out_path(args.out) or Path("runs") / args.name
    _run_one(args.name, args, out, args.quick)
    return 0


def _cmd_demo(args: argparse.Namespace) -> int:
    from frugalrl.runner.store import is_run_folder

    root = _out_path(args.out) or Path("frugalrl-demo")
    # The demo is meant to be re-run: start afresh unless asked to resume; but a folder that is
    # not a frugalrl run is only written into with an explicit --force.
    user_force = bool(args.force)
    for name in DEMO_EXPERIMENTS:
        args.force = user_force or (not args.resume and is_run_folder(root / name))
        _run_one(name, args, root / name, quick=True)
    from frugalrl.report import write_report

    path = write_report(root)
    print(f"report: {path}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from frugalrl.report import write_report

    path = write_report(args.dir, _out_path(args.output, "--output"))
    print(f"report: {path}")
    return 0


def _cmd_record(args: argparse.Namespace) -> int:
    from frugalrl.experiments import record

    root = Path(args.root)
    if args.wall_seconds is not None:
        raise ConfigError(
            "--wall-seconds is refused: the wall time comes from the run's own manifest.json "
            "(summed over its sessions), never from the command line"
        )
    if args.stale is not None:
        if not (args.why or "").strip():
            raise ConfigError("--stale NAME needs --why TEXT (the reason the entry is stale)")
        entry = record.mark_stale(root, args.stale, args.why)
        print(f"{entry.experiment}: marked stale -> {root / record.RECORD_FILE}")
    elif args.run_dir is not None:
        entry = record.add_run(root, args.run_dir, command=args.command or "")
        print(f"{entry.experiment}: recorded ({entry.verdict}) -> {root / record.RECORD_FILE}")
    else:
        record.save_records(root, record.load_records(root))
        print(f"rendered {root / record.DOC_FILE}")
    problems = record.check_records(record.load_records(root))
    for problem in problems:
        print(f"note: {problem}")
    return 0


def _add_run_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        help="worker processes for the local backend (default: number of cores)",
    )
    p.add_argument(
        "--backend",
        choices=("local", "serial", "ray"),
        default="local",
        help="where units run (default: local process pool)",
    )
    p.add_argument(
        "--ray-address",
        default=None,
        help="address of an existing Ray cluster (with --backend ray)",
    )
    p.add_argument("--resume", action="store_true", help="skip units already finished in --out")
    p.add_argument("--force", action="store_true", help="discard what --out holds and restart")
    p.add_argument("--no-progress", action="store_true", help="hide progress bars")


#: Subcommands implemented by an entry module with ``add_arguments(parser)`` and ``main(args)``.
#: Their modules import torch, so they are loaded only when their subcommand is used.
ENTRY_COMMANDS = {
    "irl": ("frugalrl.irl.entry", "sample-aware IRL on your own demonstrations (--config FILE)"),
    "transfer": (
        "frugalrl.transfer.entry",
        "transfer from source datasets to a target (GAAN, corrections, pooling, ...)",
    ),
    "control": (
        "frugalrl.control.entry",
        "model-predictive control of a real env from a learned model (--model or --data)",
    ),
}


def _entry_module(name: str) -> Any:
    import importlib

    return importlib.import_module(ENTRY_COMMANDS[name][0])


def _cmd_entry(args: argparse.Namespace) -> int:
    return int(_entry_module(args.command).main(args))


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser of the ``frugalrl`` command (``argv`` selects which entry
    subcommand's arguments to load)."""
    from frugalrl.config import add_config_arguments, add_seed_arguments

    parser = argparse.ArgumentParser(
        prog="frugalrl",
        description="Reinforcement learning on a sample budget: sample-aware inverse RL and "
        "cross-domain instance transfer (see README).",
    )
    parser.add_argument("--version", action="version", version=f"frugalrl {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    p = sub.add_parser("envs", help="list the registered Gymnasium environments")
    p.set_defaults(func=_cmd_envs)

    p = sub.add_parser("list", help="list the experiments")
    p.set_defaults(func=_cmd_list)

    p = sub.add_parser("run", help="run one experiment")
    p.add_argument("name", help="experiment name (see 'frugalrl list')")
    p.add_argument("--quick", action="store_true", help="the quick preset (under a minute)")
    add_config_arguments(p, config_help="experiment fields as 'field = value' lines (TOML)")
    p.add_argument("--out", default=None, help="output folder (default: runs/NAME)")
    add_seed_arguments(p, default_help="default: the experiment's number of runs")
    _add_run_options(p)
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("demo", help="run the quick presets of the flagship experiments")
    p.add_argument("--out", default="frugalrl-demo", help="output folder (default: frugalrl-demo)")
    _add_run_options(p)
    p.set_defaults(func=_cmd_demo)

    p = sub.add_parser("report", help="write report.html for the runs under a folder")
    p.add_argument("dir", help="folder holding one or more runs (results.json)")
    p.add_argument("--output", default=None, help="path of the page (default: DIR/report.html)")
    p.set_defaults(func=_cmd_report)

    p = sub.add_parser(
        "record",
        help="add a finished run to the reproduction record (results/, docs/reproduction.md)",
    )
    p.add_argument("run_dir", nargs="?", help="a finished run folder to record")
    p.add_argument("--root", default=".", help="repository root holding results/ and docs/")
    p.add_argument("--command", help="the command that produced the run (stored verbatim)")
    # refused (issue 20): the wall time comes from the run's manifest; kept to say so
    p.add_argument("--wall-seconds", metavar="S", help=argparse.SUPPRESS)
    p.add_argument("--stale", metavar="NAME", help="mark experiment NAME's entry as stale")
    p.add_argument("--why", help="with --stale: the reason")
    p.set_defaults(func=_cmd_record)

    chosen = next((a for a in (argv or []) if not a.startswith("-")), None)
    for name, (_, help_text) in ENTRY_COMMANDS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        if name == chosen:
            _entry_module(name).add_arguments(p)
        p.set_defaults(func=_cmd_entry)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``frugalrl`` console script; returns the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(argv)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return int(args.func(args))
    except FrugalError as exc:
        print(f"frugalrl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("frugalrl: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `frugalrl run X --show-config | head`
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
