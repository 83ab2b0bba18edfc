"""Fast training passes for Algorithm 3 (thesis §4.3.1): the networks of :mod:`~.models` with
their parameters fused across branches and hand-written backward passes.

Why. An autoencoder step of (4.34) at Table 4.2's sizes is ≈ 0.22 GFLOP, ~2 ms of matmul on one
core, but through autograd and ``nn.Module`` s it took ≈ 7 ms: the rest was per-op dispatch,
autograd bookkeeping, ``cat``/``split`` copies and the optimizer's per-tensor loop. Here

- the ``k`` branches of a :class:`~.models.BranchedMLP` are one batched matmul (``bmm``) per
  layer on ``(k, B, p)`` inputs, each part zero-padded to the widest part ``p`` (the padded weight
  rows and columns are zero and stay exactly zero: their gradients are exactly zero);
- the concatenation and the first trunk layer are one ``bmm`` summed over branches;
- the backward passes of (4.34) and ``−(4.32)`` are written out (ReLU-family activations are
  differentiated from their outputs, as autograd does), skipping what autograd would also skip:
  no weight gradients for the frozen ``T̂_T`` and ``D̂_T``, no input gradient for the encoder;
- all parameters of the trained networks live in one flat buffer, so Adam is one fused kernel on
  one tensor (Adam is elementwise: the same update as per-tensor Adam).

The arithmetic is the same as the autograd reference (the test oracle
``tests/transfer/reference_gaan.py``) up to float32 summation order. Parameters are copied from
the ``nn.Module`` s at the start and written back at the end (:meth:`FusedNet.store`), so every
public object stays a plain module. Private.
"""

from __future__ import annotations

import contextlib
import itertools
import math
from collections.abc import Iterator

import numpy as np
import torch
from torch.nn import functional

from frugalrl.models.networks import (
    BranchedMLP,
    TransitionModel,
)
from frugalrl.transfer.config import GAANConfig
from frugalrl.transfer.models import (
    Discriminator,
    TripletAutoencoder,
)

__all__ = ["FastGAAN", "FlatAdam", "FusedNet", "flush_denormals"]


@contextlib.contextmanager
def flush_denormals() -> Iterator[bool]:
    """Flush float32 denormals to zero (FTZ/DAZ) on the calling thread for the block, then put
    the previous mode back. Yields whether the CPU supports it.

    Why. Adam's moment buffers decay geometrically wherever a gradient is (near) zero — dead ReLU
    units, saturated discriminator outputs — and pass through the denormal range (< 1.2e-38) on
    their way to zero. x86 cores handle denormal operands in microcode, ~100× slower: measured
    here, the fused Adam kernel on the autoencoder's 10⁵ parameters took 0.99 ms per step with
    denormals in its buffers and 0.09 ms with FTZ. Flushing changes only values below 1.2e-38,
    whose Adam updates are below 1e-30 · lr. torch has no getter for the mode, so the previous
    state is probed: with DAZ on, a denormal times one is zero.
    """
    was_on = float(torch.tensor([1e-39], dtype=torch.float32).mul_(1.0)) == 0.0
    supported = bool(torch.set_flush_denormal(True))
    try:
        yield supported
    finally:
        if supported and not was_on:
            torch.set_flush_denormal(False)


def _activate_(x: torch.Tensor, kind: str) -> torch.Tensor:
    """The hidden activation in place."""
    if kind == "relu":
        return x.relu_()
    if kind == "tanh":
        return x.tanh_()
    if kind == "elu":
        return functional.elu_(x)
    return functional.leaky_relu_(x, 0.01)


def _activation_grad(g: torch.Tensor, y: torch.Tensor, kind: str) -> torch.Tensor:
    """``g · act'(x)`` from the activation's output ``y = act(x)`` (ReLU: ``y > 0``; tanh:
    ``1 − y²``; ELU: ``y + 1`` below zero; leaky ReLU: slope 0.01 below zero)."""
    if kind == "relu":
        out: torch.Tensor = torch.ops.aten.threshold_backward(g, y, 0.0)
        return out
    if kind == "tanh":
        return g * (1.0 - y * y)
    if kind == "elu":
        return torch.where(y > 0, g, g * (y + 1.0))
    return torch.where(y > 0, g, g * 0.01)


