"""Result of sample-aware IRL and the learned reward it defines (thesis §3.4, SPEC §5).

:class:`IRLResult` holds ``(θ*, γ*, η*, F*)``, the optimization history, a JSON-able summary of
the problem settings and the validation of the learned reward (:class:`IRLValidation`: the optimal
policy of ``(r_θ*, γ*)`` beside the expert, flagged when far from it); it saves to
``<prefix>.npz`` (arrays) then ``<prefix>.json`` (metadata, written last, holding the SHA-256 of
the npz: a pair mixed from two saves is refused on load), atomically, without pickle, and loads
back with every field type-checked and its value checked against the problem settings the result
records (``settings["problem"]``: ``θ*`` and every iterate in the set Θ, ``γ* ∈ [0, γ_max]``,
``F* ≥ 0``, ``η*`` of the policy's length, ``θ*, γ*, F*`` the last iterate of the history, the
reward features present when they were quadratic forms). Both files are read with a size limit
(:func:`frugalrl._io.read_bounded`), and an npz member whose header claims more data than the
limit is refused before anything is allocated. The learned reward ``r_θ*(s, a) = φ(s, a)ᵀθ*`` with
discount ``γ*`` is available as a pure batched function (:class:`LearnedReward`) and as a
Gymnasium wrapper (:func:`learned_reward_wrapper`, built on
:class:`frugalrl.envs.RewardFunctionWrapper`), so any forward learner (REINFORCE, SB3) trains on
``(r_θ*, γ*)``.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import zipfile
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from frugalrl._io import atomic_write_bytes, atomic_write_json, npy_claim, read_bounded
from frugalrl._validation import FloatArray, as_float_array, check_discount
from frugalrl.envs.wrappers import RewardFunctionWrapper
from frugalrl.errors import (
    DataFormatError,
    FrugalError,
    NonFiniteError,
    ParameterError,
    ShapeError,
)
from frugalrl.irl.features import QuadraticFormFeatures, StateActionFeatureFn
from frugalrl.irl.validation import IRLValidation

__all__ = [
    "FORMAT_NAME",
    "FORMAT_VERSION",
    "IRLHistory",
    "IRLResult",
    "LearnedReward",
    "learned_reward_wrapper",
]

FORMAT_NAME = "frugalrl.irl.IRLResult"
"""``format`` field of a saved result."""
FORMAT_VERSION = 2
"""``version`` field of a saved result (2: validation and the npz digest)."""

_ARRAY_NAMES = (
    "history_theta",
    "history_gamma",
    "history_value",
    "history_grad_theta",
    "history_grad_gamma",
    "history_step",
    "start_points",
    "start_values",
)
JSON_MAX_BYTES = 16 * 2**20
"""Size limit of a saved result's ``.json`` (a real one is a few KiB)."""
NPZ_MAX_BYTES = 64 * 2**20
"""Size limit of a saved result's ``.npz``, and of the arrays its headers claim."""
THETA_SET_TOL = 1e-9
"""Tolerance of the Θ membership test (projections are exact up to rounding)."""
_PROBLEM_KEYS = ("theta_set", "reward_dim", "n_params", "gamma_max")
"""Fields of ``settings["problem"]`` a result is checked against (``IRLProblem.summary``)."""
_META_KEYS = {
    "format",
    "version",
    "theta",
    "gamma",
    "eta",
    "value",
    "multiplier",
    "inner_status",
    "converged",
    "stop_reason",
    "n_iterations",
    "settings",
    "reward_features",
    "validation",
    "npz_sha256",
}


