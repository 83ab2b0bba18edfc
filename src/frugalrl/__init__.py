"""frugalrl: reinforcement learning on a sample budget.

Two capabilities, end to end on Gymnasium environments: sample-aware inverse RL (thesis §3.4,
:mod:`frugalrl.irl`) and cross-domain instance transfer with a generative adversarial autoencoder
(thesis §4.3, :mod:`frugalrl.transfer`), on top of LQG environments with closed forms
(:mod:`frugalrl.envs`), datasets (:mod:`frugalrl.data`), features (:mod:`frugalrl.features`),
forward RL (:mod:`frugalrl.rl`) and evaluation (:mod:`frugalrl.evaluation`).

``import frugalrl`` registers the environment ids with Gymnasium (``frugalrl/ScalarLQG-v0`` and
the others of :mod:`frugalrl.envs`), so ``gymnasium.make`` works after it, and
``gymnasium.register_envs(frugalrl)`` is accepted. It stays light: Gymnasium is imported, but
neither the environments themselves nor torch or stable-baselines3 are.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from frugalrl._registration import register_envs as _register_envs
from frugalrl.errors import FrugalError

try:
    __version__ = version("frugalrl")
except PackageNotFoundError:  # pragma: no cover - running from a source tree without install
    __version__ = "0.0.0+unknown"

__all__ = ["FrugalError", "__version__"]

_register_envs()
