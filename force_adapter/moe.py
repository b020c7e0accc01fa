"""Sparse mixture of experts with exact, drop-free top-k routing.

Shapes: ``t`` tokens, ``d`` model width, ``e`` experts, ``k`` experts per token.

Each token is computed only by the experts it is routed to (no dense compute of all experts)
and no token is dropped, so a token's output never depends on the other tokens in the batch:
    y(x) = sum_{i in TopK(x)} g_i(x) * E_i(x),   g = softmax(router(x))  (not renormalized).
"""

from __future__ import annotations

from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import Tensor, nn


class RouterStats(NamedTuple):
    """Routing of the valid tokens, for analysis (detached)."""

    expert_index: Tensor  # [t, k] chosen experts
    expert_prob: Tensor  # [t, k] their router probabilities
    probs: Tensor  # [t, e] full router distribution
    tokens_per_expert: Tensor  # [e] valid tokens routed to each expert


class MoEOutput(NamedTuple):
    output: Tensor  # [t, d]
    load_balance_loss: Tensor  # scalar, already multiplied by its coefficient
    router_z_loss: Tensor  # scalar, already multiplied by its coefficient
    stats: RouterStats


class ExpertMLP(nn.Module):
    """One expert: d -> hidden -> d with a GELU."""

    def __init__(self, dim: int, hidden: int) -> None:
        super().__init__()
        self.fc1 = nn.Linear(dim, hidden)
        self.act = nn.GELU(approximate="tanh")
        self.fc2 = nn.Linear(hidden, dim)

    def forward(self, x: Tensor) -> Tensor:
        return self.fc2(self.act(self.fc1(x)))


class SparseMoE(nn.Module):
    """Top-k MoE: bias-free router, fp32 softmax, optional jitter, Switch and z auxiliary losses."""

    def __init__(
        self,
        dim: int,
        hidden: int,
        num_experts: int,
        top_k: int = 1,
        load_balance_coef: float = 0.0,
        router_z_loss_coef: float = 0.0,
        router_jitter: float = 0.0,
    ) -> None:
        super().__init__()
        self.num_experts = num_experts
        self.top_k = top_k
        self.load_balance_coef = load_balance_coef
        self.router_z_loss_coef = router_z_loss_coef
        self.router_jitter = router_jitter
        self.router = nn.Linear(dim, num_experts, bias=False)
        self.experts = nn.ModuleList(ExpertMLP(dim, hidden) for _ in range(num_experts))

    def forward(self, x: Tensor, valid: Tensor | None = None) -> MoEOutput:
        """Route ``x`` [t, d]; ``valid`` [t] (bool) excludes tokens from the losses and statistics."""
        router_in = x
        if self.training and self.router_jitter > 0:
            noise = torch.empty_like(x).uniform_(1.0 - self.router_jitter, 1.0 + self.router_jitter)
            router_in = x * noise
        logits = self.router(router_in).float()  # [t, e]
        probs = logits.softmax(dim=-1)
        gate, index = probs.topk(self.top_k, dim=-1)  # [t, k]

        output = self._dispatch(x, gate.to(x.dtype), index)
        if valid is None:
            valid = torch.ones(x.shape[0], dtype=torch.bool, device=x.device)
        lb_loss, z_loss = self._aux_losses(logits[valid], probs[valid], index[valid])
        counts = torch.bincount(index[valid].flatten(), minlength=self.num_experts)
        stats = RouterStats(index[valid].detach(), gate[valid].detach(), probs[valid].detach(), counts)
        return MoEOutput(output, lb_loss, z_loss, stats)

    def _dispatch(self, x: Tensor, gate: Tensor, index: Tensor) -> Tensor:
        """Send each (token, slot) pair to its expert only, weight by its gate, sum per token.

        Every expert is called, with an empty batch when no token chose it, so all expert
        parameters are in the graph and get a (zero) gradient: DistributedDataParallel then needs
        no ``find_unused_parameters`` however the router splits the tokens across ranks.
        """
        flat_expert = index.flatten()  # [t*k]
        order = torch.argsort(flat_expert, stable=True)
        token_of_slot = order // self.top_k
        counts = torch.bincount(flat_expert, minlength=self.num_experts).tolist()
        output = torch.zeros_like(x)
        start = 0
        for expert, count in zip(self.experts, counts, strict=True):
            slots = order[start : start + count]
            tokens = token_of_slot[start : start + count]
            y = expert(x[tokens]) * gate.flatten()[slots, None]
            output = output.index_add(0, tokens, y)
            start += count
        return output

    def _aux_losses(self, logits: Tensor, probs: Tensor, index: Tensor) -> tuple[Tensor, Tensor]:
        zero = logits.new_zeros(())
        if logits.shape[0] == 0:
            return zero, zero
        lb_loss = zero
        if self.load_balance_coef > 0:
            routed = F.one_hot(index, self.num_experts).float().sum(dim=1)  # [t, e]
            fraction = routed.mean(dim=0) / self.top_k
            lb_loss = self.load_balance_coef * self.num_experts * (fraction * probs.mean(dim=0)).sum()
        z_loss = zero
        if self.router_z_loss_coef > 0:
            z_loss = self.router_z_loss_coef * torch.logsumexp(logits, dim=-1).square().mean()
        return lb_loss, z_loss
