"""Update-time GRU: nn.GRU's equations with the time loop compiled by numba.

Why: PyTorch's CPU GRU runs ~10 tiny ops per time step forward and again backward. With the
thesis's small GRUs (2 x 8 units, 1 x 48) over 64- and 128-step windows, that per-step dispatch,
not arithmetic, was about 40 % of a PPO-RNN-Concat update (docs/PERFORMANCE.md). Here each
layer's input projection for all steps is one matmul (ordinary autograd); only the recurrence
runs in a compiled loop, with a hand-written backward pass. The weights are the nn.GRU's own
parameters, so checkpoints, the export and the controller node are unchanged; only the update's
forward/backward differ, by float32 rounding (tests compare outputs and gradients to nn.GRU).

Equations (PyTorch's gate order r, z, n), per layer, with h masked at episode starts:
    h~ = keep_t * h_{t-1}
    r = σ(gi_r + W_hr h~ + b_hr),  z = σ(gi_z + W_hz h~ + b_hz)
    n = tanh(gi_n + r * (W_hn h~ + b_hn)),  h_t = (1 - z) * n + z * h~
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

from anymal_sim.compiled import njit_cached

# float32 literals keep the kernels' arithmetic and exp in single precision
_ONE, _TWO = np.float32(1.0), np.float32(2.0)
# LLVM fast-math without "no NaN/inf": exp may overflow to inf on saturated gates, 1/(1+inf) = 0
_FAST_MATH = {"contract", "afn", "arcp", "nsz", "reassoc"}


@njit_cached(fastmath=_FAST_MATH)
def _forward(gi, h0, w_hh_t, b_hh, keep):  # noqa: ANN001, ANN202 - numba kernel
    """Inputs: gi (L, B, 3H), h0 (B, H), w_hh_t (H, 3H), b_hh (3H,), keep (L, B)."""
    steps, batch, gates3 = gi.shape
    hid = gates3 // 3
    out = np.empty((steps, batch, hid), np.float32)
    h_prev = np.empty((steps, batch, hid), np.float32)  # h~ fed into each step
    gates = np.empty((steps, batch, gates3), np.float32)  # r, z, n after activation
    gh_n = np.empty((steps, batch, hid), np.float32)  # W_hn h~ + b_hn
    h = h0.copy()
    for t in range(steps):
        for b in range(batch):
            k = keep[t, b]
            for j in range(hid):
                h[b, j] *= k
        h_prev[t] = h
        gh = np.dot(h, w_hh_t)
        for b in range(batch):
            for j in range(hid):
                r = _ONE / (_ONE + np.exp(-(gi[t, b, j] + gh[b, j] + b_hh[j])))
                z = _ONE / (_ONE + np.exp(-(gi[t, b, hid + j] + gh[b, hid + j] + b_hh[hid + j])))
                hn = gh[b, 2 * hid + j] + b_hh[2 * hid + j]
                # tanh(a) = 2 σ(2a) - 1: libm's tanhf is ~6x slower than expf here
                n = _TWO / (_ONE + np.exp(-_TWO * (gi[t, b, 2 * hid + j] + r * hn))) - _ONE
                gates[t, b, j] = r
                gates[t, b, hid + j] = z
                gates[t, b, 2 * hid + j] = n
                gh_n[t, b, j] = hn
                out[t, b, j] = n + z * (h[b, j] - n)
        h = out[t].copy()
    return out, h_prev, gates, gh_n


@njit_cached(fastmath=_FAST_MATH)
def _backward(d_out, h_prev, gates, gh_n, w_hh, keep):  # noqa: ANN001, ANN202 - numba kernel
    """Gradients w.r.t. gi (L, B, 3H), the hidden pre-activations gh (L, B, 3H) and h0 (B, H)."""
    steps, batch, hid = d_out.shape
    d_gi = np.empty((steps, batch, 3 * hid), np.float32)
    d_gh = np.empty((steps, batch, 3 * hid), np.float32)
    d_h = np.zeros((batch, hid), np.float32)  # dL/dh_t flowing back from step t + 1
    for t in range(steps - 1, -1, -1):
        for b in range(batch):
            for j in range(hid):
                d = d_out[t, b, j] + d_h[b, j]
                r = gates[t, b, j]
                z = gates[t, b, hid + j]
                n = gates[t, b, 2 * hid + j]
                dn = d * (1.0 - z) * (1.0 - n * n)
                dz = d * (h_prev[t, b, j] - n) * z * (1.0 - z)
                dr = dn * gh_n[t, b, j] * r * (1.0 - r)
                d_gi[t, b, j] = dr
                d_gi[t, b, hid + j] = dz
                d_gi[t, b, 2 * hid + j] = dn
                d_gh[t, b, j] = dr
                d_gh[t, b, hid + j] = dz
                d_gh[t, b, 2 * hid + j] = dn * r
                d_h[b, j] = d * z
        d_h += np.dot(d_gh[t], w_hh)
        for b in range(batch):
            k = keep[t, b]
            for j in range(hid):
                d_h[b, j] *= k
    return d_gi, d_gh, d_h


def _np(x: torch.Tensor) -> np.ndarray:
    return np.ascontiguousarray(x.detach().numpy(), dtype=np.float32)


class _Recurrence(torch.autograd.Function):
    """One GRU layer's recurrence given its precomputed input projections gi."""

    @staticmethod
    def forward(ctx, gi, h0, w_hh, b_hh, keep):  # noqa: ANN001, ANN205
        out, h_prev, gates, gh_n = _forward(_np(gi), _np(h0), _np(w_hh.t()), _np(b_hh), _np(keep))
        ctx.kernel_state = (h_prev, gates, gh_n, _np(w_hh), _np(keep))
        return torch.from_numpy(out)

    @staticmethod
    def backward(ctx, d_out):  # noqa: ANN001, ANN205
        h_prev, gates, gh_n, w_hh, keep = ctx.kernel_state
        d_gi, d_gh, d_h0 = _backward(_np(d_out), h_prev, gates, gh_n, w_hh, keep)
        d_gh_t = torch.from_numpy(d_gh).reshape(-1, d_gh.shape[-1])
        d_w_hh = d_gh_t.t() @ torch.from_numpy(h_prev).reshape(-1, h_prev.shape[-1])
        d_b_hh = d_gh_t.sum(0)
        return torch.from_numpy(d_gi), torch.from_numpy(d_h0), d_w_hh, d_b_hh, None


