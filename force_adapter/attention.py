"""Multi-head attention whose queries can be a subset of the tokens it attends over.

Shapes: ``b`` batch, ``q`` queries, ``n`` context tokens, ``d`` width, ``h`` heads, ``c`` head width.
"""

from __future__ import annotations

import torch.nn.functional as F
from torch import Tensor, nn


class MaskedAttention(nn.Module):
    """Attention of queries [b, q, d] over context [b, n, d]; padded context tokens are never keys."""

    def __init__(self, dim: int, num_heads: int, head_dim: int) -> None:
        super().__init__()
        self.num_heads = num_heads
        inner = num_heads * head_dim
        self.q_proj = nn.Linear(dim, inner)
        self.k_proj = nn.Linear(dim, inner)
        self.v_proj = nn.Linear(dim, inner)
        self.o_proj = nn.Linear(inner, dim)

    def forward(self, queries: Tensor, context: Tensor, context_valid: Tensor) -> Tensor:
        """``context_valid`` [b, n] (bool): False marks padding, excluded as a key."""
        q, k, v = (
            self._heads(self.q_proj(queries)),
            self._heads(self.k_proj(context)),
            self._heads(self.v_proj(context)),
        )
        out = F.scaled_dot_product_attention(q, k, v, attn_mask=context_valid[:, None, None, :])  # [b, h, q, c]
        return self.o_proj(out.transpose(1, 2).flatten(2))

    def _heads(self, x: Tensor) -> Tensor:
        """[b, m, h*c] -> [b, h, m, c]."""
        return x.unflatten(-1, (self.num_heads, -1)).transpose(1, 2)