class FlatAdam:
    """Adam (PyTorch defaults β = (0.9, 0.999), ε = 1e-8) on one flat parameter buffer whose
    views are the fused networks' weights; :attr:`grad` is the matching flat gradient buffer.

    The update is ``torch.optim.Adam(fused=True)``'s kernel (``torch._fused_adam_``) called
    directly: the optimizer's Python wrapper cost ≈ 0.25 ms per step, more than the kernel on
    these 10⁵ numbers. Where the kernel is missing, the optimizer itself is used.
    """

    @classmethod
    def over(cls, nets: list[FusedNet], lr: float) -> FlatAdam:
        """One optimizer over ``nets``, their parameters moved into its buffer."""
        flat = cls(sum(n.numel for n in nets), lr, device=nets[0].device)
        for net in nets:
            net.bind(flat)
        return flat

    def __init__(self, numel: int, lr: float, *, device: torch.device | None = None) -> None:
        self.param = torch.zeros(numel, device=device)
        self.grad = torch.zeros(numel, device=device)
        self.lr = lr
        self.offset = 0
        self._m, self._v = torch.zeros_like(self.param), torch.zeros_like(self.param)
        self._step = torch.zeros((), device=device)
        self._kernel = getattr(torch, "_fused_adam_", None)
        self._optimizer: torch.optim.Adam | None = None
        if self._kernel is None:  # pragma: no cover - torch builds without the fused kernel
            leaf = torch.nn.Parameter(self.param)
            leaf.grad = self.grad
            self._optimizer = torch.optim.Adam([leaf], lr=lr)

    def take(self, shape: tuple[int, ...]) -> tuple[torch.Tensor, torch.Tensor]:
        """The next ``shape`` slice of (parameters, gradients), as contiguous views."""
        n = math.prod(shape)
        sl = slice(self.offset, self.offset + n)
        self.offset += n
        return self.param[sl].view(shape), self.grad[sl].view(shape)

    def step(self) -> None:
        """One Adam step with the gradients currently in :attr:`grad`."""
        if self._optimizer is not None:  # pragma: no cover
            self._optimizer.step()
            return
        assert self._kernel is not None
        self._step += 1
        self._kernel(
            [self.param],
            [self.grad],
            [self._m],
            [self._v],
            [],
            [self._step],
            lr=self.lr,
            beta1=0.9,
            beta2=0.999,
            weight_decay=0.0,
            eps=1e-8,
            amsgrad=False,
            maximize=False,
        )


