import pytest
import torch

from force_adapter import ForceAdapterConfig, FVLMoE
from force_adapter.fvlmoe import guidance_window


def make(horizon=5, zero_init=False, **kwargs) -> FVLMoE:
    torch.manual_seed(0)
    cfg = ForceAdapterConfig(vlm_width=32, expert_width=16, horizon=horizon, zero_init_output=zero_init, **kwargs)
    return FVLMoE(cfg).eval()


def full_sequence_reference(m: FVLMoE, tokens, valid, force):
    """The encoder block over every token (no query subsetting), then the last valid H tokens."""
    seq = torch.cat([tokens, m.force_proj(force)[:, None]], 1)
    valid = torch.cat([valid, torch.ones(len(valid), 1, dtype=torch.bool)], 1)
    normed = m.attn_norm(seq)
    x = seq + m.attn(normed, normed, valid)
    x = x + m.mlp(m.mlp_norm(x))
    x = x + m.moe(m.moe_norm(x).flatten(0, 1)).output.view_as(x)
    out = m.out_proj(x)
    rows = [out[b, valid[b]][-m.horizon :] for b in range(len(out))]
    return torch.stack(rows)


def test_output_shape_and_zero_init():
    m = make(zero_init=True)
    out = m(torch.randn(3, 20, 32), torch.ones(3, 20, dtype=torch.bool), torch.randn(3, 6))
    assert out.guidance.shape == (3, 5, 16)
    assert out.guidance.abs().max().item() == 0.0
    assert out.aux_loss.item() == 0.0


def test_computing_only_the_window_equals_the_full_block():
    m = make()
    tokens, force = torch.randn(3, 20, 32), torch.randn(3, 6)
    valid = torch.ones(3, 20, dtype=torch.bool)
    valid[1, 15:] = False
    valid[2, :4] = False
    valid[2, 17:] = False
    expected = full_sequence_reference(m, tokens, valid, force)
    torch.testing.assert_close(m(tokens, valid, force).guidance, expected, rtol=1e-5, atol=1e-6)


def test_padding_does_not_change_the_guidance():
    m = make()
    tokens, force = torch.randn(2, 12, 32), torch.randn(2, 6)
    valid = torch.ones(2, 12, dtype=torch.bool)
    padded = torch.cat([tokens, torch.randn(2, 7, 32)], 1)
    padded_valid = torch.cat([valid, torch.zeros(2, 7, dtype=torch.bool)], 1)
    torch.testing.assert_close(m(padded, padded_valid, force).guidance, m(tokens, valid, force).guidance)


def test_guidance_window_is_the_last_valid_tokens_in_order():
    valid = torch.tensor([[1, 1, 1, 1, 0, 0, 1], [0, 1, 1, 0, 1, 1, 1], [1, 0, 0, 0, 0, 0, 1]], dtype=torch.bool)
    assert guidance_window(valid, 3).tolist() == [[2, 3, 6], [4, 5, 6], [5, 0, 6]]


def test_guidance_depends_on_force():
    m = make()
    tokens, valid = torch.randn(2, 10, 32), torch.ones(2, 10, dtype=torch.bool)
    a = m(tokens, valid, torch.zeros(2, 6)).guidance
    b = m(tokens, valid, torch.ones(2, 6)).guidance
    assert (a - b).abs().mean() > 1e-3


def test_router_stats_cover_the_valid_window_tokens():
    m = make(horizon=6, load_balance_coef=0.01)
    out = m(torch.randn(4, 10, 32), torch.ones(4, 10, dtype=torch.bool), torch.randn(4, 6))
    assert out.router.tokens_per_expert.sum().item() == 4 * 6
    assert out.aux_loss.item() > 0


def test_needs_a_resolved_config_and_enough_tokens():
    with pytest.raises(ValueError, match="needs a resolved config"):
        FVLMoE(ForceAdapterConfig())
    with pytest.raises(ValueError, match="at least horizon=5 tokens, got a sequence of 4"):
        make()(torch.randn(1, 3, 32), torch.ones(1, 3, dtype=torch.bool), torch.randn(1, 6))
