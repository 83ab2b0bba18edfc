"""The ``frugalrl`` command line.

``frugalrl envs`` lists the registered environments, ``frugalrl list`` the experiments,
``frugalrl run NAME`` runs one experiment (``--quick``, ``--set field=value``, ``--show-config``,
``--out DIR``, ``--workers``, ``--backend``, ``--resume``), and ``frugalrl demo`` runs the quick
presets of the flagship experiments. Errors in the input end with a one-line message and exit
status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from frugalrl import __version__
from frugalrl.errors import FrugalError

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


def _seeds(args: argparse.Namespace) -> list[int] | None:
    from frugalrl.errors import ConfigError

    if args.seed_list:
        try:
            return [int(s) for s in args.seed_list.split(",") if s.strip()]
        except ValueError:
            raise ConfigError(
                f"--seed-list takes integers separated by commas, got {args.seed_list!r}"
            ) from None
    if args.seeds is not None:
        if args.seeds < 1:
            raise ConfigError(f"--seeds must be >= 1, got {args.seeds}")
        return list(range(args.seeds))
    return None


def _run_one(name: str, args: argparse.Namespace, out: Path, quick: bool) -> Path:
    from frugalrl.experiments import get_experiment
    from frugalrl.experiments.config import config_to_dict, parse_overrides, resolve_config
    from frugalrl.runner import run_experiment

    exp = get_experiment(name)
    config: Any = resolve_config(
        exp.config_cls,
        preset=exp.quick if quick else None,
        overrides=parse_overrides(getattr(args, "set", None) or []),
    )
    seeds = _seeds(args) if hasattr(args, "seeds") else None
    if seeds is None:
        seeds = list(range(exp.quick_seeds if quick else exp.default_seeds))
    if getattr(args, "show_config", False):
        print(json.dumps({"experiment": name, "seeds": seeds, **config_to_dict(config)}, indent=2))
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
    from frugalrl.errors import ConfigError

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
    "transfer": ("frugalrl.transfer.entry", "fit GAAN mappings from source datasets to a target"),
}


def _entry_module(name: str) -> Any:
    import importlib

    return importlib.import_module(ENTRY_COMMANDS[name][0])


def _cmd_entry(args: argparse.Namespace) -> int:
    return int(_entry_module(args.command).main(args))


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser of the ``frugalrl`` command (``argv`` selects which entry
    subcommand's arguments to load)."""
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
    p.add_argument(
        "--set",
        action="append",
        metavar="FIELD=VALUE",
        default=[],
        help="override a config field (repeatable)",
    )
    p.add_argument(
        "--show-config", action="store_true", help="print the resolved config as JSON and exit"
    )
    p.add_argument("--out", default=None, help="output folder (default: runs/NAME)")
    p.add_argument("--seeds", type=int, default=None, help="number of runs (seeds 0..N-1)")
    p.add_argument("--seed-list", default=None, help="explicit seeds, e.g. 3,5,7")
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