class FusedNet:
    """A :class:`BranchedMLP` with branch-batched parameters and explicit forward/backward.

    Inputs are ``(k, B, p)``: part ``j`` of each row in ``x[j, :, :d_j]``, zeros beyond.
    ``out_parts``: if given, the output is laid out padded the same way for a next network
    (``(B, len(out_parts) · p_out)``, part ``j`` in columns ``j p_out … j p_out + d_j``), else it
    is the plain ``(B, out_dim)``. ``numel`` parameters are taken from ``store`` (a
    :class:`FlatAdam` when trained, else a plain buffer).
    """

    def __init__(
        self,
        net: BranchedMLP,
        *,
        out_parts: tuple[int, ...] | None = None,
        flat: FlatAdam | None = None,
    ) -> None:
        self.net = net
        self.device = next(net.parameters()).device
        self.parts = net.part_dims
        self.k = len(self.parts)
        self.p = max(self.parts)
        self.kind = net.activation_name
        first = net.branches[0]
        assert isinstance(first, torch.nn.Sequential)
        branch = [m for m in first if isinstance(m, torch.nn.Linear)]
        trunk = [m for m in net.trunk if isinstance(m, torch.nn.Linear)]
        self.out_tanh = isinstance(net.trunk[-1], torch.nn.Tanh)
        self.out_parts = out_parts
        self.p_out = max(out_parts) if out_parts else 0
        out_cols = len(out_parts) * self.p_out if out_parts else net.out_dim
        self.out_cols = out_cols
        shapes: list[tuple[int, ...]] = []
        widths = [self.p] + [m.out_features for m in branch]
        for w_in, w_out in itertools.pairwise(widths):
            shapes += [(self.k, w_in, w_out), (self.k, 1, w_out)]
        join_out = trunk[0].out_features if len(trunk) > 1 else out_cols
        shapes += [(self.k, widths[-1], join_out), (join_out,)]
        for i, m in enumerate(trunk[1:]):
            w_out = out_cols if i == len(trunk) - 2 else m.out_features
            shapes += [(m.in_features, w_out), (w_out,)]
        self.n_branch = len(branch)
        self.n_rest = len(trunk) - 1
        self.shapes = shapes
        self.numel = sum(math.prod(s) for s in shapes)
        self.params: list[torch.Tensor] = []
        self.grads: list[torch.Tensor] = []
        self.bind(flat)

    def bind(self, flat: FlatAdam | None) -> None:
        """Take parameter and gradient storage from ``flat`` (or own buffers if None) and load
        the module's parameters into it."""
        self.params, self.grads = [], []
        for s in self.shapes:
            if flat is None:
                p, g = torch.zeros(s, device=self.device), torch.zeros(s, device=self.device)
            else:
                p, g = flat.take(s)
            self.params.append(p)
            self.grads.append(g)
        self.load()

    # ---- conversion between the module's layout and the fused one -----------------------------

    def _out_columns(self) -> torch.Tensor:
        """Fused output column of each of the module's output columns."""
        if not self.out_parts:
            return torch.arange(self.out_cols, device=self.device)
        cols = [j * self.p_out + c for j, d in enumerate(self.out_parts) for c in range(d)]
        return torch.tensor(cols, device=self.device)

    def _linears(self) -> tuple[list[list[torch.nn.Linear]], list[torch.nn.Linear]]:
        seqs = [b for b in self.net.branches if isinstance(b, torch.nn.Sequential)]
        branches = [[m for m in b if isinstance(m, torch.nn.Linear)] for b in seqs]
        trunk = [m for m in self.net.trunk if isinstance(m, torch.nn.Linear)]
        return branches, trunk

    @torch.no_grad()
    def load(self) -> None:
        """Copy the module's parameters into the fused layout (padding with zeros)."""
        branches, trunk = self._linears()
        for p in self.params:
            p.zero_()
        i = 0
        for layer in range(self.n_branch):
            w, b = self.params[i], self.params[i + 1]
            for j, lin in enumerate(bl[layer] for bl in branches):
                w[j, : lin.in_features].copy_(lin.weight.t())
                b[j, 0].copy_(lin.bias)
            i += 2
        cols = self._out_columns()
        join = trunk[0]
        w, b = self.params[i], self.params[i + 1]
        width = w.shape[1]
        jw = join.weight.t()  # (k · width, out)
        last = self.n_rest == 0
        for j in range(self.k):
            block = jw[j * width : (j + 1) * width]
            if last:
                w[j][:, cols] = block
            else:
                w[j].copy_(block)
        if last:
            b[cols] = join.bias
        else:
            b.copy_(join.bias)
        i += 2
        for r, lin in enumerate(trunk[1:]):
            w, b = self.params[i], self.params[i + 1]
            if r == self.n_rest - 1:
                w[:, cols] = lin.weight.t()
                b[cols] = lin.bias
            else:
                w.copy_(lin.weight.t())
                b.copy_(lin.bias)
            i += 2

    @torch.no_grad()
    def store(self) -> None:
        """Write the fused parameters back into the module."""
        branches, trunk = self._linears()
        i = 0
        for layer in range(self.n_branch):
            w, b = self.params[i], self.params[i + 1]
            for j, lin in enumerate(bl[layer] for bl in branches):
                lin.weight.copy_(w[j, : lin.in_features].t())
                lin.bias.copy_(b[j, 0])
            i += 2
        cols = self._out_columns()
        join = trunk[0]
        w, b = self.params[i], self.params[i + 1]
        last = self.n_rest == 0
        blocks = [w[j][:, cols] if last else w[j] for j in range(self.k)]
        join.weight.copy_(torch.cat(blocks, dim=0).t())
        join.bias.copy_(b[cols] if last else b)
        i += 2
        for r, lin in enumerate(trunk[1:]):
            w, b = self.params[i], self.params[i + 1]
            if r == self.n_rest - 1:
                lin.weight.copy_(w[:, cols].t())
                lin.bias.copy_(b[cols])
            else:
                lin.weight.copy_(w.t())
                lin.bias.copy_(b)
            i += 2

    # ---- passes ---------------------------------------------------------------------------------

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """``(k, B, p)`` → (output, cache for :meth:`backward`)."""
        cache = [x]
        h = x
        P = self.params
        i = 0
        for _ in range(self.n_branch):
            h = _activate_(torch.baddbmm(P[i + 1], h, P[i]), self.kind)
            cache.append(h)
            i += 2
        y = torch.bmm(h, P[i]).sum(0).add_(P[i + 1])
        i += 2
        for _ in range(self.n_rest):
            y = _activate_(y, self.kind)
            cache.append(y)
            y = torch.addmm(P[i + 1], y, P[i])
            i += 2
        if self.out_tanh:
            y = y.tanh_()
            cache.append(y)
        return y, cache

    def backward(
        self, g: torch.Tensor, cache: list[torch.Tensor], *, weights: bool, inputs: bool
    ) -> torch.Tensor | None:
        """Given ``g = ∂L/∂output`` (B, out), write ``∂L/∂θ`` into the gradient buffers (if
        ``weights``) and return ``∂L/∂x`` ``(k, B, p)`` (if ``inputs``)."""
        P, G = self.params, self.grads
        if self.out_tanh:
            g = g * (1.0 - cache[-1] * cache[-1])
        i = len(P) - 2
        for r in range(self.n_rest):
            u = cache[1 + self.n_branch + self.n_rest - 1 - r]
            if weights:
                torch.mm(u.t(), g, out=G[i])
                torch.sum(g, 0, out=G[i + 1])
            g = _activation_grad(torch.mm(g, P[i].t()), u, self.kind)
            i -= 2
        h = cache[self.n_branch]
        ge = g.expand(self.k, *g.shape)
        if weights:
            torch.bmm(h.transpose(1, 2), ge, out=G[i])
            torch.sum(g, 0, out=G[i + 1])
        gh = torch.bmm(ge, P[i].transpose(1, 2))
        i -= 2
        for layer in range(self.n_branch - 1, -1, -1):
            gh = _activation_grad(gh, cache[layer + 1], self.kind)
            if weights:
                torch.bmm(cache[layer].transpose(1, 2), gh, out=G[i])
                torch.sum(gh, 1, keepdim=True, out=G[i + 1])
            if layer == 0 and not inputs:
                return None
            gh = torch.bmm(gh, P[i].transpose(1, 2))
            i -= 2
        return gh

    def pad_input(self, stacked: torch.Tensor) -> torch.Tensor:
        """Stacked rows ``(n, Σ d_j)`` (any float dtype) → the padded float32 ``(k, n, p)``
        input layout."""
        out = torch.zeros((self.k, stacked.shape[0], self.p), device=self.device)
        start = 0
        for j, d in enumerate(self.parts):
            out[j, :, :d] = stacked[:, start : start + d]
            start += d
        return out

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        """Inference: output only."""
        return self.forward(x)[0]


