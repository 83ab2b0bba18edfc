"""Explicit float encodings of discrete actions (re-exported from :mod:`frugalrl.data.actions`,
where they live so that the dataset layer can encode actions without importing the models)."""

from __future__ import annotations

from frugalrl.data.actions import (
    ActionScheme,
    decode_discrete_actions,
    encode_discrete_actions,
    encoded_action_dim,
)

__all__ = [
    "ActionScheme",
    "decode_discrete_actions",
    "encode_discrete_actions",
    "encoded_action_dim",
]
