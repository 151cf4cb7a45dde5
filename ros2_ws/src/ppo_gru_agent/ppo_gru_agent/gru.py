"""The GRU recurrence of the policy, with a backward pass of its own.

PyTorch's GRU equations (``nn.GRU``'s weights, gates in the order r, z, n)::

    r = sigmoid(gi_r + gh_r)        gi = x W_ih^T + b_ih   (all steps at once, outside this module)
    z = sigmoid(gi_z + gh_z)        gh = h W_hh^T + b_hh   (one step at a time)
    n = tanh(gi_n + r * gh_n)
    h' = n + z * (h - n)

with the state zeroed before every step where an episode starts (``keep = 0``). This is the recurrence the PPO
update trains through. On CPU, ATen runs a GRU sequence as a dozen small ops per step, and autograd records each
of them. Here autograd sees one node per sequence: the forward runs per step one GEMM (``h W_hh^T``) and five
vectorised torch ops, the backward per step one compiled kernel and one GEMM (``dgh W_hh``), and the recurrent
weights' gradient is a single GEMM over all steps. What it saves is in docs/performance.md (the update) and in
``./deltanav bench``'s ``ratio_gru_sequence_vs_aten``.

The rollout's single steps keep ATen's ``torch.gru_cell`` (:meth:`RecurrentActorCritic.step`): at batch 8 it is
faster than this module's five ops. Both compute PyTorch's equations in float32; ``test/test_gru.py`` holds this
module to ATen's outputs and gradients, and ``nn.GRU`` keeps the parameters (checkpoints and the ONNX export are
unchanged).
"""

from __future__ import annotations

import numpy as np
import torch
from numba import njit


@njit(cache=True)
def _step_back(d_out, keep_next, dh_used_next, h_used, gh, r_all, z_all, n_all, dgi, dgh, dh_used):
    """One step back. The gradient at this step's h' is its output's plus the next step's gradient at its starting
    state (zeroed where that step reset the state). Fills the gradients at gi and gh (``[B, 3H]``) and the part of
    the gradient at this step's starting state that bypasses W_hh (``z * dh``); the caller adds ``dgh W_hh``.
    Only arithmetic, no transcendental function, so it stays a compiled loop rather than a dozen torch ops."""
    batch, hidden = d_out.shape
    one = np.float32(1.0)
    for b in range(batch):
        k = keep_next[b]
        for j in range(hidden):
            g = d_out[b, j] + k * dh_used_next[b, j]
            r, z, n = r_all[b, j], z_all[b, j], n_all[b, j]
            dn = g * (one - z) * (one - n * n)
            dr = dn * gh[b, 2 * hidden + j] * r * (one - r)
            dz = g * (h_used[b, j] - n) * z * (one - z)
            dgi[b, j] = dr
            dgh[b, j] = dr
            dgi[b, hidden + j] = dz
            dgh[b, hidden + j] = dz
            dgi[b, 2 * hidden + j] = dn
            dgh[b, 2 * hidden + j] = dn * r
            dh_used[b, j] = g * z


class _GRUSequence(torch.autograd.Function):
    """``(gi [T, B, 3H], h0 [B, H], w_hh [3H, H], b_hh [3H], keep [T, B]) -> (out [T, B, H], h_T [B, H])``."""

    @staticmethod
    def forward(ctx, gi, h0, w_hh, b_hh, keep):
        T, B, H = gi.shape[0], gi.shape[1], h0.shape[1]
        w_hh_t = w_hh.t()
        out = torch.empty(T, B, H, dtype=gi.dtype)
        h_used = torch.empty(T, B, H, dtype=gi.dtype)  # the state each step started from (after its reset)
        gh = torch.empty(T, B, 3 * H, dtype=gi.dtype)
        rz = torch.empty(T, B, 2 * H, dtype=gi.dtype)
        n = torch.empty(T, B, H, dtype=gi.dtype)
        keep_col = keep.unsqueeze(-1)
        h = h0
        for t in range(T):
            torch.mul(h, keep_col[t], out=h_used[t])
            torch.addmm(b_hh, h_used[t], w_hh_t, out=gh[t])
            torch.add(gi[t, :, : 2 * H], gh[t, :, : 2 * H], out=rz[t]).sigmoid_()
            torch.addcmul(gi[t, :, 2 * H :], rz[t, :, :H], gh[t, :, 2 * H :], out=n[t]).tanh_()
            torch.lerp(n[t], h_used[t], rz[t, :, H:], out=out[t])
            h = out[t]
        ctx.save_for_backward(w_hh, keep, h_used, gh, rz, n)
        return out, out[T - 1].clone()

    @staticmethod
    def backward(ctx, d_out, d_last):
        w_hh, keep, h_used, gh, rz, n = ctx.saved_tensors
        T, B, H = h_used.shape
        dtype = h_used.dtype
        d_out = torch.zeros(T, B, H, dtype=dtype) if d_out is None else d_out.contiguous()
        dgi = torch.empty(T, B, 3 * H, dtype=dtype)
        dgh = torch.empty(T, B, 3 * H, dtype=dtype)
        dh_used = torch.zeros(T + 1, B, H, dtype=dtype)
        keep_next = torch.ones(T, B, dtype=dtype)  # step t + 1's keep (the last step has no next: dh_used[T] is 0)
        keep_next[: T - 1] = keep[1:]
        if d_last is not None:  # h_T is out[T - 1]: its gradient joins that step's output gradient
            d_out = d_out.clone()
            d_out[T - 1] += d_last
        r, z = rz[..., :H], rz[..., H:]
        arrays = [a.numpy() for a in (d_out, keep_next, dh_used, h_used, gh, r, z, n, dgi, dgh)]
        d_out_np, keep_np, dh_used_np, h_used_np, gh_np, r_np, z_np, n_np, dgi_np, dgh_np = arrays
        for t in range(T - 1, -1, -1):
            _step_back(
                d_out_np[t],
                keep_np[t],
                dh_used_np[t + 1],
                h_used_np[t],
                gh_np[t],
                r_np[t],
                z_np[t],
                n_np[t],
                dgi_np[t],
                dgh_np[t],
                dh_used_np[t],
            )
            dh_used[t].addmm_(dgh[t], w_hh)
        dgh_flat = dgh.reshape(T * B, 3 * H)
        d_w_hh = dgh_flat.t() @ h_used.reshape(T * B, H)
        return dgi, dh_used[0] * keep[0].unsqueeze(-1), d_w_hh, dgh_flat.sum(0), None


def gru_sequence(
    gi: torch.Tensor, h0: torch.Tensor, w_hh: torch.Tensor, b_hh: torch.Tensor, keep: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Run the recurrence over ``T`` steps: ``gi [T, B, 3H]`` (the input projection, ``x W_ih^T + b_ih``),
    ``h0 [B, H]`` the state before step 0, ``keep [T, B]`` (0 where the state is zeroed before that step).
    Returns ``(out [T, B, H], h_T [B, H])``. Float32 or float64 on CPU."""
    return _GRUSequence.apply(gi, h0, w_hh, b_hh, keep.to(gi.dtype))
