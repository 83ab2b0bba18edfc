"""Serializable state-action features for sample-aware IRL (thesis §3.4.3).

- :class:`QuadraticFormFeatures`: reward features ``φ(s, a) = [q_1(s, a), ..., q_k(s, a)]`` made of
  quadratic forms (:class:`frugalrl.envs.QuadraticForm`), e.g. ``φ = [-s² - a², Q_x̄^{π^E}(s, a)]``
  of §3.4.3.1 or (3.62)-(3.64) for pitch control. Being plain matrices, they are saved with an
  :class:`~frugalrl.irl.IRLResult`, so a loaded result still knows its reward ``φᵀθ``.
- :class:`QuadraticQFeatures`: the Q-features ``ψ`` of LSTDQ, the quadratic basis of
  :func:`frugalrl.features.quadratic_features` in ``[s; a]`` with optional linear and constant
  terms (``ψ = [s², a², sa]`` in the scalar case).

Both are batched callables ``(states (n, d_s), actions (n, d_a)) → (n, d)``.
:func:`as_quadratic_form_features` rewrites the generic feature maps of :mod:`frugalrl.features`
that are quadratic forms in ``[s; a]`` (``quadratic``, ``linear``, ``polynomial`` of degree ≤ 2
and concatenations of them) as :class:`QuadraticFormFeatures`, so that rewards learned on them are
validated in closed form and saved with the result.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.envs.lqg import QuadraticForm
from frugalrl.errors import ShapeError
from frugalrl.features.base import ConcatFeatures, LinearFeatures
from frugalrl.features.polynomial import PolynomialFeatures, QuadraticFeatures, _monomials
from frugalrl.features.quadratic import quadratic_feature_dim, quadratic_features

__all__ = [
    "QuadraticFormFeatures",
    "QuadraticQFeatures",
    "StateActionFeatureFn",
    "as_quadratic_form_features",
]

StateActionFeatureFn = Callable[[FloatArray, FloatArray], Any]
"""Batched state-action features: (states (n, d_s), actions (n, d_a)) → (n, d) (array-like)."""


def _rows(name: str, x: Any) -> FloatArray:
    arr = as_float_array(name, x, ndim=(1, 2))
    return arr.reshape(-1, 1) if arr.ndim == 1 else arr


@dataclass(frozen=True, eq=False)
class QuadraticFormFeatures:
    """Features ``φ_k(s, a) = [s; a; 1]ᵀ H_k [s; a; 1]``, one per quadratic form (§3.4.3)."""

    matrices: FloatArray
    """(k, d_s+d_a+1, d_s+d_a+1) symmetric matrices ``H_k`` over ``[s; a; 1]``."""
    state_dim: int
    """State dimension ``d_s`` (the rest of ``[s; a]`` is the action)."""
    names: tuple[str, ...] = ()
    """Optional name of each feature (for summaries), e.g. ``("r0", "Q_goal")``."""

    def __post_init__(self) -> None:
        H = as_float_array("matrices", self.matrices, ndim=3)
        if H.shape[0] == 0 or H.shape[1] != H.shape[2]:
            raise ShapeError(f"matrices must be (k, D, D) with k >= 1, got shape {H.shape}")
        if not 1 <= int(self.state_dim) < H.shape[1] - 1:
            raise ShapeError(
                f"state_dim {self.state_dim} does not fit forms over {H.shape[1] - 1} variables"
            )
        H = 0.5 * (H + np.transpose(H, (0, 2, 1)))
        H.setflags(write=False)
        object.__setattr__(self, "matrices", H)
        names = tuple(self.names) or tuple(f"phi{i}" for i in range(H.shape[0]))
        if len(names) != H.shape[0]:
            raise ShapeError(f"{len(names)} names for {H.shape[0]} features")
        object.__setattr__(self, "names", names)

    @classmethod
    def from_forms(
        cls, forms: Sequence[QuadraticForm], state_dim: int, names: Sequence[str] = ()
    ) -> QuadraticFormFeatures:
        """Stack :class:`QuadraticForm` objects over ``[s; a]`` into features."""
        if not forms:
            raise ShapeError("at least one quadratic form is required")
        dims = {f.dim for f in forms}
        if len(dims) != 1:
            raise ShapeError(f"the forms have different input dimensions {sorted(dims)}")
        return cls(np.stack([f.H for f in forms]), state_dim, tuple(names))

    @property
    def dim(self) -> int:
        """Number of features ``d_θ``."""
        return int(self.matrices.shape[0])

    @property
    def action_dim(self) -> int:
        """Action dimension ``d_a``."""
        return int(self.matrices.shape[1] - 1 - self.state_dim)

    def forms(self) -> list[QuadraticForm]:
        """The features as :class:`QuadraticForm` objects."""
        return [QuadraticForm(h) for h in self.matrices]

    def __call__(self, states: Any, actions: Any) -> FloatArray:
        """``φ(s, a)`` for (n, d_s) states and (n, d_a) actions: (n, k)."""
        s = _rows("states", states)
        a = _rows("actions", actions)
        if s.shape[1] != self.state_dim or a.shape[1] != self.action_dim or len(s) != len(a):
            raise ShapeError(
                f"expected states (n, {self.state_dim}) and actions (n, {self.action_dim}), "
                f"got {s.shape} and {a.shape}"
            )
        z = np.hstack([s, a, np.ones((s.shape[0], 1))])
        return np.asarray(np.einsum("ni,kij,nj->nk", z, self.matrices, z), dtype=np.float64)

    def describe(self) -> dict[str, Any]:
        """JSON-able description."""
        return {"type": "QuadraticFormFeatures", "names": list(self.names), "dim": self.dim}


@dataclass(frozen=True)
class QuadraticQFeatures:
    """``ψ(s, a) = quadratic_features(s, a, linear=..., constant=...)`` (§3.4.3.1)."""

    linear: bool = False
    """Add the linear terms ``s_i, a_j``."""
    constant: bool = False
    """Add a constant column."""

    def dim(self, state_dim: int, action_dim: int) -> int:
        """Number of features for the given state and action dimensions."""
        return quadratic_feature_dim(
            state_dim + action_dim, linear=self.linear, constant=self.constant
        )

    def __call__(self, states: Any, actions: Any) -> FloatArray:
        """``ψ(s, a)``: (n, d_ω)."""
        return quadratic_features(
            _rows("states", states),
            _rows("actions", actions),
            linear=self.linear,
            constant=self.constant,
        )

    def describe(self) -> dict[str, Any]:
        """JSON-able description."""
        return {"type": "QuadraticQFeatures", "linear": self.linear, "constant": self.constant}


def _variable_names(state_dim: int, action_dim: int) -> list[str]:
    s = ["s"] if state_dim == 1 else [f"s{i}" for i in range(state_dim)]
    a = ["a"] if action_dim == 1 else [f"a{j}" for j in range(action_dim)]
    return s + a


def _monomial_form(idx: Sequence[int], d: int, names: Sequence[str]) -> tuple[FloatArray, str]:
    """Symmetric ``H`` over ``[y; 1]`` (``y`` of ``d`` entries) with ``[y; 1]ᵀH[y; 1]`` the
    monomial ``Π_{i ∈ idx} y_i`` (degree 0, 1 or 2), and its name."""
    H = np.zeros((d + 1, d + 1))
    if len(idx) == 0:
        H[d, d] = 1.0
        return H, "1"
    if len(idx) == 1:
        H[idx[0], d] = H[d, idx[0]] = 0.5
        return H, names[idx[0]]
    i, j = idx
    if i == j:
        H[i, i] = 1.0
        return H, f"{names[i]}^2"
    H[i, j] = H[j, i] = 0.5
    return H, f"{names[i]}*{names[j]}"


def _monomials_of(fn: Any, d: int) -> list[tuple[int, ...]] | None:
    """The monomials (index tuples into ``y = [s; a]``), in column order, of a generic feature
    map that is a quadratic form in ``y``; None for any other map."""
    if isinstance(fn, QuadraticFeatures):
        iu, ju = np.triu_indices(d, k=1)
        out: list[tuple[int, ...]] = [(i, i) for i in range(d)]
        out += [(int(i), int(j)) for i, j in zip(iu, ju, strict=True)]
        if fn.linear:
            out += [(i,) for i in range(d)]
        if fn.constant:
            out.append(())
        return out
    if isinstance(fn, LinearFeatures):
        return [(i,) for i in range(d)] + ([()] if fn.constant else [])
    if isinstance(fn, PolynomialFeatures):
        if fn.degree > 2:
            return None
        out = [tuple(int(i) for i in row) for block in _monomials(d, fn.degree) for row in block]
        return out + ([()] if fn.constant else [])
    if isinstance(fn, ConcatFeatures):
        out = []
        for part in fn.features:
            sub = _monomials_of(part, d)
            if sub is None:
                return None
            out += sub
        return out
    return None


def as_quadratic_form_features(
    fn: Any, state_dim: int, action_dim: int
) -> QuadraticFormFeatures | None:
    """``fn`` as :class:`QuadraticFormFeatures` when it is a quadratic form in ``y = [s; a]``:
    :class:`~frugalrl.features.QuadraticFeatures` (squares, cross terms, optional linear and
    constant terms), :class:`~frugalrl.features.LinearFeatures`,
    :class:`~frugalrl.features.PolynomialFeatures` of degree ≤ 2, or a
    :class:`~frugalrl.features.ConcatFeatures` of these, applied to ``(states, actions)``.
    Returns ``fn`` itself when it already is one, None for any other map. The features keep
    their column order and are named after the monomials (``"s0^2"``, ``"s1*a"``, ``"a"``,
    ``"1"``; ``s``/``a`` without index in one dimension)."""
    if isinstance(fn, QuadraticFormFeatures):
        return fn
    d = int(state_dim) + int(action_dim)
    if int(state_dim) < 1 or int(action_dim) < 1:
        return None
    monomials = _monomials_of(fn, d)
    if not monomials:
        return None
    names = _variable_names(int(state_dim), int(action_dim))
    forms = [_monomial_form(idx, d, names) for idx in monomials]
    return QuadraticFormFeatures(
        np.stack([H for H, _ in forms]), int(state_dim), tuple(name for _, name in forms)
    )