def _frozen(name: str, x: Any, ndim: int) -> FloatArray:
    arr = np.array(as_float_array(name, x, ndim=ndim, finite=False), dtype=np.float64)
    if np.any(np.isnan(arr)):
        raise NonFiniteError(f"{name} holds NaN")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class IRLHistory:
    """Accepted iterates of the outer loop (3.57), the start point first."""

    theta: FloatArray
    """(k, d_θ) reward weights."""
    gamma: FloatArray
    """(k,) discount factors."""
    value: FloatArray
    """(k,) ``F(θ, γ)``."""
    grad_theta: FloatArray
    """(k, d_θ) ``dF/dθ``."""
    grad_gamma: FloatArray
    """(k,) ``dF/dγ``."""
    step: FloatArray
    """(k,) step scale ``t`` used to reach each iterate (0 for the start)."""

    def __post_init__(self) -> None:
        theta = _frozen("history.theta", self.theta, 2)
        k = theta.shape[0]
        object.__setattr__(self, "theta", theta)
        object.__setattr__(self, "grad_theta", _frozen("history.grad_theta", self.grad_theta, 2))
        for name in ("gamma", "value", "grad_gamma", "step"):
            arr = _frozen(f"history.{name}", getattr(self, name), 1)
            if arr.shape != (k,):
                raise ShapeError(f"history.{name} has shape {arr.shape}, expected ({k},)")
            object.__setattr__(self, name, arr)
        if self.grad_theta.shape != theta.shape:
            raise ShapeError("history.grad_theta must have the shape of history.theta")

    def __len__(self) -> int:
        return int(self.theta.shape[0])


@dataclass(frozen=True, eq=False)
class LearnedReward:
    """The learned reward ``r_θ(s, a) = φ(s, a)ᵀθ`` with its discount γ: a pure batched function."""

    features: StateActionFeatureFn
    """Reward features ``φ``: (s, a) → (n, d_θ)."""
    theta: FloatArray
    """(d_θ,) weights."""
    gamma: float
    """Discount factor to learn with."""

    def __post_init__(self) -> None:
        t = as_float_array("theta", self.theta, ndim=(0, 1)).reshape(-1).copy()
        t.setflags(write=False)
        object.__setattr__(self, "theta", t)
        object.__setattr__(self, "gamma", check_discount(self.gamma))

    def __call__(self, states: Any, actions: Any) -> FloatArray:
        """Rewards for (n, d_s) states and (n, d_a) actions: (n,)."""
        phi = np.asarray(self.features(states, actions), dtype=np.float64)
        phi = phi.reshape(-1, 1) if phi.ndim == 1 else phi
        if phi.ndim != 2 or phi.shape[1] != self.theta.size:
            raise ShapeError(
                f"the reward features returned shape {phi.shape}, expected (n, {self.theta.size})"
            )
        r = phi @ self.theta
        if not np.all(np.isfinite(r)):
            raise NonFiniteError("the learned reward is NaN or infinite on this batch")
        return np.asarray(r, dtype=np.float64)


