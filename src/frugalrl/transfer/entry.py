"""The ``frugalrl transfer`` command: GAAN instance transfer on the user's own data (thesis §4.3,
Algorithm 3; SPEC §0, §6, §8, §10).

Given one or more source datasets (plenty of triplets from related systems) and a small target
dataset, :func:`run_transfer`

1. loads every dataset (``.npz`` written by :func:`frugalrl.data.save_npz`, or a Minari dataset id
   as ``minari:ID``) as triplets and normalizes it per domain (the normalizer saved in the file, or
   a z-score fitted on the domain's data; for the target, on its training split only);
2. splits the target rows into training, validation and test parts **by episode** (whole
   episodes held out where the data mark several: ``Trajectories``, or ``Transitions`` with
   episode-end flags; else trailing contiguous blocks of the one trajectory — never random rows
   of one trajectory): ``held_out_fraction`` for the test report, a quarter of the rest for
   validation (:func:`frugalrl.models.recommend.split_by_episode`); with several episodes every
   part is whole episodes, so at least 3 are needed, and a fraction that leaves one episode for
   training and validation is refused;
3. trains the target transition model ``T̂_T`` on the training rows (4.30) and learns one
   mapping per source against it (:func:`~frugalrl.transfer.fit_multi_source`, Algorithm 3);
4. fits every target-model class on the training rows (persistence, linear LS, s′ and Δs MLPs,
   linear + residual MLP, a bootstrap ensemble) and every mix — the training rows plus each
   source's synthetic rows, and plus all of them — with s′ and Δs MLPs
   (:func:`frugalrl.models.recommend.fit_candidates`);
5. chooses the recommended model, the best target-only model and the best transfer model on the
   **validation** rows (lowest median error), reports every model on the held-out test rows
   (and, where the target metadata name a Gymnasium env as ``"env_id"`` whose observation is its
   state, on a uniform-state-box test set of that env) with 95 % bootstrap CIs of the median,
   and says plainly whether transfer helped (best transfer vs best target-only model, beside
   persistence and linear LS);
6. writes, to ``out``: ``synthetic.npz`` (all synthetic target triplets, in normalized target
   units, with the target normalizer), ``mappings/<source>/`` (the GAAN's,
   :func:`~frugalrl.transfer.save_mapping`) and ``mappings/<method>-<source>/`` (the structured
   and GW mappings, :func:`~frugalrl.transfer.io.save_structured_mapping`), ``model/`` — the
   recommended model refitted on the training and validation rows (plus its synthetic rows), as
   a self-contained bundle with its normalizer
   (:func:`~frugalrl.models.save_predictor`; ``load_predictor`` / ``ModelEnv.load`` read it)
   — and a report: ``results.json``, ``summary.md`` and ``errors.png``.

Files and normalizers: a file with a saved :class:`~frugalrl.data.TripletNormalizer` is taken to
hold data already normalized by it (what ``save_npz(path, norm.transform(x), normalizer=norm)``
writes), unless its metadata says ``"normalized": false``, in which case the normalizer is applied.
Discrete actions are used as stored (the index as one column; for more than two actions one-hot
encode them first, :func:`~frugalrl.data.encode_discrete_actions`).

Bad input — a missing, corrupt or truncated file, NaN or infinite values, a dataset without rows,
a saved normalizer whose dimensions differ from its data, a target too small to split, an unknown
or ill-typed ``--set`` field — raises a :class:`~frugalrl.errors.FrugalError` before anything is
written (the CLI prints it as one line).

``frugalrl transfer`` refuses an existing non-empty ``--out`` that is not a previous ``frugalrl
transfer`` output unless ``--force`` (as ``frugalrl irl`` does), and locks its output folder(s) for
the whole run, as ``frugalrl run`` does: a second run into one fails at once.

``--set field=value`` sets any field of :class:`~frugalrl.transfer.GAANConfig` by its dotted path,
e.g. ``--set adversarial_iterations=5 --set autoencoder.epochs=10 --set transition.train.epochs=50
--set network.branch_hidden=32,64``; ``--config FILE.toml`` sets them from TOML tables laid out
like :meth:`GAANConfig.to_dict` (``[autoencoder]`` ``epochs = 10``). Both go through the one
config layer (:mod:`frugalrl.config`): ranges and size bounds (``--allow-large`` lifts the
bounds) are checked before anything is read or written; ``--show-config`` prints every field with
its type, range, value, default and docstring. ``--seeds N`` / ``--seed-list 1,2,3`` run once per
seed (one seed: into ``--out``; several: into ``--out/seed=S/``). The defaults are Table 4.2's;
at them, with ``--method auto`` on a 10 000-row same-space source and 200 target rows, the
whole command took 388 s of CPU on one thread (``benchmarks/transfer_user_path.py``,
``docs/transfer.md``).

``--method`` (:mod:`frugalrl.transfer.methods`) chooses the transfer methods: ``auto`` (the
default: the GAAN and the mapping as a prior, plus pooling, the corrected and the fine-tuned
source model for a source with the target's dimensions), or any of ``gaan``, ``structured``,
``gw``, ``mapping-residual``, ``pooling``, ``residual``, ``residual-mlp``, ``finetune``. Every
candidate is saved under ``candidates/``; the split's sizes and any warning that they are too
small to choose on are in the report; a uniform-box test is only computed when the env's
physics match the target rows (:func:`frugalrl.models.simulator_mismatch`).
"""

from __future__ import annotations

import argparse
import dataclasses
import io
import json
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from frugalrl._folders import check_out_folder, hold_out_folders
from frugalrl._io import atomic_write_bytes, atomic_write_json, atomic_write_text, to_jsonable
from frugalrl.config import (
    add_config_arguments,
    add_seed_arguments,
    apply_overrides,
    check_file_types,
    describe,
    parse_overrides,
    read_toml,
    seeds_from_args,
    validate,
)
from frugalrl.data.io import save_npz
from frugalrl.data.normalize import TripletNormalizer
from frugalrl.data.types import Triplets
from frugalrl.errors import (
    ConfigError,
    EmptyDataError,
    FrugalError,
    ParameterError,
)
from frugalrl.models._torch import check_seed, child_seeds
from frugalrl.models.predictors import prediction_errors
from frugalrl.models.recommend import Candidate, fit_candidates, mix_candidates, recommend
from frugalrl.models.target_data import (
    MINARI_PREFIX,
    Domain,
    TargetSplit,
    load_domain,
    split_target,
)
from frugalrl.models.target_data import episode_lengths as _episode_lengths  # noqa: F401
from frugalrl.models.target_models import TargetModel, save_predictor
from frugalrl.models.training import (
    fit_transition_model,
)
from frugalrl.transfer.config import GAANConfig
from frugalrl.transfer.io import save_mapping, save_structured_mapping
from frugalrl.transfer.methods import (
    MAPPING_KINDS,
    SAME_SPACE_METHODS,
    correction_candidates,
    in_target_units,
    mapping_model,
    resolve_methods,
    source_model_candidates,
)
from frugalrl.transfer.structured import StructuredMappingConfig
from frugalrl.transfer.train import GAANResult, fit_multi_source

__all__ = [
    "MINARI_PREFIX",
    "add_arguments",
    "check_out_dir",
    "gaan_config_from_overrides",
    "load_domain",
    "main",
    "mapping_config_from_overrides",
    "run_transfer",
    "split_overrides",
]

PathLike = str | os.PathLike[str]


# --------------------------------------------------------------------------------------------
# --set overrides of GAANConfig


