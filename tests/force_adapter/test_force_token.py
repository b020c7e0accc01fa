"""`ForceToken`: the ablations' force token (its width, zero start, MoE residual and losses)."""

import pytest
import torch

from force_adapter import ForceAdapterConfig, ForceToken, HostSpec

HOST = HostSpec(vlm_width=16, expert_width=8, horizon=4)


def token_for(fusion: str, **options) -> ForceToken:
    return ForceToken(ForceAdapterConfig(fusion=fusion, num_experts=2, **options).resolve(HOST))


@pytest.mark.parametrize(
    ("fusion", "width"), [("linear_before_vlm", 16), ("moe_before_vlm", 16), ("concat_after_vlm", 8)]
)
def test_the_token_has_the_width_of_where_it_goes_and_starts_at_zero_without_a_moe(fusion, width):
    force = torch.randn(3, 6)
    out = token_for(fusion)(force)
    assert out.token.shape == (3, 1, width)
    if fusion != "moe_before_vlm":
        assert torch.equal(out.token, torch.zeros(3, 1, width)) and out.router is None
    active = token_for(fusion, zero_init_output=False)
    assert not torch.allclose(active(force).token, active(-force).token)


def test_the_moe_token_is_the_projection_plus_the_routed_expert_with_its_losses():
    torch.manual_seed(0)
    token = token_for("moe_before_vlm", zero_init_output=False, load_balance_coef=0.01, router_z_loss_coef=0.001)
    force = torch.randn(5, 6)
    out = token(force)
    projected = token.proj(force)
    torch.testing.assert_close(out.token[:, 0], projected + token.moe(token.moe_norm(projected)).output)
    assert out.load_balance_loss > 0 and out.router_z_loss > 0
    torch.testing.assert_close(out.aux_loss, out.load_balance_loss + out.router_z_loss)
    assert out.router.tokens_per_expert.sum() == 5


def test_a_token_needs_a_resolved_token_fusion():
    with pytest.raises(ValueError, match="needs a resolved config"):
        ForceToken(ForceAdapterConfig(fusion="linear_before_vlm"))
    with pytest.raises(ValueError, match="is for the force-token fusions, got fusion='fvlmoe'"):
        ForceToken(ForceAdapterConfig().resolve(HOST))