@dataclass(frozen=True, eq=False)
class IRLResult:
    """Solution ``(θ*, γ*)`` of (3.55)-(3.57) with the inner maximizer and the history."""

    theta: FloatArray
    """(d_θ,) reward weights ``θ*``."""
    gamma: float
    """Discount factor ``γ*``."""
    eta: FloatArray
    """(d_η,) inner maximizer ``η*(θ*, γ*)``: the worst learner policy compatible with (3.55)."""
    value: float
    """``F(θ*, γ*)`` (finite)."""
    multiplier: float
    """KKT multiplier ``λ*`` at the solution (``inf`` where F is not differentiable)."""
    inner_status: str
    """Status of the inner problem at the solution (``"optimal"``)."""
    converged: bool
    """Whether the outer loop met a stopping tolerance (not the iteration cap)."""
    stop_reason: str
    """Why the outer loop stopped."""
    n_iterations: int
    """Accepted steps of the best start: every outer iteration takes a joint (θ, γ) step and,
    with ``OuterOptions.gamma_steps``, a γ-only step, so this can be up to twice the outer
    iterations that ``max_iter`` caps."""
    history: IRLHistory
    """Iterates of the best start."""
    start_points: FloatArray
    """(S, d_θ + 1) start points ``[θ, γ]`` of every run."""
    start_values: FloatArray
    """(S,) final ``F`` of every run (``inf`` for a run whose start had infinite F)."""
    settings: dict[str, Any] = field(default_factory=dict)
    """JSON-able summary of the problem and solver options."""
    reward_features: QuadraticFormFeatures | None = None
    """The reward features when they are serializable quadratic forms (saved with the result)."""
    validation: IRLValidation | None = None
    """The optimal policy of ``(r_θ*, γ*)`` beside the expert (:class:`IRLValidation`);
    ``validation.flagged`` says the learned reward does not recover the expert."""

    @property
    def flagged(self) -> bool:
        """Whether the validation flagged this result (its reward does not recover the expert)."""
        return self.validation is not None and self.validation.flagged

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        for name, kind in (("converged", bool), ("inner_status", str), ("stop_reason", str)):
            if not isinstance(getattr(self, name), kind):
                raise ParameterError(
                    f"IRLResult.{name} must be a {kind.__name__}, got {getattr(self, name)!r}"
                )
        if self.inner_status != "optimal":
            raise ParameterError(
                f"IRLResult.inner_status must be 'optimal', got {self.inner_status!r}"
            )
        n_it = self.n_iterations
        if isinstance(n_it, bool) or not isinstance(n_it, int | np.integer) or n_it < 0:
            raise ParameterError(f"IRLResult.n_iterations must be an integer >= 0, got {n_it!r}")
        if not isinstance(self.history, IRLHistory):
            raise ParameterError("IRLResult.history must be an IRLHistory")
        if n_it != len(self.history) - 1:
            raise ShapeError(
                f"IRLResult.n_iterations is {n_it} but the history holds {len(self.history)} "
                "iterates (expected n_iterations + 1)"
            )
        for name in ("gamma", "value", "multiplier"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
                raise ParameterError(f"IRLResult.{name} must be a number, got {v!r}")
        if not float(self.multiplier) >= 0:
            raise ParameterError(f"IRLResult.multiplier must be >= 0, got {self.multiplier!r}")
        if not isinstance(self.settings, dict):
            raise ParameterError("IRLResult.settings must be a dict")
        if self.validation is not None and not isinstance(self.validation, IRLValidation):
            raise ParameterError("IRLResult.validation must be an IRLValidation or None")
        if self.reward_features is not None and not isinstance(
            self.reward_features, QuadraticFormFeatures
        ):
            raise ParameterError("IRLResult.reward_features must be QuadraticFormFeatures or None")
        set_(self, "theta", _frozen("theta", self.theta, 1))
        set_(self, "eta", _frozen("eta", self.eta, 1))
        set_(self, "start_points", _frozen("start_points", self.start_points, 2))
        set_(self, "start_values", _frozen("start_values", self.start_values, 1))
        set_(self, "gamma", check_discount(self.gamma))
        if not math.isfinite(float(self.value)):
            raise NonFiniteError(f"an IRLResult needs a finite F, got {self.value}")
        # F is a (weighted) sum of distances: >= 0 exactly, with no rounding below 0.
        if not float(self.value) >= 0:
            raise ParameterError(f"IRLResult.value F must be >= 0, got {self.value!r}")
        if np.any(self.history.value < 0) or np.any(self.start_values < 0):
            raise ParameterError("the history's and the starts' values of F must be >= 0")
        if self.start_points.shape[0] != self.start_values.shape[0]:
            raise ShapeError("start_points and start_values must have the same number of rows")
        if self.history.theta.shape[1] != self.theta.size:
            raise ShapeError("the history's θ dimension does not match θ*")
        try:
            json.dumps(self.settings, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise ParameterError(f"settings must be JSON-able without NaN/inf: {exc}") from None
        if self.reward_features is not None and self.reward_features.dim != self.theta.size:
            raise ShapeError("reward_features has a different dimension than θ*")
        if "problem" in self.settings:
            _check_problem(self, self.settings["problem"])

    # ---- the learned reward ----
    def reward_function(self, reward_features: StateActionFeatureFn | None = None) -> LearnedReward:
        """``r_θ*(s, a) = φ(s, a)ᵀθ*`` with ``γ*``; ``φ`` defaults to the saved features."""
        phi = reward_features if reward_features is not None else self.reward_features
        if phi is None:
            raise ParameterError(
                "this result does not carry its reward features (they were not quadratic forms); "
                "pass reward_features=φ, the callable used to build the IRLProblem"
            )
        return LearnedReward(phi, self.theta, self.gamma)

    # ---- persistence ----
    def save(self, path_prefix: str | Path) -> tuple[Path, Path]:
        """Write ``<prefix>.npz`` (arrays), then ``<prefix>.json`` (scalars, settings, validation
        and the npz's SHA-256), each atomically; the JSON is written last, so a save interrupted
        between the two leaves a pair that :meth:`load` refuses rather than mixes.

        Returns the two paths ``(json, npz)``.
        """
        js, npz = _paths(path_prefix)
        _require_problem(self.settings)
        rf = self.reward_features
        arrays: dict[str, Any] = {
            "history_theta": self.history.theta,
            "history_gamma": self.history.gamma,
            "history_value": self.history.value,
            "history_grad_theta": self.history.grad_theta,
            "history_grad_gamma": self.history.grad_gamma,
            "history_step": self.history.step,
            "start_points": self.start_points,
            "start_values": self.start_values,
        }
        if rf is not None:
            arrays["reward_matrices"] = rf.matrices
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        blob = buf.getvalue()
        meta = {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "theta": self.theta.tolist(),
            "gamma": float(self.gamma),
            "eta": self.eta.tolist(),
            "value": float(self.value),
            "multiplier": "inf" if math.isinf(self.multiplier) else float(self.multiplier),
            "inner_status": self.inner_status,
            "converged": bool(self.converged),
            "stop_reason": self.stop_reason,
            "n_iterations": int(self.n_iterations),
            "settings": self.settings,
            "reward_features": None
            if rf is None
            else {"state_dim": rf.state_dim, "names": list(rf.names)},
            "validation": None if self.validation is None else self.validation.to_dict(),
            "npz_sha256": hashlib.sha256(blob).hexdigest(),
        }
        json.dumps(meta, allow_nan=False)  # fail before writing anything
        atomic_write_bytes(npz, blob)
        atomic_write_json(js, meta)
        return js, npz

    @classmethod
    def load(cls, path_prefix: str | Path) -> IRLResult:
        """Read a result written by :meth:`save`.

        Raises:
            DataFormatError: a file is missing, corrupt or truncated, of another format or
                version, a field has the wrong type, shape or range, or the npz is not the one
                the JSON was written with (a pair mixed from two saves).
        """
        js, npz = _paths(path_prefix)
        if not js.exists():
            raise DataFormatError(f"no IRL result metadata at {js}")
        raw = read_bounded(js, max_bytes=JSON_MAX_BYTES, what="IRL result metadata")
        try:
            meta = json.loads(raw.decode("utf-8"))
        except (ValueError, RecursionError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else "it is nested too deeply"
            raise DataFormatError(f"{js} is not a readable JSON file: {reason}") from None
        if not isinstance(meta, dict) or meta.get("format") != FORMAT_NAME:
            raise DataFormatError(f"{js} is not an IRLResult file (format {FORMAT_NAME!r})")
        if meta.get("version") != FORMAT_VERSION:
            raise DataFormatError(
                f"{js} has format version {meta.get('version')!r}; this frugalrl reads "
                f"version {FORMAT_VERSION} (re-run the solve to write it)"
            )
        if set(meta) != _META_KEYS:
            missing = sorted(_META_KEYS - set(meta))
            extra = sorted(set(meta) - _META_KEYS)
            raise DataFormatError(
                f"the saved IRL result at {js} has missing keys {missing} / unknown keys {extra}"
            )
        if not npz.exists():
            raise DataFormatError(f"no IRL result arrays at {npz}")
        blob = read_bounded(npz, max_bytes=NPZ_MAX_BYTES, what="IRL result arrays")
        if hashlib.sha256(blob).hexdigest() != meta["npz_sha256"]:
            raise DataFormatError(
                f"{npz} is not the arrays file {js.name} was saved with (SHA-256 mismatch): the "
                "pair was mixed by an interrupted or concurrent save, or edited; re-run the solve"
            )
        try:
            _check_npz_claims(blob, NPZ_MAX_BYTES)
            with np.load(io.BytesIO(blob), allow_pickle=False) as data:
                arrays = {k: np.array(data[k]) for k in data.files}
        except (
            OSError,
            ValueError,
            EOFError,
            KeyError,
            zipfile.BadZipFile,
            zlib.error,
            NotImplementedError,  # zipfile: an unsupported compression method
            RuntimeError,  # zipfile: an encrypted member
        ) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise DataFormatError(f"{npz} is not a readable npz file: {reason}") from None
        try:
            return cls._from_parts(meta, arrays)
        except KeyError as exc:
            raise DataFormatError(f"the saved IRL result at {js} lacks the entry {exc}") from None
        except (FrugalError, TypeError, ValueError) as exc:
            reason = " ".join(str(exc).split())
            raise DataFormatError(
                f"the saved IRL result at {js} is inconsistent: {reason}"
            ) from None

    @classmethod
    def _from_parts(cls, meta: dict[str, Any], arrays: dict[str, Any]) -> IRLResult:
        _require_problem(meta["settings"])
        for name in (*_ARRAY_NAMES, *(("reward_matrices",) if meta["reward_features"] else ())):
            a = arrays[name]
            if a.dtype.kind not in "fi":
                raise ParameterError(f"array {name} has dtype {a.dtype}, expected floats")
        history = IRLHistory(
            arrays["history_theta"],
            arrays["history_gamma"],
            arrays["history_value"],
            arrays["history_grad_theta"],
            arrays["history_grad_gamma"],
            arrays["history_step"],
        )
        rf_meta = meta["reward_features"]
        rf = None
        if rf_meta is not None:
            if not isinstance(rf_meta, dict) or set(rf_meta) != {"state_dim", "names"}:
                raise ParameterError("reward_features must be {state_dim, names} or null")
            names = rf_meta["names"]
            if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
                raise ParameterError("reward_features.names must be a list of strings")
            rf = QuadraticFormFeatures(
                arrays["reward_matrices"], _int(rf_meta["state_dim"], "state_dim"), tuple(names)
            )
        mult = meta["multiplier"]
        val = meta["validation"]
        result = cls(
            theta=_numbers(meta["theta"], "theta"),
            gamma=_number(meta["gamma"], "gamma"),
            eta=_numbers(meta["eta"], "eta"),
            value=_number(meta["value"], "value"),
            multiplier=math.inf if mult == "inf" else _number(mult, "multiplier"),
            inner_status=meta["inner_status"],
            converged=meta["converged"],
            stop_reason=meta["stop_reason"],
            n_iterations=_int(meta["n_iterations"], "n_iterations"),
            history=history,
            start_points=arrays["start_points"],
            start_values=arrays["start_values"],
            settings=meta["settings"],
            reward_features=rf,
            validation=None if val is None else IRLValidation.from_dict(val),
        )
        _check_last_iterate(result)
        return result


def _require_problem(settings: Any) -> None:
    """A result on disk records its problem (``settings["problem"]``, written by
    :func:`~frugalrl.irl.solve_irl`): without it, its values could not be checked on load."""
    problem = settings.get("problem") if isinstance(settings, dict) else None
    if not isinstance(problem, dict) or any(k not in problem for k in _PROBLEM_KEYS):
        raise ParameterError(
            f"settings['problem'] must record {', '.join(_PROBLEM_KEYS)} (as solve_irl writes "
            "them), so that the saved values can be checked on load"
        )


def _in_theta_set(rows: FloatArray, theta_set: str) -> bool:
    """Whether every row of ``rows`` (k, d) lies in Θ (up to :data:`THETA_SET_TOL`)."""
    with np.errstate(all="ignore"):  # huge (tampered) entries overflow to inf: not in Θ
        if theta_set == "simplex":
            sums_ok = np.abs(rows.sum(axis=1) - 1.0) <= THETA_SET_TOL * max(1, rows.shape[1])
            return bool(np.all(rows >= -THETA_SET_TOL) and np.all(sums_ok))
        return bool(np.all(np.linalg.norm(rows, axis=1) <= 1.0 + THETA_SET_TOL))


def _check_problem(result: IRLResult, problem: Any) -> None:
    """The result's values fit the problem it records: dimensions, Θ, γ_max, reward features."""
    if not isinstance(problem, dict):
        raise ParameterError("settings['problem'] must be a dict")
    _require_problem({"problem": problem})
    theta_set = problem["theta_set"]
    if theta_set not in ("simplex", "ball"):
        raise ParameterError(
            f"settings.problem.theta_set must be simplex or ball, got {theta_set!r}"
        )
    d_theta = _int(problem["reward_dim"], "settings.problem.reward_dim")
    n_params = _int(problem["n_params"], "settings.problem.n_params")
    gamma_max = _number(problem["gamma_max"], "settings.problem.gamma_max")
    if result.theta.size != d_theta or result.start_points.shape[1] != d_theta + 1:
        raise ShapeError(
            f"theta has {result.theta.size} entries and the start points "
            f"{result.start_points.shape[1]} columns, but the problem has reward_dim={d_theta}"
        )
    if result.eta.size != n_params:
        raise ShapeError(
            f"eta has {result.eta.size} entries but the problem's policy has n_params={n_params}"
        )
    if not _in_theta_set(np.vstack([result.theta, result.history.theta]), theta_set):
        raise ParameterError(
            f"theta = {result.theta[:6].tolist()}{' ...' if result.theta.size > 6 else ''} or "
            f"an iterate of the history lies outside the {theta_set} Θ of the problem"
        )
    if not 0.0 < gamma_max < 1.0:
        raise ParameterError(f"settings.problem.gamma_max must lie in (0, 1), got {gamma_max!r}")
    gammas = np.append(result.history.gamma, result.gamma)
    if np.any(gammas < 0) or np.any(gammas > gamma_max + THETA_SET_TOL):
        raise ParameterError(f"gamma or an iterate of the history lies outside [0, {gamma_max}]")
    described = problem.get("reward_features")
    if (
        isinstance(described, dict)
        and described.get("type") == "QuadraticFormFeatures"
        and result.reward_features is None
    ):
        raise ParameterError(
            "reward_features is null, but the problem's reward features are quadratic forms, "
            "which a result always carries"
        )


def _check_last_iterate(result: IRLResult) -> None:
    """``θ*, γ*, F*`` are the last iterate of the saved history (as :func:`solve_irl` builds
    them), so none of them can be edited alone."""
    h = result.history
    pairs: tuple[tuple[str, Any, Any], ...] = (
        ("theta", result.theta, h.theta[-1]),
        ("gamma", result.gamma, h.gamma[-1]),
        ("value", result.value, h.value[-1]),
    )
    for name, got, want in pairs:
        if not np.allclose(got, want, rtol=1e-9, atol=1e-12):
            raise ParameterError(f"{name} is not the last iterate of the saved history")


def _check_npz_claims(blob: bytes, limit: int) -> None:
    """Refuse an npz whose ``.npy`` headers claim more than ``limit`` bytes in all, or more
    than a member holds, before :func:`numpy.load` allocates them."""
    total = 0
    with zipfile.ZipFile(io.BytesIO(blob)) as zf:
        for info in zf.infolist():
            with zf.open(info) as member:
                claim = npy_claim(member)
                if claim is None:
                    raise ValueError(f"member {info.filename} has an unknown .npy version")
                shape, dtype, claimed = claim
                total += claimed
                if claimed > info.file_size - member.tell() or total > limit:
                    raise ValueError(
                        f"member {info.filename} claims shape {tuple(shape)} of {dtype}, more "
                        "than the file holds"
                    )


def _number(v: Any, name: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ParameterError(f"{name} must be a number, got {v!r}")
    return float(v)


def _int(v: Any, name: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise ParameterError(f"{name} must be an integer, got {v!r}")
    return int(v)


def _numbers(v: Any, name: str) -> FloatArray:
    if not isinstance(v, list) or not v:
        raise ParameterError(f"{name} must be a non-empty list of numbers, got {v!r}")
    return np.array([_number(x, f"{name} entry") for x in v], dtype=np.float64)


def _paths(path_prefix: str | Path) -> tuple[Path, Path]:
    p = Path(path_prefix)
    if p.suffix in (".json", ".npz"):
        p = p.with_suffix("")
    return p.with_name(p.name + ".json"), p.with_name(p.name + ".npz")


@dataclass(frozen=True, eq=False)
class _WrapperReward:
    """Adapter from :class:`LearnedReward` to the wrapper's ``reward_fn(obs, action, next_obs)``."""

    reward: LearnedReward
    """The learned reward (its ``gamma`` is the discount to learn with)."""

    @property
    def gamma(self) -> float:
        """Discount ``γ*`` to learn with."""
        return self.reward.gamma

    def __call__(self, obs: FloatArray, action: FloatArray, next_obs: FloatArray) -> FloatArray:
        return self.reward(obs, action)


def learned_reward_wrapper(
    env: gym.Env[Any, Any],
    result: IRLResult,
    reward_features: StateActionFeatureFn | None = None,
) -> RewardFunctionWrapper:
    """Wrap ``env`` so that its reward is ``φ(s, a)ᵀθ*`` (s the state before the step).

    The original reward is kept in ``info["original_reward"]``; the discount to learn with is
    ``result.gamma`` (also ``wrapper.reward_fn.gamma``). Built on
    :class:`frugalrl.envs.RewardFunctionWrapper`.
    """
    return RewardFunctionWrapper(env, _WrapperReward(result.reward_function(reward_features)))