def _merge(base: Mapping[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in extra.items():
        old = out.get(key)
        if isinstance(old, Mapping) and isinstance(value, Mapping):
            out[key] = _merge(old, value)
        else:
            out[key] = value
    return out


def gaan_config_from_overrides(
    overrides: Mapping[str, Any] | None = None,
    *,
    base: GAANConfig | None = None,
    config_file: PathLike | None = None,
    allow_large: bool = False,
) -> GAANConfig:
    """``base`` (default: Table 4.2's :class:`GAANConfig`), then the tables of ``config_file``
    (TOML laid out like :meth:`GAANConfig.to_dict`, e.g. ``[autoencoder]`` ``epochs = 10``),
    then fields set by dotted path (``"autoencoder.epochs"``; values may be strings from the
    command line), validated by the one config layer (:func:`frugalrl.config.validate`).

    Raises:
        ConfigError: an unknown field or group, an ill-typed or out-of-range value, a size above
            its bound without ``allow_large``, a device this machine does not have.
    """
    data: dict[str, Any] = (base if base is not None else GAANConfig()).to_dict()
    if config_file is not None:
        doc = read_toml(config_file)
        check_file_types(GAANConfig, doc, where=f"{config_file}: ")  # typed: "40" is refused
        data = _merge(data, doc)
    data = apply_overrides(GAANConfig, data, overrides or {})
    cfg = validate(GAANConfig, data, allow_large=allow_large)
    _check_device_available(cfg.device)
    _check_device_available(cfg.transition.device)
    return cfg


MAPPING_PREFIX = "mapping."
"""``--set mapping.FIELD=VALUE`` sets a field of the structured / GW mappings'
:class:`~frugalrl.transfer.structured.StructuredMappingConfig`; every other ``--set`` field is
the GAAN's."""


def split_overrides(overrides: Mapping[str, Any] | None) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(GAAN overrides, mapping overrides)``: the fields named ``mapping.FIELD`` (prefix
    removed) go to the structured / GW mappings, the others to :class:`GAANConfig`."""
    gaan: dict[str, Any] = {}
    mapping: dict[str, Any] = {}
    for key, value in (overrides or {}).items():
        if key.startswith(MAPPING_PREFIX):
            mapping[key.removeprefix(MAPPING_PREFIX)] = value
        else:
            gaan[key] = value
    return gaan, mapping


def mapping_config_from_overrides(
    overrides: Mapping[str, Any] | None = None, *, allow_large: bool = False
) -> StructuredMappingConfig:
    """The structured / GW mappings' config: its defaults with fields set by dotted path
    (``"gw.restarts"``, ``"mapping.epochs"``; the ``mapping.`` prefix of ``--set`` removed),
    validated by the one config layer.

    Raises:
        ConfigError: an unknown field, an ill-typed or out-of-range value.
    """
    base = to_jsonable(dataclasses.asdict(StructuredMappingConfig()))
    data = apply_overrides(StructuredMappingConfig, base, overrides or {})
    return validate(StructuredMappingConfig, data, where="--set mapping.", allow_large=allow_large)


def _check_device_available(device: str) -> None:
    import torch

    kind = device.partition(":")[0]
    ok = {
        "cpu": True,
        "meta": True,
        "cuda": torch.cuda.is_available(),
        "mps": torch.backends.mps.is_available(),
        "xpu": hasattr(torch, "xpu") and torch.xpu.is_available(),
    }.get(kind, False)
    if not ok:
        raise ConfigError(f"device {device!r} is not available on this machine; use device=cpu")


# --------------------------------------------------------------------------------------------
# loading datasets (frugalrl.models.target_data)


def _unique_names(domains: Sequence[Domain]) -> list[str]:
    seen: dict[str, int] = {}
    out = []
    for d in domains:
        n = seen.get(d.name, 0) + 1
        seen[d.name] = n
        out.append(d.name if n == 1 else f"{d.name}_{n}")
    return out


# --------------------------------------------------------------------------------------------
# the command

_Group = tuple[str, list[str], list[Triplets]]
"""One mapping method's synthetic rows: ``(method, one label per source, one set per source)``."""


@dataclasses.dataclass(frozen=True)
class _Args:
    """The checked arguments of one run of :func:`run_transfer`."""

    seed: int
    """The run's seed (checked: a non-negative integer)."""
    frac: float
    """Fraction of the target rows held out for the report, in (0, 1)."""
    out_dir: Path
    """The output folder (not an existing file)."""
    cfg: GAANConfig
    """The validated GAAN config."""
    mcfg: StructuredMappingConfig
    """The validated config of the structured / GW mappings."""


@dataclasses.dataclass(frozen=True)
class _Seeds:
    """The child seeds of one run, all derived from its seed."""

    split: int
    """Seed of the target's training / validation / test split."""
    model: int
    """Seed of the target transition model ``T̂_T`` shared by the mappings."""
    gaan: int
    """Seed of the GAAN mappings (Algorithm 3)."""
    mixed: int
    """Seed of the target-only and mixed candidates and of the final refit."""
    method: int
    """Seed of the transfer methods' candidates (mapping priors, source models)."""
    mapping: int
    """Seed of the structured / GW mappings."""

    @classmethod
    def derive(cls, seed: int) -> _Seeds:
        """Four seeds from ``seed`` (split, model, GAAN, mixed), then two from the mixed one
        (methods, mappings), by :func:`~frugalrl.models._torch.child_seeds`."""
        split_seed, model_seed, gaan_seed, mixed_seed = child_seeds(seed, 4)
        method_seed, mapping_seed = child_seeds(mixed_seed, 2)
        return cls(split_seed, model_seed, gaan_seed, mixed_seed, method_seed, mapping_seed)


@dataclasses.dataclass(frozen=True)
class _Inputs:
    """The loaded datasets of one run: the target split and the normalized sources."""

    tgt: Domain
    """The target dataset as loaded."""
    parts: TargetSplit
    """The target split by episode, every part normalized by the target normalizer."""
    names: list[str]
    """One unique name per source, in the order given."""
    src_sets: list[Triplets]
    """Each source's triplets, normalized by its own normalizer."""
    src_norms: list[TripletNormalizer]
    """Each source's normalizer (saved with the data, or a z-score fitted on them)."""
    src_info: list[dict[str, Any]]
    """Each source's entry of the report's ``"sources"``."""
    same_space: list[bool]
    """Whether each source has the target's state and action dimensions."""


@dataclasses.dataclass(frozen=True)
class _RunPlan:
    """What one run will do, settled before any fitting: the methods, the split and the tests."""

    methods: tuple[str, ...]
    """The transfer methods to run (:func:`~frugalrl.transfer.methods.resolve_methods`)."""
    split_info: dict[str, dict[str, int]]
    """Rows and episodes of each part of the target split."""
    warnings: list[str]
    """Warnings that the split is too small to choose or judge on."""
    text: str
    """The printed plan (:func:`_plan`)."""
    tests: dict[str, Triplets]
    """The test sets: the held-out rows, and the uniform state box where it is used."""
    box_note: dict[str, Any]
    """The report's ``"uniform_box"``: whether the box test is used, and why not."""


@dataclasses.dataclass(frozen=True)
class _Mappings:
    """The fitted mappings between the spaces and their synthetic target rows."""

    groups: list[_Group]
    """Every mapping method's synthetic rows, the GAAN's first where it is run."""
    fits: list[GAANResult]
    """The GAAN fits, one per source (empty without ``gaan``)."""
    structured_maps: dict[str, Any]
    """``"<method>-<source>"`` → its fitted structured or GW mapping."""


@dataclasses.dataclass(frozen=True)
class _Choice:
    """The recommendation on validation data and the refitted recommended model."""

    rec: dict[str, Any]
    """What :func:`~frugalrl.models.recommend.recommend` returns."""
    chosen: Candidate
    """The recommended candidate (fitted on the training split)."""
    final: TargetModel
    """The recommended model refitted on training + validation (+ its synthetic) rows."""
    task: str | None
    """The target's built-in task id, if any (recorded in the bundles)."""
    warnings: list[str]
    """Every warning of the run (the split's, and a recommended persistence's)."""


@dataclasses.dataclass(frozen=True)
class _Outputs:
    """The files written into the output folder, as the report names them."""

    synthetic_files: dict[str, str]
    """Mapping method → its synthetic-rows file."""
    mapping_dirs: dict[str, str]
    """Mapping label → its folder under ``mappings/``."""
    candidate_dirs: dict[str, str]
    """Candidate label → its bundle folder under ``candidates/``."""
    figure: str
    """The error figure's file name."""


def run_transfer(
    sources: Sequence[PathLike],
    target: PathLike,
    out: PathLike,
    *,
    overrides: Mapping[str, str] | None = None,
    seed: int = 0,
    held_out_fraction: float = 0.2,
    progress: bool = False,
    allow_large: bool = False,
    allow_import: bool = False,
    config: GAANConfig | None = None,
    methods: Sequence[str] | None = None,
    mapping_config: StructuredMappingConfig | None = None,
) -> dict[str, Any]:
    """Fit the transfer ``methods`` (:mod:`frugalrl.transfer.methods`; default ``"auto"``) from
    ``sources`` to ``target``, choose among them and the target-only models on validation data,
    and write the models, the synthetic datasets and a report of the held-out target error into
    ``out`` (see the module docstring); returns the report (the content of ``results.json``).
    ``config`` (an already validated :class:`GAANConfig`) replaces ``overrides``; fields named
    ``mapping.FIELD`` in ``overrides`` set the structured / GW mappings' config, which
    ``mapping_config`` replaces (:func:`mapping_config_from_overrides`).
    ``allow_import`` lets a dataset's metadata ``env_id`` be an unregistered or
    ``"module:Env"`` id, which Gymnasium imports (:func:`frugalrl.envs.ids.check_env_id`)."""
    started = time.perf_counter()
    args = _check_arguments(
        sources,
        out,
        overrides=overrides,
        seed=seed,
        held_out_fraction=held_out_fraction,
        allow_large=allow_large,
        config=config,
        mapping_config=mapping_config,
    )
    # Load and check everything before writing anything.
    seeds = _Seeds.derive(args.seed)
    inputs = _load_inputs(sources, target, args.frac, seeds.split, allow_import=allow_import)
    plan = _plan_run(inputs, methods, args.cfg, args.seed, progress=progress)
    maps = _fit_mappings(inputs, plan.methods, args.cfg, args.mcfg, seeds, progress=progress)
    candidates, synthetic = _fit_all_candidates(inputs, plan.methods, maps, args.cfg, seeds)
    choice = _choose_and_refit(inputs, plan, maps, candidates, synthetic, seeds, args.seed)
    outputs = _write_outputs(args.out_dir, inputs, maps, choice, candidates, args.seed)
    report = _report(args, inputs, plan, maps, candidates, choice, outputs, started=started)
    atomic_write_json(args.out_dir / "results.json", report)
    atomic_write_text(args.out_dir / "summary.md", _summary_md(report))
    return report


def _check_arguments(
    sources: Sequence[PathLike],
    out: PathLike,
    *,
    overrides: Mapping[str, str] | None,
    seed: int,
    held_out_fraction: float,
    allow_large: bool,
    config: GAANConfig | None,
    mapping_config: StructuredMappingConfig | None,
) -> _Args:
    """Check the arguments of :func:`run_transfer` that need no data — the sources a non-empty
    list, the seed, the held-out fraction in (0, 1), ``out`` not a file — and build the GAAN and
    mapping configs (``config`` / ``mapping_config``, else from ``overrides``), raising a
    :class:`~frugalrl.errors.FrugalError` at the first bad one."""
    if isinstance(sources, str | os.PathLike) or not isinstance(sources, Sequence):
        raise ParameterError("sources must be a list of dataset paths or minari:IDs")
    if len(sources) == 0:
        raise EmptyDataError("no source dataset given; pass at least one --source")
    seed = check_seed(seed)
    frac = float(held_out_fraction)
    if not (math.isfinite(frac) and 0.0 < frac < 1.0):
        raise ParameterError(f"held_out_fraction must lie in (0, 1), got {held_out_fraction!r}")
    out_dir = Path(out)
    if out_dir.exists() and not out_dir.is_dir():
        raise ParameterError(f"--out {out_dir} exists and is not a folder; choose another path")
    gaan_overrides, mapping_overrides = split_overrides(overrides)
    cfg = (
        config
        if config is not None
        else gaan_config_from_overrides(gaan_overrides, allow_large=allow_large)
    )
    mcfg = (
        mapping_config
        if mapping_config is not None
        else mapping_config_from_overrides(mapping_overrides, allow_large=allow_large)
    )
    return _Args(seed=seed, frac=frac, out_dir=out_dir, cfg=cfg, mcfg=mcfg)


def _load_inputs(
    sources: Sequence[PathLike],
    target: PathLike,
    frac: float,
    split_seed: int,
    *,
    allow_import: bool,
) -> _Inputs:
    """Load the target and every source (:func:`load_domain`; a bad file raises there), split
    the target rows by episode (``frac`` held out, seeded by ``split_seed``) with the target
    normalizer, and bring each source into its own normalized units (:func:`_normalize_source`),
    recording what the report says of it."""
    tgt = load_domain(target, role="target", allow_import=allow_import)
    srcs = [
        load_domain(s, role=f"source {i + 1}", allow_import=allow_import)
        for i, s in enumerate(sources)
    ]
    names = _unique_names(srcs)
    parts = split_target(tgt, frac, rng=np.random.default_rng(split_seed))
    src_sets: list[Triplets] = []
    src_norms: list[TripletNormalizer] = []
    src_info: list[dict[str, Any]] = []
    for name, d in zip(names, srcs, strict=True):
        data, norm, info = _normalize_source(name, d, parts.train)
        src_sets.append(data)
        src_norms.append(norm)
        src_info.append(info)
    return _Inputs(
        tgt=tgt,
        parts=parts,
        names=names,
        src_sets=src_sets,
        src_norms=src_norms,
        src_info=src_info,
        same_space=[bool(s["same_spaces"]) for s in src_info],
    )


def _normalize_source(
    name: str, d: Domain, train: Triplets
) -> tuple[Triplets, TripletNormalizer, dict[str, Any]]:
    """One source in its normalized units — as stored where it was saved with its normalizer,
    else z-scored by a normalizer fitted on it — with that normalizer and its entry of the
    report's ``"sources"`` (whether it has the dimensions of the target ``train`` rows)."""
    if d.normalizer is not None:
        norm, how = d.normalizer, "saved with the data"
        data = d.triplets
    else:
        norm, how = TripletNormalizer.from_data(d.triplets, kind="zscore"), "z-score fitted"
        data = norm.transform(d.triplets)
    info = {
        "name": name,
        "origin": d.origin,
        "rows": len(data),
        "obs_dim": data.obs_dim,
        "act_dim": data.act_dim,
        "same_spaces": (data.obs_dim, data.act_dim) == (train.obs_dim, train.act_dim),
        "normalizer": norm.to_dict(),
        "normalizer_source": how,
    }
    return data, norm, info


def _plan_run(
    inputs: _Inputs,
    methods: Sequence[str] | None,
    cfg: GAANConfig,
    seed: int,
    *,
    progress: bool,
) -> _RunPlan:
    """Settle what the run does before fitting anything: resolve the ``methods`` (an unknown one
    raises), describe the split and warn when it is too small, print the plan and the warnings
    when ``progress``, and build the test sets — the held-out rows and, where the target's env
    allows it, the uniform state box (:func:`_uniform_box`)."""
    parts = inputs.parts
    chosen_methods = resolve_methods(methods, same_space=any(inputs.same_space))
    split_info = _split_info(parts.split, inputs.tgt.episode_lengths)
    warnings = _split_warnings(split_info)
    text = _plan(
        chosen_methods, inputs.names, inputs.src_sets, inputs.same_space, cfg, len(parts.train)
    )
    if progress:
        print(f"frugalrl transfer: {text}", file=sys.stderr, flush=True)
        for w in warnings:
            print(f"  warning: {w}", file=sys.stderr, flush=True)
    tests: dict[str, Triplets] = {"held_out": parts.test}
    box_note = _uniform_box(inputs.tgt, parts.normalizer, parts.train, len(parts.test), seed, tests)
    return _RunPlan(
        methods=chosen_methods,
        split_info=split_info,
        warnings=warnings,
        text=text,
        tests=tests,
        box_note=box_note,
    )


def _fit_mappings(
    inputs: _Inputs,
    methods: Sequence[str],
    cfg: GAANConfig,
    mcfg: StructuredMappingConfig,
    seeds: _Seeds,
    *,
    progress: bool,
) -> _Mappings:
    """Learn the mappings between the spaces that ``methods`` ask for: ``T̂_T`` on the target
    training rows (once, shared), then Algorithm 3's GAAN (one mapping per source against it)
    and the structured / GW mappings, each with the synthetic target rows it makes of every
    source (:func:`~frugalrl.transfer.fit_multi_source`, :func:`_structured_rows`)."""
    train, names, src_sets = inputs.parts.train, inputs.names, inputs.src_sets
    groups: list[_Group] = []
    fits: list[GAANResult] = []
    t_model = None
    if any(m in MAPPING_KINDS for m in methods):
        t_model, _ = fit_transition_model(train, cfg.transition, seed=seeds.model)
    if "gaan" in methods:
        fits = fit_multi_source(
            src_sets, train, cfg, seed=seeds.gaan, transition_model=t_model, progress=progress
        )
        gaan_rows = [f.mapping.to_target(s) for f, s in zip(fits, src_sets, strict=True)]
        groups.append(("gaan", list(names), gaan_rows))
    structured_maps: dict[str, Any] = {}
    for method in ("structured", "gw"):
        if method in methods:
            rows, maps = _structured_rows(
                method, src_sets, train, cfg, mcfg, t_model, seeds.mapping
            )
            groups.append((method, [f"{method}({nm})" for nm in names], rows))
            structured_maps.update({f"{method}-{nm}": m for nm, m in zip(names, maps, strict=True)})
    return _Mappings(groups=groups, fits=fits, structured_maps=structured_maps)


def _fit_all_candidates(
    inputs: _Inputs,
    methods: Sequence[str],
    maps: _Mappings,
    cfg: GAANConfig,
    seeds: _Seeds,
) -> tuple[list[Candidate], list[Triplets]]:
    """Fit every candidate on the target training split: every target-only class and the mixes
    with the GAAN's synthetic rows (:func:`~frugalrl.models.recommend.fit_candidates`), the
    mixes with each other mapping's rows, the mapping-residual models on each mapping's rows
    (:func:`_mapping_residual_candidates`) and the same-space sources' models
    (:func:`_source_candidates`); returns them and every synthetic set in the order the
    candidates' ``synthetic`` indices count them."""
    train, t_norm, names = inputs.parts.train, inputs.parts.normalizer, inputs.names
    groups = maps.groups
    first = groups[0][2] if groups and groups[0][0] == "gaan" else []
    candidates = fit_candidates(
        train, first, names if first else [], t_norm, cfg.transition, seed=seeds.mixed
    )
    synthetic: list[Triplets] = []  # every mapping's rows, in the order of `groups`
    synthetic += first
    for method, labels, rows in groups:
        if method != "gaan":
            candidates += mix_candidates(
                train,
                rows,
                labels,
                t_norm,
                cfg.transition,
                seed=seeds.mixed,
                first_index=len(synthetic),
                all_name=f"all sources by {method}",
            )
            synthetic += rows
        if "mapping-residual" in methods:
            prior_labels = labels if method != "gaan" else [f"gaan({nm})" for nm in names]
            candidates += _mapping_residual_candidates(
                prior_labels, rows, train, t_norm, cfg, seeds.method
            )
    candidates += _source_candidates(inputs, methods, cfg, seeds.method)
    return candidates, synthetic


def _mapping_residual_candidates(
    labels: Sequence[str],
    rows: Sequence[Triplets],
    train: Triplets,
    t_norm: TripletNormalizer,
    cfg: GAANConfig,
    seed: int,
) -> list[Candidate]:
    """The ``mapping-residual`` candidates of one mapping: for each source's synthetic
    ``rows``, a model fitted on them (:func:`~frugalrl.transfer.methods.mapping_model`) used as
    a prior and corrected on the target training rows
    (:func:`~frugalrl.transfer.methods.correction_candidates`)."""
    out: list[Candidate] = []
    for label, syn in zip(labels, rows, strict=True):
        prior = mapping_model(syn, t_norm, cfg.transition, seed=seed)
        out += correction_candidates(
            label,
            prior,
            train,
            t_norm,
            method="mapping-residual",
            transition=cfg.transition,
            seed=seed,
        )
    return out


def _source_candidates(
    inputs: _Inputs, methods: Sequence[str], cfg: GAANConfig, seed: int
) -> list[Candidate]:
    """The same-space methods' candidates (pooling, residual, fine-tuning, ...) of every source
    with the target's dimensions, its rows brought into the target's normalized units
    (:func:`~frugalrl.transfer.methods.source_model_candidates`)."""
    train, t_norm = inputs.parts.train, inputs.parts.normalizer
    out: list[Candidate] = []
    for name, src_rows, norm, same in zip(
        inputs.names, inputs.src_sets, inputs.src_norms, inputs.same_space, strict=True
    ):
        if same:
            out += source_model_candidates(
                methods,
                name,
                in_target_units(src_rows, norm, t_norm),
                train,
                t_norm,
                cfg.transition,
                seed=seed,
            )
    return out


def _choose_and_refit(
    inputs: _Inputs,
    plan: _RunPlan,
    maps: _Mappings,
    candidates: Sequence[Candidate],
    synthetic: Sequence[Triplets],
    seeds: _Seeds,
    seed: int,
) -> _Choice:
    """Recommend a model on the validation rows and score every candidate on the test sets
    (:func:`~frugalrl.models.recommend.recommend`), warn when persistence is recommended on a
    split too small, and refit the recommended model on the training and validation rows (plus
    its synthetic rows) as the final model."""
    parts = inputs.parts
    rec = recommend(candidates, parts.val, plan.tests)
    chosen = next(c for c in candidates if c.label == rec["recommended"])
    warnings = list(plan.warnings)
    if chosen.label == "persistence" and warnings:
        warnings.append(
            "persistence (ŝ′ = s) was recommended on a validation split this small: compare "
            "the next-best models in the table before using it"
        )
    task = _known_task(inputs.tgt.env_id)
    # The recommended model, refitted on training + validation rows (+ its synthetic rows).
    final_rows = Triplets.concatenate([parts.train, parts.val])
    final = chosen.refit_on(
        final_rows,
        synthetic,
        parts.normalizer,
        seed=seeds.mixed,
        info={
            "label": chosen.label,
            "chosen_on": "validation split of the target data",
            "target_rows": len(final_rows),
            "synthetic_sources": [_synthetic_name(maps.groups, i) for i in chosen.synthetic],
            "method": chosen.method,
            "seed": seed,
        },
        task=task,
    )
    return _Choice(rec=rec, chosen=chosen, final=final, task=task, warnings=warnings)


def _write_outputs(
    out_dir: Path,
    inputs: _Inputs,
    maps: _Mappings,
    choice: _Choice,
    candidates: Sequence[Candidate],
    seed: int,
) -> _Outputs:
    """Write, each file atomically, into ``out_dir`` (made here, the run's first write): the
    synthetic rows, the GAAN and structured / GW mappings under ``mappings/``, the final model
    under ``model/``, every candidate under ``candidates/`` and the held-out error figure."""
    t_norm, test = inputs.parts.normalizer, inputs.parts.test
    out_dir.mkdir(parents=True, exist_ok=True)
    synthetic_files = _write_synthetic(out_dir, maps.groups, t_norm, seed)
    mapping_dirs = {}
    for name, fit in zip(inputs.names[: len(maps.fits)], maps.fits, strict=True):
        save_mapping(out_dir / "mappings" / name, fit.mapping)
        mapping_dirs[name] = f"mappings/{name}"
    for label, mapping in maps.structured_maps.items():
        save_structured_mapping(out_dir / "mappings" / label, mapping)
        mapping_dirs[label] = f"mappings/{label}"
    save_predictor(out_dir / "model", choice.final)
    candidate_dirs = _save_candidates(out_dir / "candidates", candidates, choice.task)
    figure = "errors.png"
    _write_figure(
        out_dir / figure,
        {c.label: prediction_errors(c.model.normalized(), test) for c in candidates},
        choice.rec["tests"]["held_out"]["persistence"]["median"],
    )
    return _Outputs(
        synthetic_files=synthetic_files,
        mapping_dirs=mapping_dirs,
        candidate_dirs=candidate_dirs,
        figure=figure,
    )


def _report(
    args: _Args,
    inputs: _Inputs,
    plan: _RunPlan,
    maps: _Mappings,
    candidates: Sequence[Candidate],
    choice: _Choice,
    outputs: _Outputs,
    *,
    started: float,
) -> dict[str, Any]:
    """The run's report, the content of ``results.json``: the settings, the target and the
    sources, every candidate's validation and test errors, the recommendation and the verdict
    on transfer, the GAAN's diagnostics, the outputs and the seconds since ``started``."""
    rec = choice.rec
    verdict = rec["verdicts"].get("held_out", {})
    return {
        "command": "frugalrl transfer",
        "seed": args.seed,
        "held_out_fraction": args.frac,
        "methods": list(plan.methods),
        "mapping_config": (
            to_jsonable(dataclasses.asdict(args.mcfg))
            if any(m in plan.methods for m in ("structured", "gw"))
            else None
        ),
        "plan": plan.text,
        "warnings": choice.warnings,
        "target": _target_report(inputs, plan.split_info),
        "sources": inputs.src_info,
        "gaan_config": args.cfg.to_dict(),
        "errors": rec["tests"]["held_out"],
        "validation_errors": rec["validation"],
        "test_sets": rec["tests"],
        "uniform_box": plan.box_note,
        "best_model": rec["recommended"],
        "recommended_model": rec["recommended"],
        "best_target_only": rec["best_target_only"],
        "best_transfer": rec["best_transfer"],
        "candidate_methods": {c.label: c.method for c in candidates},
        "transfer_verdict": rec["verdicts"],
        "transfer_helped": bool(verdict.get("helped", False)),
        **_comparisons(rec, candidates),
        **_gaan_diagnostics(inputs.names[: len(maps.fits)], maps.fits),
        "outputs": _outputs_report(outputs, choice.chosen, maps.groups),
        "seconds": round(time.perf_counter() - started, 3),
    }


def _target_report(inputs: _Inputs, split_info: dict[str, dict[str, int]]) -> dict[str, Any]:
    """The report's ``"target"``: the target's origin, its rows and how they were split
    (``split_info``: rows and episodes per part), its dimensions, normalizer and env."""
    tgt, parts = inputs.tgt, inputs.parts
    return {
        "origin": tgt.origin,
        "rows": len(tgt.triplets),
        "train_rows": len(parts.train),
        "validation_rows": len(parts.val),
        "held_out_rows": len(parts.test),
        "split": "by episode" if parts.split.by_episode else "trailing blocks of one trajectory",
        "split_episodes": split_info,
        "obs_dim": parts.train.obs_dim,
        "act_dim": parts.train.act_dim,
        "normalizer": parts.normalizer.to_dict(),
        "normalizer_source": parts.normalizer_source,
        "env_id": tgt.env_id,
        "env_kwargs": dict(tgt.env_kwargs) if tgt.env_kwargs is not None else None,
    }


def _comparisons(rec: Mapping[str, Any], candidates: Sequence[Candidate]) -> dict[str, Any]:
    """The report's per-model comparisons on the held-out rows: ``"beats_persistence"`` and
    ``"beats_linear"`` (every model but those two baselines) and ``"transfer_helps"`` (every
    transfer model against the best target-only one, lower median error)."""
    summaries = rec["tests"]["held_out"]
    persistence = summaries["persistence"]["median"]
    linear = summaries["linear LS"]["median"]
    model_labels = [c.label for c in candidates if c.label not in ("persistence", "linear LS")]
    return {
        "beats_persistence": {k: summaries[k]["median"] < persistence for k in model_labels},
        "beats_linear": {k: summaries[k]["median"] < linear for k in model_labels},
        "transfer_helps": {
            c.label: summaries[c.label]["median"] < summaries[rec["best_target_only"]]["median"]
            for c in candidates
            if c.is_transfer
        },
    }


def _gaan_diagnostics(names: Sequence[str], fits: Sequence[GAANResult]) -> dict[str, Any]:
    """The report's GAAN diagnostics per source (``names``, one per fit in ``fits``):
    ``"gaan_diagnostics"`` (the mapped rows' coverage of the target's state range after the
    first and the last adversarial iteration) and ``"final_discriminator_accuracy"``."""
    return {
        "gaan_diagnostics": {
            name: {
                "mapped_coverage_first_last": [
                    float(f.history.mapped_coverage[0]),
                    float(f.history.mapped_coverage[-1]),
                ]
                if len(f.history.mapped_coverage)
                else None,
                "meaning": "range of the mapped states (q1-q99) over the target training "
                "states', per column, averaged: 0 = collapsed, 1 = as wide as the target",
            }
            for name, f in zip(names, fits, strict=True)
        },
        "final_discriminator_accuracy": {
            name: float(f.history.discriminator_accuracy[-1])
            if len(f.history.discriminator_accuracy)
            else None
            for name, f in zip(names, fits, strict=True)
        },
    }


def _outputs_report(
    outputs: _Outputs, chosen: Candidate, groups: Sequence[_Group]
) -> dict[str, Any]:
    """The report's ``"outputs"``: every file and folder written, and what the final model (the
    ``chosen`` candidate refitted) was trained on."""
    return {
        "synthetic": outputs.synthetic_files.get("gaan"),
        "synthetic_by_method": outputs.synthetic_files,
        "mappings": outputs.mapping_dirs,
        "model": "model",
        "model_label": chosen.label,
        "model_trained_on": "target training + validation rows"
        + (
            " + synthetic rows of "
            + ", ".join(_synthetic_name(groups, i) for i in chosen.synthetic)
            if chosen.synthetic
            else ""
        )
        + ("" if chosen.refit is None else f" ({chosen.method}, with its source model)"),
        "candidates": outputs.candidate_dirs,
        "figure": outputs.figure,
        "summary": "summary.md",
        "results": "results.json",
    }


def _structured_rows(
    method: str,
    sources: Sequence[Triplets],
    train: Triplets,
    cfg: GAANConfig,
    structured: StructuredMappingConfig,
    t_model: Any,
    seed: int,
) -> tuple[list[Triplets], list[Any]]:
    """Synthetic target rows of each source by the structured or GW mapping (``structured``:
    its settings, ``--set mapping.FIELD``; ``T̂_T`` shared with the GAAN), and the mappings."""
    from frugalrl.transfer.structured import MappingConfig, fit_mapping

    rng = np.random.default_rng(seed)
    mcfg = MappingConfig(gaan=cfg, structured=structured)
    out, maps = [], []
    for src in sources:
        fitted = fit_mapping(
            MAPPING_KINDS[method],  # type: ignore[arg-type]
            src,
            train,
            mcfg,
            rng,
            transition_model=t_model,
        )
        out.append(fitted.to_target(src))
        maps.append(fitted.mapping)
    return out, maps


def _synthetic_name(groups: Sequence[tuple[str, list[str], list[Triplets]]], index: int) -> str:
    """The source label of synthetic set ``index`` (counting through every mapping's sets)."""
    for _, labels, _ in groups:
        if index < len(labels):
            return labels[index]
        index -= len(labels)
    raise IndexError(index)


def _write_synthetic(
    out_dir: Path,
    groups: Sequence[tuple[str, list[str], list[Triplets]]],
    norm: TripletNormalizer,
    seed: int,
) -> dict[str, str]:
    """One npz of synthetic target triplets per mapping method (``synthetic.npz`` for the GAAN,
    ``synthetic-<method>.npz`` for the others); returns ``{method: file}``."""
    files = {}
    for method, labels, rows in groups:
        file = "synthetic.npz" if method == "gaan" else f"synthetic-{method}.npz"
        save_npz(
            out_dir / file,
            Triplets.concatenate(rows),
            normalizer=norm,
            metadata={
                "normalized": True,
                "description": f"synthetic target triplets M(D_S) of the {method} mapping, "
                "normalized target units",
                "sources": labels,
                "rows_per_source": [len(r) for r in rows],
                "seed": seed,
            },
        )
        files[method] = file
    return files


def _slug(label: str) -> str:
    keep = "".join(c if c.isalnum() or c in "-_." else "-" for c in label)
    return "-".join(p for p in keep.split("-") if p) or "model"


def _save_candidates(folder: Path, candidates: Sequence[Any], task: str | None) -> dict[str, str]:
    """Every candidate (fitted on the training split) as a bundle ``candidates/<slug>/``."""
    out = {}
    for c in candidates:
        info = {**dict(c.model.info), "label": c.label, "method": c.method}
        info["fitted_on"] = "target training split"
        if task is not None:
            info["task"] = task
        name = _slug(c.label)
        save_predictor(folder / name, replace(c.model, info=info))
        out[c.label] = f"candidates/{name}"
    return out


MIN_CHOICE_ROWS = 50
"""Fewest validation (and held-out) rows below which the split is reported as too small."""


def _split_info(split: Any, lengths: Sequence[int] | None) -> dict[str, dict[str, int]]:
    """Rows and episodes of each part of the split."""
    ep_of_row = (
        np.repeat(np.arange(len(lengths)), np.asarray(lengths))
        if lengths is not None
        else np.zeros(len(split.train) + len(split.val) + len(split.test), dtype=int)
    )
    return {
        part: {"rows": len(idx), "episodes": int(np.unique(ep_of_row[idx]).size)}
        for part, idx in (
            ("train", split.train),
            ("validation", split.val),
            ("held_out", split.test),
        )
    }


def _split_warnings(info: Mapping[str, Mapping[str, int]]) -> list[str]:
    """Say when the validation or held-out split is too small to choose or to judge."""
    out = []
    for part, what in (("validation", "the model choice"), ("held_out", "the held-out report")):
        rows, eps = info[part]["rows"], info[part]["episodes"]
        if rows < MIN_CHOICE_ROWS or eps < 2:
            out.append(
                f"{what} rests on {rows} {part.replace('_', '-')} rows from {eps} episode(s): "
                f"too few to choose or judge reliably (fewer than {MIN_CHOICE_ROWS} rows or 2 "
                "episodes); record more target episodes"
            )
    return out


REFERENCE_RUN_CPU_SECONDS = 388.0
"""CPU seconds of ``frugalrl transfer`` at its defaults (methods auto, a 10 000-row Pendulum
source with the target's spaces, 200 target rows) on one core of the project machine
(``benchmarks/transfer_user_path.py --g 14 --L 200``, ``results/transfer/user_path.jsonl``): the
basis of the time the printed plan expects."""
REFERENCE_RUN_ROWS = 10_000
"""Source rows of that reference run."""
REFERENCE_RUN_ITERATIONS = 20
"""Adversarial iterations of that reference run (the GAAN default)."""


def _plan(
    methods: Sequence[str],
    names: Sequence[str],
    sources: Sequence[Triplets],
    same_space: Sequence[bool],
    cfg: GAANConfig,
    train_rows: int,
) -> str:
    """What the run will fit, before it starts (the cost of a long run)."""
    rows = sum(len(s) for s in sources)
    parts = [f"{', '.join(methods)} on {len(sources)} source(s) ({rows} rows)"]
    if "gaan" in methods:
        parts.append(
            f"GAAN: {cfg.adversarial_iterations} adversarial iterations per source, autoencoder "
            f"{cfg.autoencoder.epochs} epochs (Table 4.2 defaults take minutes per 10 000 rows "
            "on one core)"
        )
    mlps = 6 + 2 * len(names) * sum(m in methods for m in MAPPING_KINDS)
    mlps += sum(same_space) * sum(m in methods for m in SAME_SPACE_METHODS)
    parts.append(f"≈ {mlps} model fits, target training split {train_rows} rows")
    scale = rows / REFERENCE_RUN_ROWS
    if "gaan" in methods:
        scale *= cfg.adversarial_iterations / REFERENCE_RUN_ITERATIONS
    parts.append(
        f"expected ≈ {REFERENCE_RUN_CPU_SECONDS * scale / 60:.0f} min CPU on one core (scaled by "
        f"source rows{' and adversarial iterations' if 'gaan' in methods else ''} from "
        f"{REFERENCE_RUN_CPU_SECONDS:.0f} s measured for one {REFERENCE_RUN_ROWS}-row source with "
        "every auto method, benchmarks/transfer_user_path.py; fewer methods take less, a shared "
        "machine longer)"
    )
    return "; ".join(parts)


def _known_task(env_id: str | None) -> str | None:
    """``env_id`` if it has a built-in task spec (the bundle records it), else None."""
    from frugalrl.models.tasks import known_tasks

    return env_id if env_id is not None and env_id in known_tasks() else None


BOX_PHYSICS_TOLERANCE = 1e-3
"""Largest :func:`~frugalrl.models.testsets.simulator_mismatch` of the target rows for which
the simulator is taken to have the target's physics (data recorded from it give ≈ 1e-6)."""


def _uniform_box(
    tgt: Domain,
    norm: TripletNormalizer,
    train: Triplets,
    n: int,
    seed: int,
    tests: dict[str, Triplets],
) -> dict[str, Any]:
    """Add a uniform-state-box test set of the target's env to ``tests`` (normalized with the
    target normalizer) where that is possible and the env's physics are verified against the
    target's own training rows; say why not otherwise. An env id alone cannot carry changed
    physics (a power, gravity or mass set after ``gym.make``), so a simulator whose one-step
    predictions of the target rows differ from the recorded next states is refused."""
    env_id = tgt.env_id
    if env_id is None:
        return {"used": False, "reason": "the target metadata name no Gymnasium env (env_id)"}
    from frugalrl.models.testsets import simulator_mismatch, uniform_box_triplets

    kwargs = dict(tgt.env_kwargs or {})
    try:
        mismatch = simulator_mismatch(
            norm.inverse_transform(train), env_id=env_id, env_kwargs=kwargs
        )
        if mismatch > BOX_PHYSICS_TOLERANCE:
            made = f"gymnasium.make({env_id!r}" + "".join(f", {k}={v!r}" for k, v in kwargs.items())
            return {
                "used": False,
                "simulator_mismatch": mismatch,
                "reason": f"the target rows do not follow {made}) (one-step mismatch "
                f"{mismatch:.3g} standard deviations > {BOX_PHYSICS_TOLERANCE:g}): their physics "
                "differ from the simulator's, so a box test from it would score the wrong "
                "system; give the physics as env_kwargs in the target metadata, or build the "
                "box test with your own env (frugalrl.models.uniform_box_triplets)",
            }
        low, high, box_from = _box_bounds(env_id, kwargs, norm.inverse_transform(train))
        box = uniform_box_triplets(
            max(1000, n),
            rng=np.random.default_rng(child_seeds(seed, 5)[4]),
            env_id=env_id,
            env_kwargs=kwargs,
            low=low,
            high=high,
        )
        if (box.obs_dim, box.act_dim) != (train.obs_dim, train.act_dim):
            return {"used": False, "reason": f"{env_id} has other dimensions than the data"}
        tests["uniform_box"] = norm.transform(box)
    except FrugalError as exc:
        return {"used": False, "reason": str(exc)}
    return {
        "used": True,
        "env_id": env_id,
        "env_kwargs": kwargs,
        "rows": len(box),
        "box_from": box_from,
        "simulator_mismatch": mismatch,
    }


def _box_bounds(
    env_id: str, kwargs: Mapping[str, Any], rows: Triplets
) -> tuple[np.ndarray | None, np.ndarray | None, str]:
    """The state box of the uniform test: the env's observation space where it is bounded
    (``None, None``: :func:`uniform_box_triplets` takes it); where it is not (MuJoCo envs), the
    range of the target rows' states and next states, which says so."""
    from frugalrl.envs.ids import make_env

    env = make_env(env_id, **dict(kwargs))
    try:
        space = env.observation_space
        bounded = isinstance(space, gym.spaces.Box) and bool(
            np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
        )
    finally:
        env.close()
    if bounded:
        return None, None, "the env's observation space"
    states = np.concatenate([rows.obs, rows.next_obs])
    return (
        states.min(axis=0),
        states.max(axis=0),
        "the range of the target rows' states (the env's observation space is unbounded)",
    )


def _write_figure(path: Path, errors: Mapping[str, np.ndarray], persistence: float) -> None:
    from frugalrl.evaluation.plotting import box_figure

    fig = box_figure(
        dict(errors),
        ylabel="‖T(s,a) − s′‖² (normalized)",
        title="held-out target prediction error",
        log=True,
        reference={"persistence median": persistence},
    )
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def _ci(s: Mapping[str, Any]) -> str:
    return f"{s['median']:.4g} [{s['median_ci_lo']:.4g}, {s['median_ci_hi']:.4g}]"


def _summary_md(report: Mapping[str, Any]) -> str:
    """``summary.md``: the report in words — the data, the methods and the split with its
    warnings (:func:`_summary_intro`), whether transfer helped and the GAAN's diagnostics
    (:func:`_summary_findings`), one error table per test set (:func:`_summary_tables`) and the
    outputs (:func:`_summary_outputs`)."""
    lines = [
        *_summary_intro(report),
        *_summary_findings(report),
        *_summary_tables(report),
        *_summary_outputs(report),
    ]
    return "\n".join(lines) + "\n"


def _summary_intro(report: Mapping[str, Any]) -> list[str]:
    """The summary's opening lines: the target and its split into parts, the sources, the
    methods with the plan, the rows and episodes of each part, and every warning."""
    t = report["target"]
    lines = [
        "# frugalrl transfer",
        "",
        f"Target `{t['origin']}`: {t['rows']} rows ({t['train_rows']} for training, "
        f"{t['validation_rows']} for validation (model choice), {t['held_out_rows']} held out "
        f"for this report; split {t['split']}; normalizer: {t['normalizer_source']}).",
        "Sources: "
        + ", ".join(
            f"`{s['origin']}` ({s['rows']} rows, as {s['name']})" for s in report["sources"]
        )
        + ".",
        "",
    ]
    lines.append(f"Methods: {', '.join(report['methods'])} ({report['plan']}).")
    lines.append("")
    split = t["split_episodes"]
    lines.append(
        "Split: "
        + "; ".join(f"{k} {v['rows']} rows / {v['episodes']} episode(s)" for k, v in split.items())
        + "."
    )
    lines.append("")
    for w in report["warnings"]:
        lines += [f"**Warning:** {w}.", ""]
    return lines


def _summary_findings(report: Mapping[str, Any]) -> list[str]:
    """The summary's findings: on each test set whether transfer helped (the best transfer
    against the best target-only model, both chosen on validation data), the GAAN mappings'
    coverage and discriminator accuracy, and whether and over what the uniform box was used."""
    lines: list[str] = []
    for name, v in report["transfer_verdict"].items():
        where = "held-out target data" if name == "held_out" else f"the {name} test set"
        word = "HELPED" if v["helped"] else "did NOT help"
        table = report["test_sets"][name]
        apart = ", CIs apart" if v["clearly"] else (", CIs overlap" if v["helped"] else "")
        lines.append(
            f"**On {where}, transfer {word}**: best transfer model {v['best_transfer']} "
            f"median {_ci(table[v['best_transfer']])} vs best target-only model "
            f"{v['best_target_only']} {_ci(table[v['best_target_only']])} (both chosen on "
            f"validation data{apart}); beats persistence: {v['beats_persistence']}, beats "
            f"linear LS: {v['beats_linear']}."
        )
        lines.append("")
    for name, d in report.get("gaan_diagnostics", {}).items():
        cov = d["mapped_coverage_first_last"]
        if cov is not None:
            acc = report["final_discriminator_accuracy"].get(name)
            lines.append(
                f"GAAN mapping of {name}: coverage of the target's state range by the mapped "
                f"rows {cov[0]:.3g} after the first adversarial iteration, {cov[1]:.3g} after "
                "the last (1 = as wide as the target's)"
                + (f"; final discriminator accuracy {acc:.3g}" if acc is not None else "")
                + "."
            )
            lines.append("")
    box = report["uniform_box"]
    if not box.get("used"):
        lines.append(f"No uniform-state-box test: {box.get('reason')}.")
    elif box.get("box_from", "").startswith("the range"):
        lines.append(f"Uniform-state-box test over {box['box_from']}.")
    lines.append("")
    return lines


def _summary_tables(report: Mapping[str, Any]) -> list[str]:
    """One Markdown table per test set: every model's test median with its 95 % bootstrap CI,
    quartiles and mean, beside its validation median."""
    lines: list[str] = []
    for name, table in report["test_sets"].items():
        title = "held-out target data" if name == "held_out" else f"{name} test set"
        lines += [
            f"Error ‖T(s,a) − s′‖² on normalized target triplets, {title} (median with 95 % "
            "bootstrap CI over rows; lower is better):",
            "",
            "| model | median [95% CI] | q25 | q75 | mean | validation median |",
            "|---|---|---|---|---|---|",
        ]
        for label, s in table.items():
            v = report["validation_errors"][label]["median"]
            lines.append(
                f"| {label} | {_ci(s)} | {s['q25']:.4g} | {s['q75']:.4g} | {s['mean']:.4g} "
                f"| {v:.4g} |"
            )
        lines.append("")
    return lines


def _summary_outputs(report: Mapping[str, Any]) -> list[str]:
    """The summary's closing lines: the recommended model's bundle and what it was trained on,
    the candidates' bundles, the other outputs and the error figure."""
    out = report["outputs"]
    return [
        f"Recommended model (lowest validation median): **{report['recommended_model']}**, "
        f"saved as a bundle in `{out['model']}/` (trained on {out['model_trained_on']}; load "
        "it with `frugalrl.models.load_predictor` or `ModelEnv.load`).",
        "",
        "Every candidate, as fitted on the training split, is saved as a bundle in "
        "`candidates/` (the folder of each is in `results.json`, `outputs.candidates`).",
        "",
        "Other outputs: "
        + ", ".join(f"`{f}` ({m} synthetic rows)" for m, f in out["synthetic_by_method"].items())
        + (", " if out["synthetic_by_method"] else "")
        + "mappings in `mappings/`, `results.json`.",
        "",
        "![errors](errors.png)",
    ]


def _is_transfer_output(folder: Path) -> bool:
    """Whether ``folder`` holds a previous ``frugalrl transfer`` output (its ``results.json``,
    or the ``synthetic.npz`` it writes first)."""
    if (folder / "synthetic.npz").is_file():
        return True
    try:
        results = json.loads((folder / "results.json").read_text(encoding="utf-8"))
    except (OSError, ValueError, RecursionError):
        return False
    return isinstance(results, dict) and results.get("command") == "frugalrl transfer"


def check_out_dir(out_dir: Path, *, force: bool) -> None:
    """Refuse ``out_dir`` when it is a file (:class:`ParameterError`), or an existing non-empty
    folder (a lock file aside) that is not a previous ``frugalrl transfer`` output, unless
    ``force`` (:class:`ConfigError`): its files would be overwritten."""
    if out_dir.exists() and not out_dir.is_dir():
        raise ParameterError(f"--out {out_dir} exists and is not a folder; choose another path")
    check_out_folder(out_dir, force=force, is_own=_is_transfer_output, what="frugalrl transfer")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Add the options of ``frugalrl transfer`` to ``parser``."""
    parser.add_argument(
        "--source",
        action="append",
        default=None,
        metavar="DATA",
        help="source dataset: a frugalrl .npz file or minari:DATASET_ID (repeatable)",
    )
    parser.add_argument("--target", default=None, metavar="DATA", help="target dataset")
    parser.add_argument(
        "--method",
        action="append",
        default=None,
        metavar="M",
        help="transfer method(s), repeatable or comma-separated: auto (default: gaan, "
        "mapping-residual, and pooling, residual, residual-mlp, finetune for a source with the "
        "target's dimensions), gaan, structured, gw, mapping-residual, pooling, residual, "
        "residual-mlp, finetune",
    )
    parser.add_argument("--out", default=None, help="output folder")
    parser.add_argument(
        "--force",
        action="store_true",
        help="write into an existing folder that is not a previous frugalrl transfer output",
    )
    add_config_arguments(
        parser,
        config_help="GAAN config (TOML tables as in GAANConfig.to_dict, e.g. [autoencoder])",
        set_help="override a GAAN config field by dotted path, e.g. autoencoder.epochs=10 "
        "(repeatable)",
    )
    add_seed_arguments(
        parser, default_help="default: one run with seed 0; several write OUT/seed=S/"
    )
    parser.add_argument(
        "--held-out",
        type=float,
        default=0.2,
        dest="held_out",
        help="fraction of the target rows held out for the report (default 0.2)",
    )
    parser.add_argument("--no-progress", action="store_true", help="hide progress bars")
    parser.add_argument(
        "--allow-import",
        action="store_true",
        dest="allow_import",
        help="let a dataset's metadata env_id name an unregistered or 'module:Env' Gymnasium id "
        "(Gymnasium imports that module, which runs its code)",
    )


def main(args: argparse.Namespace) -> int:
    """Run ``frugalrl transfer`` from parsed arguments; prints a short summary. A bad input
    raises :class:`~frugalrl.errors.FrugalError` (the CLI prints it as one line) before anything
    is written."""
    gaan_overrides, mapping_overrides = split_overrides(parse_overrides(args.set or []))
    allow_large = getattr(args, "allow_large", False)
    cfg = gaan_config_from_overrides(
        gaan_overrides, config_file=getattr(args, "config", None), allow_large=allow_large
    )
    mcfg = mapping_config_from_overrides(mapping_overrides, allow_large=allow_large)
    seeds = seeds_from_args(args) or [0]
    if getattr(args, "show_config", False):
        print(f"frugalrl transfer: GAAN config (thesis Algorithm 3, Table 4.2); seeds {seeds}")
        print("\n".join(describe(cfg)))
        print("structured and GW mappings (--set mapping.FIELD=VALUE):")
        print("\n".join(describe(mcfg, prefix=MAPPING_PREFIX)))
        return 0
    missing = [f for f, v in (("--source", args.source), ("--target", args.target)) if not v]
    if not args.out:
        missing.append("--out")
    if missing:
        raise ConfigError(f"frugalrl transfer needs {', '.join(missing)} (see --help)")
    if args.method:
        resolve_methods(args.method, same_space=True)  # unknown names fail before any work
    outs = [Path(args.out) if len(seeds) == 1 else Path(args.out) / f"seed={s}" for s in seeds]
    for out in outs:
        check_out_dir(out, force=getattr(args, "force", False))
    # Every output folder is locked for the whole command: a second run into one fails at once
    # (OutputError); on an error, what the locks created is removed where nothing was written.
    with hold_out_folders(outs):
        for seed, out in zip(seeds, outs, strict=True):
            _run_one_seed(args, cfg, mcfg, seed, out)
    return 0


def _run_one_seed(
    args: argparse.Namespace,
    cfg: GAANConfig,
    mcfg: StructuredMappingConfig,
    seed: int,
    out: Path,
) -> None:
    """One run of ``frugalrl transfer`` (one seed) into ``out``, and its printed summary."""
    report = run_transfer(
        args.source,
        args.target,
        out,
        config=cfg,
        mapping_config=mcfg,
        seed=seed,
        held_out_fraction=args.held_out,
        progress=not args.no_progress,
        allow_import=getattr(args, "allow_import", False),
        methods=getattr(args, "method", None),
    )
    errs = report["errors"]
    print(
        "frugalrl transfer: held-out median error "
        + ", ".join(f"{k} {v['median']:.4g}" for k, v in errs.items())
    )
    verdict = report["transfer_verdict"].get("held_out")
    if verdict:
        print(
            f"  transfer {'helped' if verdict['helped'] else 'did NOT help'}: "
            f"{verdict['best_transfer']} {verdict['transfer_median']:.4g} vs "
            f"{verdict['best_target_only']} {verdict['target_only_median']:.4g}"
        )
    print(
        f"  recommended (chosen on validation): {report['recommended_model']}, saved in "
        f"{out}/model; every candidate in {out}/candidates; outputs in {out} "
        f"({report['seconds']:.1f} s)"
    )
    for w in report.get("warnings", []):
        print(f"  warning: {w}")