def fused_gru(
    gru: nn.GRU,
    x: torch.Tensor,
    h0: torch.Tensor,
    episode_starts: torch.Tensor | None = None,
) -> torch.Tensor:
    """Outputs (L, B, H) of `gru` over sequences x (L, B, D) from states h0 (layers, B, H).

    episode_starts (L, B): 1.0 where an episode begins; the state is zeroed there (t > 0; the
    state stored for step 0 already is). None = RL² carry-over, no reset inside the window.
    """
    if gru.batch_first or gru.bidirectional or not gru.bias or gru.dropout:
        raise ValueError("fused_gru supports unidirectional, biased, time-major GRUs only")
    if x.dtype != torch.float32 or gru.weight_hh_l0.dtype != torch.float32:
        raise TypeError(
            f"fused_gru computes in float32, got inputs {x.dtype} and weights "
            f"{gru.weight_hh_l0.dtype}; use nn.GRU"
        )
    steps, batch, _ = x.shape
    keep = torch.ones(steps, batch, device=x.device)
    if episode_starts is not None:
        keep[1:] = 1.0 - episode_starts[1:].float()
    out = x
    for layer in range(gru.num_layers):
        w_ih, w_hh = getattr(gru, f"weight_ih_l{layer}"), getattr(gru, f"weight_hh_l{layer}")
        b_ih, b_hh = getattr(gru, f"bias_ih_l{layer}"), getattr(gru, f"bias_hh_l{layer}")
        gi = torch.nn.functional.linear(out, w_ih, b_ih).contiguous()
        out = _Recurrence.apply(gi, h0[layer], w_hh, b_hh, keep)
    return out
