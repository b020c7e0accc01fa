import pytest
import torch

from force_adapter import SparseMoE


def dense_reference(moe: SparseMoE, x: torch.Tensor) -> torch.Tensor:
    """y = sum_{i in TopK} g_i(x) E_i(x), computing every expert on every token."""
    probs = moe.router(x).float().softmax(-1)
    gate, index = probs.topk(moe.top_k, dim=-1)
    every = torch.stack([expert(x) for expert in moe.experts], dim=1)  # [t, e, d]
    chosen = every.gather(1, index[..., None].expand(-1, -1, x.shape[-1]))  # [t, k, d]
    return (chosen * gate[..., None]).sum(1)


@pytest.mark.parametrize("top_k", [1, 2])
def test_sparse_dispatch_equals_the_dense_formula(top_k):
    torch.manual_seed(0)
    moe = SparseMoE(dim=16, hidden=24, num_experts=4, top_k=top_k)
    x = torch.randn(40, 16)
    torch.testing.assert_close(moe(x).output, dense_reference(moe, x), rtol=1e-5, atol=1e-6)


def test_tokens_are_computed_only_by_their_experts():
    torch.manual_seed(0)
    moe = SparseMoE(dim=8, hidden=8, num_experts=4, top_k=1)
    seen = [0] * 4
    for i, expert in enumerate(moe.experts):
        expert.register_forward_hook(lambda m, inp, out, i=i: seen.__setitem__(i, seen[i] + inp[0].shape[0]))
    out = moe(torch.randn(50, 8))
    assert sum(seen) == 50
    assert seen == out.stats.tokens_per_expert.tolist()


def test_no_token_is_dropped_and_outputs_do_not_depend_on_the_batch():
    torch.manual_seed(0)
    moe = SparseMoE(dim=8, hidden=8, num_experts=4, top_k=1)
    x = torch.randn(64, 8)
    full = moe(x).output
    assert (full.abs().sum(-1) > 0).all()
    torch.testing.assert_close(moe(x[:5]).output, full[:5], rtol=1e-6, atol=1e-7)
    torch.testing.assert_close(moe(x[30:31]).output, full[30:31], rtol=1e-6, atol=1e-7)


def test_auxiliary_losses_follow_their_formulas_and_skip_invalid_tokens():
    torch.manual_seed(0)
    moe = SparseMoE(dim=8, hidden=8, num_experts=4, top_k=1, load_balance_coef=0.01, router_z_loss_coef=0.001)
    x = torch.randn(30, 8)
    valid = torch.arange(30) < 20
    out = moe(x, valid)
    logits = moe.router(x[:20]).float()
    probs = logits.softmax(-1)
    fraction = torch.bincount(probs.argmax(-1), minlength=4).float() / 20
    expected_lb = 0.01 * 4 * (fraction * probs.mean(0)).sum()
    expected_z = 0.001 * torch.logsumexp(logits, -1).square().mean()
    torch.testing.assert_close(out.load_balance_loss, expected_lb)
    torch.testing.assert_close(out.router_z_loss, expected_z)
    assert out.stats.tokens_per_expert.sum().item() == 20
    assert out.stats.expert_index.shape == (20, 1)
    torch.testing.assert_close(out.stats.expert_prob[:, 0], probs.max(-1).values)


def test_auxiliary_losses_are_zero_when_disabled_and_have_gradients_when_enabled():
    torch.manual_seed(0)
    x = torch.randn(10, 8)
    assert SparseMoE(8, 8, 4)(x).load_balance_loss.item() == 0.0
    moe = SparseMoE(8, 8, 4, load_balance_coef=0.01, router_z_loss_coef=0.001)
    out = moe(x)
    (out.load_balance_loss + out.router_z_loss).backward()
    assert moe.router.weight.grad.abs().sum() > 0


def test_router_jitter_acts_only_in_training():
    torch.manual_seed(0)
    moe = SparseMoE(8, 8, 4, router_jitter=0.5)
    x = torch.randn(200, 8)
    moe.eval()
    torch.testing.assert_close(moe(x).output, moe(x).output)
    moe.train()
    assert not torch.equal(moe(x).stats.probs, moe(x).stats.probs)


def test_an_expert_without_tokens_gets_a_zero_gradient_not_none():
    torch.manual_seed(0)
    moe = SparseMoE(8, 8, 4)
    with torch.no_grad():
        moe.router.weight.zero_()
        moe.router.weight[2] = 1.0  # route (almost) every token to expert 2
    x = torch.randn(12, 8).abs()
    out = moe(x)
    assert out.stats.tokens_per_expert.tolist() == [0, 0, 12, 0]
    out.output.sum().backward()
    for i, expert in enumerate(moe.experts):
        grads = [p.grad for p in expert.parameters()]
        assert all(g is not None for g in grads), f"expert {i} has parameters outside the graph"
        assert (sum(g.abs().sum() for g in grads) > 0) == (i == 2)
