"""`ForceToken`: the force reading as one token, for the paper's ablations of where the force enters.

ForceVLA's plug-insertion ablation (Table 2) compares FVLMoE with simpler placements of the force:
a projected force token in the VLM's prefix (``linear_before_vlm``), the same token passed through a
sparse MoE first (``moe_before_vlm``), and the projected token handed to the action expert after the
VLM without FVLMoE (``concat_after_vlm``). This module makes that token; the host places it.

Shapes: ``b`` batch, ``f`` force size, ``w`` the token's width (the VLM's before it, the expert's after).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

from torch import Tensor, nn

from .moe import RouterStats, SparseMoE

if TYPE_CHECKING:  # the config module imports this one, through the fusion table
    from .config import ForceAdapterConfig


class ForceTokenOutput(NamedTuple):
    token: Tensor  # [b, 1, w]
    aux_loss: Tensor  # scalar: the MoE's load-balance + z-loss, coefficients applied (0 without a MoE)
    load_balance_loss: Tensor
    router_z_loss: Tensor
    router: RouterStats | None  # the MoE's routing of the b tokens; None without a MoE


class ForceToken(nn.Module):
    """``Linear(f -> w)(force)``, with ``moe_before_vlm`` followed by a residual sparse MoE (``w`` wide)."""

    def __init__(self, config: ForceAdapterConfig) -> None:
        super().__init__()
        if not config.is_resolved:
            raise ValueError("ForceToken needs a resolved config (vlm_width, expert_width); call config.resolve")
        fusion = config.fusion_spec
        if not fusion.adds_token:
            raise ValueError(f"ForceToken is for the force-token fusions, got fusion={config.fusion!r}")
        width = config.expert_width if fusion.enters == "suffix_token" else config.vlm_width
        self.config = config
        self.proj = nn.Linear(config.force_dim, width)
        if config.zero_init_output:  # the token starts at zero (its presence still changes attention)
            nn.init.zeros_(self.proj.weight)
            nn.init.zeros_(self.proj.bias)
        self.moe_norm = self.moe = None
        if fusion.routes:
            self.moe_norm = nn.LayerNorm(width)
            self.moe = SparseMoE(
                width,
                config.expert_hidden or width,
                config.num_experts,
                config.top_k,
                config.load_balance_coef,
                config.router_z_loss_coef,
                config.router_jitter,
            )

    def forward(self, force: Tensor) -> ForceTokenOutput:
        """``force`` [b, f] -> the token [b, 1, w] and the MoE's losses."""
        token = self.proj(force.to(self.proj.weight.dtype))  # [b, w]
        zero = token.new_zeros(())
        if self.moe is None:
            return ForceTokenOutput(token[:, None], zero, zero, zero, None)
        moe = self.moe(self.moe_norm(token))
        token = token + moe.output
        aux = moe.load_balance_loss + moe.router_z_loss
        return ForceTokenOutput(token[:, None], aux, moe.load_balance_loss, moe.router_z_loss, moe.stats)