def unpad(x: torch.Tensor, parts: tuple[int, ...]) -> torch.Tensor:
    """Padded ``(k, n, p)`` → stacked ``(n, Σ d_j)``."""
    return torch.cat([x[j, :, :d] for j, d in enumerate(parts)], dim=1)


def to_layout(y: torch.Tensor, parts: tuple[int, ...]) -> torch.Tensor:
    """A padded output ``(B, k · p)`` → the padded input layout ``(k, B, p)`` (contiguous)."""
    k, p = len(parts), max(parts)
    return y.view(y.shape[0], k, p).transpose(0, 1).contiguous()


def from_layout(g: torch.Tensor) -> torch.Tensor:
    """``(k, B, p)`` → ``(B, k · p)`` (the inverse of :func:`to_layout`)."""
    return g.transpose(0, 1).reshape(g.shape[1], -1)


class FastGAAN:
    """The autoencoder step (line 9, loss (4.34)) and the discriminator step (line 12, ``−(4.32)``)
    of Algorithm 3 on fused networks, with persistent Adam optimizers (one per phase, as in the
    reference). ``z_source`` / ``z_target``: stacked normalized float32 rows."""

    def __init__(
        self,
        autoencoder: TripletAutoencoder,
        transition_model: TransitionModel,
        discriminator: Discriminator,
        config: GAANConfig,
        z_source: torch.Tensor,
        z_target: torch.Tensor,
    ) -> None:
        src, tgt = autoencoder.source, autoencoder.target
        self.src_parts, self.tgt_parts = src.parts, tgt.parts
        self.obs = tgt.obs_dim
        self.cfg = config
        self.delta = transition_model.predict_delta
        self.enc = FusedNet(autoencoder.encoder, out_parts=tgt.parts)
        self.dec = FusedNet(autoencoder.decoder, out_parts=src.parts)
        self.model = FusedNet(transition_model.net)
        self.disc = FusedNet(discriminator.net)
        self.ae_opt = FlatAdam.over([self.enc, self.dec], config.autoencoder.lr)
        self.d_opt = FlatAdam.over([self.disc], config.discriminator_adversarial.lr)
        self.zs3 = self.enc.pad_input(z_source)  # (k_S, N, p_S), the encoder's input layout
        self.zs2 = from_layout(self.zs3).contiguous()  # the decoder's padded output layout
        self.zt3 = self.disc.pad_input(z_target)
        mean = config.loss_reduction == "mean"
        self.c_r = float(src.stacked_dim) if mean else 1.0
        self.c_t = float(tgt.obs_dim) if mean else 1.0
        self._caches: tuple[list[torch.Tensor], ...] = ()

    def store(self) -> None:
        """Write the trained parameters back into the modules."""
        for net in (self.enc, self.dec, self.disc):
            net.store()

    # ---- line 9 -----------------------------------------------------------------------------

    def _forward(self, x3: torch.Tensor, x2: torch.Tensor) -> tuple[torch.Tensor, ...]:
        """(4.34)'s forward pass on padded source rows: (mapped z, M⁻¹(z) − x, T̂_T(ŝ, â) − ŝ',
        D̂_T logits) and the networks' caches."""
        obs = self.obs
        mapped, c_enc = self.enc.forward(x3)
        z = to_layout(mapped, self.tgt_parts)
        rec, c_dec = self.dec.forward(z)
        pred, c_model = self.model.forward(z[:2])
        if self.delta:
            pred = pred + z[0, :, :obs]
        logit, c_disc = self.disc.forward(z)
        self._caches = (c_enc, c_dec, c_model, c_disc)
        return z, rec - x2, pred - z[2, :, :obs], logit

    def _terms(
        self, diff_r: torch.Tensor, diff_t: torch.Tensor, logit: torch.Tensor, out: torch.Tensor
    ) -> None:
        """``(total, λ_R J_R, λ_T J_T, λ_D J_D)`` of (4.34) into ``out`` (4,)."""
        b, cfg = diff_r.shape[0], self.cfg
        torch.stack(
            [
                diff_r.abs().sum() * (cfg.lambda_r / (b * self.c_r)),
                diff_t.square().sum() * (cfg.lambda_t / (b * self.c_t)),
                functional.softplus(-logit).mean() * cfg.lambda_d,
            ],
            out=out[1:],
        )
        out[0] = out[1:].sum()

    def objective(self, x3: torch.Tensor) -> np.ndarray:
        """(4.34) ``[total, λ_R J_R, λ_T J_T, λ_D J_D]`` on padded source rows (no update)."""
        out = torch.empty(4, device=x3.device)
        _, diff_r, diff_t, logit = self._forward(x3, from_layout(x3))
        self._terms(diff_r, diff_t, logit, out)
        self._caches = ()
        return out.cpu().double().numpy()

    def autoencoder_step(self, idx: torch.Tensor, record: torch.Tensor) -> None:
        """One Adam step of ``M, M⁻¹`` on (4.34) over source rows ``idx``; writes ``(total,
        λ_R J_R, λ_T J_T, λ_D J_D)`` into ``record`` (4,)."""
        cfg, b, obs = self.cfg, idx.numel(), self.obs
        _, diff_r, diff_t, logit = self._forward(
            self.zs3.index_select(1, idx), self.zs2.index_select(0, idx)
        )
        c_enc, c_dec, c_model, c_disc = self._caches
        self._terms(diff_r, diff_t, logit, record)
        # backward: (4.29) through M⁻¹; (4.31) and (4.33) through the frozen T̂_T and D̂_T
        scale_r = cfg.lambda_r / (b * self.c_r)
        g_z = self.dec.backward(torch.sign(diff_r).mul_(scale_r), c_dec, weights=True, inputs=True)
        assert g_z is not None
        g_pred = diff_t.mul_(2.0 * cfg.lambda_t / (b * self.c_t))
        g_in = self.model.backward(g_pred, c_model, weights=False, inputs=True)
        assert g_in is not None
        g_z[:2] += g_in
        if self.delta:
            g_z[0, :, :obs] += g_pred
        g_z[2, :, :obs] -= g_pred
        g_logit = torch.sigmoid(-logit).mul_(-cfg.lambda_d / b)  # d softplus(−l)/dl
        g_d = self.disc.backward(g_logit, c_disc, weights=False, inputs=True)
        assert g_d is not None
        g_z += g_d
        self.enc.backward(from_layout(g_z), c_enc, weights=True, inputs=False)
        self._caches = ()
        self.ae_opt.step()

    def snapshot(self) -> list[torch.Tensor]:
        """Copies of all trained parameters (for :meth:`restore`)."""
        return [self.ae_opt.param.clone(), self.d_opt.param.clone()]

    def restore(self, state: list[torch.Tensor]) -> None:
        """Parameters back to a :meth:`snapshot`."""
        self.ae_opt.param.copy_(state[0])
        self.d_opt.param.copy_(state[1])

    # ---- lines 10-12 ------------------------------------------------------------------------

    def map_source(self, x3: torch.Tensor | None = None) -> torch.Tensor:
        """``M(z_S)`` in the padded target layout ``(k_T, N, p_T)`` (all source rows by
        default)."""
        return to_layout(self.enc(self.zs3 if x3 is None else x3), self.tgt_parts)

    def accuracy(self, real3: torch.Tensor, fake3: torch.Tensor) -> tuple[float, float, float]:
        """(balanced, real, fake) accuracy of ``D̂_T`` at threshold 1/2, padded inputs."""
        real = float((self.disc(real3) > 0).float().mean())
        fake = float((self.disc(fake3) <= 0).float().mean())
        return 0.5 * (real + fake), real, fake

    def discriminator_data(
        self, fake3: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Rows, labels and class weights of ``−(4.32)`` on ``D_T`` vs ``fake3`` (the reference's
        order: real rows first; weights ``N / n_class``)."""
        n_r, n_f = self.zt3.shape[1], fake3.shape[1]
        x = torch.cat([self.zt3, fake3], dim=1)
        dev = x.device
        y = torch.cat([torch.ones(n_r, device=dev), torch.zeros(n_f, device=dev)])
        n = n_r + n_f
        w = torch.cat(
            [torch.full((n_r,), n / n_r, device=dev), torch.full((n_f,), n / n_f, device=dev)]
        )
        return x, y, w

    def discriminator_step(
        self,
        x3: torch.Tensor,
        y: torch.Tensor,
        w: torch.Tensor,
        idx: torch.Tensor,
        record: torch.Tensor,
    ) -> None:
        """One Adam step of ``D̂_T`` on the class-weighted BCE over rows ``idx``."""
        xb, yb, wb = x3.index_select(1, idx), y[idx], w[idx]
        logit, cache = self.disc.forward(xb)
        logit = logit.squeeze(1)
        record.copy_(functional.binary_cross_entropy_with_logits(logit, yb, weight=wb))
        g = torch.sigmoid(logit).sub_(yb).mul_(wb).div_(idx.numel())
        self.disc.backward(g.unsqueeze(1), cache, weights=True, inputs=False)
        self.d_opt.step()
