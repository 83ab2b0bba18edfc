"""Small torch helpers shared by :mod:`frugalrl.models` and :mod:`frugalrl.transfer`: thread
control, seeding, tensors, minibatches. Private: the public API takes numpy arrays and
:class:`~frugalrl.data.Triplets`."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator, Sequence

import numpy as np
import torch

from frugalrl._validation import FloatArray
from frugalrl.errors import NonFiniteError, ParameterError

__all__ = [
    "adam",
    "check_seed",
    "child_seeds",
    "frozen",
    "make_generator",
    "minibatches",
    "run_epochs",
    "to_numpy",
    "to_tensor",
    "torch_threads",
]


@contextlib.contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run the block with ``torch.set_num_threads(n)``, restoring the previous value after."""
    previous = torch.get_num_threads()
    if previous == n:
        yield
        return
    torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


@contextlib.contextmanager
def frozen(*modules: torch.nn.Module) -> Iterator[None]:
    """Turn off ``requires_grad`` of the modules' parameters for the block (gradients still flow
    through them to their inputs), restoring each flag afterwards."""
    params = [p for m in modules for p in m.parameters()]
    flags = [p.requires_grad for p in params]
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p, flag in zip(params, flags, strict=True):
            p.requires_grad_(flag)


def check_seed(seed: object) -> int:
    """Return ``seed`` if it is a non-negative int, else raise :class:`ParameterError`."""
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or int(seed) < 0:
        raise ParameterError(f"seed must be a non-negative integer, got {seed!r}")
    return int(seed)


def child_seeds(seed: int, n: int) -> list[int]:
    """``n`` independent 63-bit seeds derived from ``seed`` (numpy ``SeedSequence``)."""
    state = np.random.SeedSequence(check_seed(seed)).generate_state(n, dtype=np.uint64)
    return [int(s) >> 1 for s in state]


def make_generator(seed: int, device: str = "cpu") -> torch.Generator:
    """A torch generator on ``device`` seeded with ``seed``."""
    return torch.Generator(device=device).manual_seed(seed)


def to_tensor(x: FloatArray, device: str | torch.device = "cpu") -> torch.Tensor:
    """float32 tensor copy of a float array."""
    return torch.as_tensor(np.ascontiguousarray(x, dtype=np.float32), device=device)


def to_numpy(x: torch.Tensor) -> FloatArray:
    """float64 numpy copy of a tensor."""
    return np.asarray(x.detach().cpu().numpy(), dtype=np.float64)


def minibatches(
    n: int, batch_size: int, generator: torch.Generator, device: str | torch.device = "cpu"
) -> tuple[torch.Tensor, ...]:
    """Row indices of one shuffled epoch over ``n`` rows, split into minibatches."""
    perm = torch.randperm(n, generator=generator, device=device)
    return torch.split(perm, batch_size)


def run_epochs(
    optimizer: torch.optim.Optimizer,
    n: int,
    batch_size: int,
    epochs: int,
    batch_loss: Callable[[torch.Tensor], Sequence[torch.Tensor]],
    generator: torch.Generator,
    *,
    what: str,
    device: str | torch.device = "cpu",
    on_epoch: Callable[[], None] | None = None,
    n_terms: int = 1,
) -> FloatArray:
    """Minimize ``batch_loss(indices)[0]`` over ``epochs`` shuffled passes over ``n`` rows.

    ``batch_loss`` returns ``n_terms`` scalar tensors: the first is minimized, all are recorded.
    Returns (epochs, n_terms) per-epoch means (rows weighted equally). ``on_epoch`` runs before
    each epoch (e.g. to redraw negatives). Raises :class:`NonFiniteError` as soon as an epoch's
    recorded values are NaN or infinite.
    """
    history: FloatArray = np.empty((epochs, n_terms), dtype=np.float64)
    for epoch in range(epochs):
        if on_epoch is not None:
            on_epoch()
        total: torch.Tensor | None = None
        for idx in minibatches(n, batch_size, generator, device):
            terms = batch_loss(idx)
            optimizer.zero_grad(set_to_none=True)
            terms[0].backward()  # type: ignore[no-untyped-call]
            optimizer.step()
            record = torch.stack([t.detach() for t in terms]).to(torch.float64) * idx.numel()
            total = record if total is None else total + record
        assert total is not None  # n >= 1 is checked by the callers
        values = to_numpy(total) / n
        if not np.all(np.isfinite(values)):
            raise NonFiniteError(
                f"{what} training diverged (loss {values[0]} in epoch {epoch + 1}); lower its "
                "learning rate or check that the triplets are normalized"
            )
        history[epoch] = values
    return history


def adam(params: list[torch.nn.Parameter], lr: float) -> torch.optim.Adam:
    """Adam with PyTorch defaults (β = (0.9, 0.999), ε = 1e-8); the fused kernel on CPU/CUDA,
    which cuts the optimizer step ~3× for these many small tensors."""
    fused = all(p.device.type in ("cpu", "cuda") for p in params)
    return torch.optim.Adam(params, lr=lr, fused=fused)
