"""Explicit float encodings of discrete actions, so discrete-action sources (CartPole, thesis
§4.3.2 and A.3) enter the triplet networks like continuous ones.

Schemes:

- ``"signed"`` (two actions only): index 0 → −1, index 1 → +1, one column. Already in [−1, 1],
  the range the other normalized columns have, and one column instead of two perfectly
  collinear ones.
- ``"onehot"``: ``k`` columns in {0, 1}. A later min-max normalization to [−1, 1] maps it to
  {−1, +1}.
- ``"auto"`` (default): ``"signed"`` for 2 actions, ``"onehot"`` otherwise.

:func:`decode_discrete_actions` inverts the encoding on possibly inexact rows, such as the
decoder output ``M⁻¹`` for a discrete-action source: the sign, or the argmax.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray

from frugalrl._validation import FloatArray, as_float_array
from frugalrl.errors import ParameterError, ShapeError

__all__ = [
    "ActionScheme",
    "decode_discrete_actions",
    "encode_discrete_actions",
    "encoded_action_dim",
]

ActionScheme = Literal["auto", "signed", "onehot"]


def _resolve(n_actions: int, scheme: str) -> str:
    if isinstance(n_actions, bool) or not isinstance(n_actions, int | np.integer) or n_actions < 2:
        raise ParameterError(f"n_actions must be an integer >= 2, got {n_actions!r}")
    if scheme == "auto":
        return "signed" if n_actions == 2 else "onehot"
    if scheme == "signed" and n_actions != 2:
        raise ParameterError(f"the 'signed' scheme needs exactly 2 actions, got {n_actions}")
    if scheme not in ("signed", "onehot"):
        raise ParameterError(f"scheme must be 'auto', 'signed' or 'onehot', got {scheme!r}")
    return scheme


def encoded_action_dim(n_actions: int, *, scheme: ActionScheme = "auto") -> int:
    """Columns of the encoding: 1 for ``"signed"``, ``n_actions`` for ``"onehot"``."""
    return 1 if _resolve(n_actions, scheme) == "signed" else int(n_actions)


def encode_discrete_actions(
    actions: Any, n_actions: int, *, scheme: ActionScheme = "auto"
) -> FloatArray:
    """Encode integer action indices, shape (n,) or (n, 1), as float rows (n, d_a)."""
    resolved = _resolve(n_actions, scheme)
    a = as_float_array("actions", actions, ndim=(1, 2))
    if a.ndim == 2:
        if a.shape[1] != 1:
            raise ShapeError(f"discrete actions must be (n,) or (n, 1), got shape {a.shape}")
        a = a[:, 0]
    idx = np.rint(a)
    if np.any(idx != a) or np.any(idx < 0) or np.any(idx >= n_actions):
        raise ParameterError(
            f"discrete actions must be integers in [0, {n_actions - 1}]; got values "
            f"{np.unique(a[(idx != a) | (idx < 0) | (idx >= n_actions)])[:5].tolist()}"
        )
    ints = idx.astype(np.int64)
    if resolved == "signed":
        out: FloatArray = np.asarray(2.0 * ints - 1.0, dtype=np.float64).reshape(-1, 1)
        return out
    onehot: FloatArray = np.asarray(np.eye(n_actions, dtype=np.float64)[ints], dtype=np.float64)
    return onehot


def decode_discrete_actions(
    encoded: Any, n_actions: int, *, scheme: ActionScheme = "auto"
) -> NDArray[np.int64]:
    """Nearest action index of each encoded row (n, d_a) → (n,): sign for ``"signed"``
    (0 maps to index 1), argmax for ``"onehot"``."""
    resolved = _resolve(n_actions, scheme)
    x = as_float_array("encoded", encoded, ndim=(1, 2))
    if x.ndim == 1:
        x = x.reshape(-1, 1)
    want = 1 if resolved == "signed" else n_actions
    if x.shape[1] != want:
        raise ShapeError(f"encoded actions need {want} column(s) for {resolved!r}, got {x.shape}")
    if resolved == "signed":
        return np.asarray(x[:, 0] >= 0, dtype=np.int64)
    return np.asarray(np.argmax(x, axis=1), dtype=np.int64)
