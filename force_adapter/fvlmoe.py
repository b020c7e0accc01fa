"""FVLMoE: fuses a force reading with the VLM's output tokens into action-expert guidance.

Shapes: ``b`` batch, ``n`` VLM output tokens, ``f`` force size, ``d`` VLM width,
``D`` action-expert width, ``H`` guidance tokens.

Sequence: ``[VLM output tokens; force token]`` (n + 1 tokens), where the force token is
``Linear(f -> d)(force)``. One pre-LayerNorm encoder block (masked multi-head attention, MLP),
then a sparse MoE with a residual around it, then ``Linear(d -> D)``.

With a force history of ``K`` readings (``force`` [b, K, f]) the sequence ends with K force tokens
(``force_history_tokens='each'``: the shared projection plus a learned position per reading) or one
``Linear(K * f -> d)`` token (``'summary'``). With ``future_force_coef > 0`` a head ``Linear(d -> f)``
reads the H tokens before the output projection: token i predicts the reading i + 1 steps ahead.

Which tokens are the H guidance tokens: the last H *valid* tokens of ``[VLM output; force
token]`` in sequence order. Padded prompt tokens and masked cameras are skipped, so the window is
the force token, preceded by the last H - 1 valid VLM tokens (the end of the prompt, then image
tokens if the prompt is shorter). Only if fewer than H tokens are valid does the window start with
padded positions (in sequence order); those rows are left out of routing losses and statistics.
The window depends only on the valid-token mask, which is the same in training and inference, and
padding never reaches a valid token (it is masked as an attention key), so adding padding does
not change the guidance.

The block's output is only ever read at those H positions, and every part but attention is
token-wise, so only their queries, MLP, experts and projection are computed; keys and values
come from all n + 1 tokens. The result equals running the block over the whole sequence.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import torch
from torch import Tensor, nn

from .attention import MaskedAttention
from .moe import RouterStats, SparseMoE

if TYPE_CHECKING:  # the config module imports this one, through the fusion table
    from .config import ForceAdapterConfig


class FVLMoEOutput(NamedTuple):
    guidance: Tensor  # [b, H, D], added to the action expert's last H tokens
    aux_loss: Tensor  # scalar: load-balance + z-loss, coefficients applied (0 when disabled)
    load_balance_loss: Tensor
    router_z_loss: Tensor
    router: RouterStats  # over the valid guidance tokens, flattened to [b*H] rows
    future_force: Tensor | None = None  # [b, H, f], the next H readings predicted (future_force_coef > 0)


class FVLMoE(nn.Module):
    """Force-aware vision-language mixture of experts (ForceVLA, paper Table 4)."""

    def __init__(self, config: ForceAdapterConfig) -> None:
        super().__init__()
        if not config.is_resolved:
            raise ValueError("FVLMoE needs a resolved config (vlm_width, expert_width, horizon); call config.resolve")
        d = config.vlm_width
        self.config = config
        self.horizon = config.horizon
        self.history = config.force_history
        summary = self.history > 1 and config.force_history_tokens == "summary"
        self.force_proj = nn.Linear(config.force_dim * (self.history if summary else 1), d)
        # 'each': one learned position per reading, the newest last
        each = self.history > 1 and not summary
        self.history_position = nn.Parameter(torch.randn(self.history, d) * 0.02) if each else None
        self.attn_norm = nn.LayerNorm(d)
        self.attn = MaskedAttention(d, config.num_heads, config.head_dim or d // config.num_heads)
        self.mlp_norm = nn.LayerNorm(d)
        hidden = max(1, round(d * config.mlp_ratio))
        self.mlp = nn.Sequential(nn.Linear(d, hidden), nn.GELU(approximate="tanh"), nn.Linear(hidden, d))
        self.moe_norm = nn.LayerNorm(d)
        self.moe = SparseMoE(
            d,
            config.expert_hidden or d,
            config.num_experts,
            config.top_k,
            config.load_balance_coef,
            config.router_z_loss_coef,
            config.router_jitter,
        )
        self.out_proj = nn.Linear(d, config.expert_width)
        if config.zero_init_output:
            nn.init.zeros_(self.out_proj.weight)
            nn.init.zeros_(self.out_proj.bias)
        self.future_force_head = nn.Linear(d, config.force_dim) if config.future_force_coef > 0 else None

    def forward(self, vl_tokens: Tensor, vl_valid: Tensor, force: Tensor) -> FVLMoEOutput:
        """``vl_tokens`` [b, n, d], ``vl_valid`` [b, n] (bool, False = padding), ``force`` [b, f]
        (with a force history of K readings: [b, K, f], the newest last)."""
        dtype = self.force_proj.weight.dtype
        force_tokens = self._force_tokens(force.to(dtype))  # [b, k, d]
        tokens = torch.cat([vl_tokens.to(dtype), force_tokens], dim=1)  # [b, n+k, d]
        always = vl_valid.new_ones(vl_valid.shape[0], force_tokens.shape[1], dtype=torch.bool)
        valid = torch.cat([vl_valid.bool(), always], dim=1)

        window = guidance_window(valid, self.horizon)  # [b, H]
        normed = self.attn_norm(tokens)
        x = _take(tokens, window) + self.attn(_take(normed, window), normed, valid)
        x = x + self.mlp(self.mlp_norm(x))

        window_valid = valid.gather(1, window)  # [b, H]
        moe = self.moe(self.moe_norm(x).flatten(0, 1), window_valid.flatten())
        x = x + moe.output.view_as(x)
        guidance = self.out_proj(x)
        aux = moe.load_balance_loss + moe.router_z_loss
        future = self.future_force_head(x) if self.future_force_head is not None else None
        return FVLMoEOutput(guidance, aux, moe.load_balance_loss, moe.router_z_loss, moe.stats, future)

    def _force_tokens(self, force: Tensor) -> Tensor:
        """The force's tokens [b, k, d]: one for a reading [b, f] or a summarized history, K for a history."""
        if self.history == 1:
            if force.ndim != 2:
                raise ValueError(f"FVLMoE without a force history takes a force [b, f], got {list(force.shape)}")
            return self.force_proj(force)[:, None]
        if force.ndim != 3 or force.shape[1] != self.history:
            raise ValueError(
                f"FVLMoE with force_history={self.history} takes [b, {self.history}, f], got {list(force.shape)}"
            )
        if self.history_position is None:  # 'summary'
            return self.force_proj(force.flatten(1))[:, None]
        return self.force_proj(force) + self.history_position


def guidance_window(valid: Tensor, horizon: int) -> Tensor:
    """Indices [b, H] of the last ``horizon`` valid positions of ``valid`` [b, m], in order.

    A stable sort puts padded positions first and valid ones last, each group in sequence
    order, so the tail of the permutation is the last valid positions.
    """
    if valid.shape[1] < horizon:
        raise ValueError(f"FVLMoE needs at least horizon={horizon} tokens, got a sequence of {valid.shape[1]}")
    order = torch.argsort(valid.to(torch.int8), dim=1, stable=True)
    return order[:, -horizon:]


def _take(x: Tensor, index: Tensor) -> Tensor:
    """Rows ``index`` [b, H] of ``x`` [b, m, d] -> [b, H, d]."""
    return x.gather(1, index[..., None].expand(-1, -1, x.shape[-1]))
