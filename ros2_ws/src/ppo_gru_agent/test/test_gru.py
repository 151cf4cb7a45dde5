"""gru_sequence against ATen's GRU: the same outputs and gradients, with the state zeroed inside sequences."""

import pytest
import torch
from torch import nn

from ppo_gru_agent.gru import gru_sequence


def aten_reference(x, h0, gru: nn.GRU, keep):
    """ATen's GRU cell step by step, the state multiplied by ``keep`` before each step."""
    h, outs = h0, []
    for t in range(x.shape[0]):
        h = torch.gru_cell(
            x[t], h * keep[t].unsqueeze(-1), gru.weight_ih_l0, gru.weight_hh_l0, gru.bias_ih_l0, gru.bias_hh_l0
        )
        outs.append(h)
    return torch.stack(outs), h


def ours(x, h0, gru: nn.GRU, keep):
    gi = nn.functional.linear(x, gru.weight_ih_l0, gru.bias_ih_l0)
    return gru_sequence(gi, h0, gru.weight_hh_l0, gru.bias_hh_l0, keep)


@pytest.mark.parametrize("dtype,tol", [(torch.float64, 1e-12), (torch.float32, 2e-5)])
def test_outputs_and_gradients_equal_atens(dtype, tol):
    torch.manual_seed(0)
    T, B, D, H = 9, 5, 12, 8
    gru = nn.GRU(D, H).to(dtype)
    x = torch.randn(T, B, D, dtype=dtype, requires_grad=True)
    h0 = torch.randn(B, H, dtype=dtype, requires_grad=True)
    keep = torch.ones(T, B, dtype=dtype)
    keep[0, 1] = keep[3, 0] = keep[3, 4] = keep[8, 2] = 0.0  # episodes starting at the first, a middle, the last step
    w_out, w_last = torch.randn(T, B, H, dtype=dtype), torch.randn(B, H, dtype=dtype)
    results = []
    for fn in (aten_reference, ours):
        out, last = fn(x, h0, gru, keep)
        loss = (out * w_out).sum() + (last * w_last).sum()  # both outputs carry gradient
        grads = torch.autograd.grad(loss, [x, h0, *gru.parameters()])
        results.append((out.detach(), last.detach(), grads))
    (ref_out, ref_last, ref_grads), (our_out, our_last, our_grads) = results
    torch.testing.assert_close(our_out, ref_out, atol=tol, rtol=tol)
    torch.testing.assert_close(our_last, ref_last, atol=tol, rtol=tol)
    for name, a, b in zip(["x", "h0", *dict(gru.named_parameters())], our_grads, ref_grads):
        torch.testing.assert_close(a, b, atol=tol, rtol=tol, msg=lambda m: f"gradient at {name}: {m}")


def test_gradcheck_in_float64():
    torch.manual_seed(1)
    T, B, H = 5, 3, 4
    gi = torch.randn(T, B, 3 * H, dtype=torch.float64, requires_grad=True)
    h0 = torch.randn(B, H, dtype=torch.float64, requires_grad=True)
    w_hh = torch.randn(3 * H, H, dtype=torch.float64, requires_grad=True)
    b_hh = torch.randn(3 * H, dtype=torch.float64, requires_grad=True)
    keep = torch.tensor([[1, 1, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1], [1, 1, 0]], dtype=torch.float64)
    assert torch.autograd.gradcheck(lambda *a: gru_sequence(*a, keep), (gi, h0, w_hh, b_hh))


def test_one_step_without_grad_is_the_cell():
    """A single step in inference mode (how a rollout would call it) is ATen's cell on the reset state."""
    torch.manual_seed(2)
    gru = nn.GRU(6, 4)
    x, h = torch.randn(1, 3, 6), torch.randn(3, 4)
    keep = torch.tensor([[1.0, 0.0, 1.0]])
    with torch.inference_mode():
        out, last = ours(x, h, gru, keep)
        ref, _ = aten_reference(x, h, gru, keep)
    torch.testing.assert_close(out, ref)
    torch.testing.assert_close(last, ref[0])
