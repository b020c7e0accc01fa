"""Sparse mixture of experts with exact, drop-free top-k routing.

Shapes: ``t`` tokens, ``d`` model width, ``e`` experts, ``k`` experts per token.

Each token is computed only by the experts it is routed to (no dense compute of all experts; under
``torch.compile`` every expert runs on every token, weighted by a zero gate where not chosen, so that
no shape depends on the routing) and no token is dropped, so a token's output never depends on the
other tokens in the batch:
    y(x) = sum_{i in TopK(x)} g_i(x) * E_i(x),   g = softmax(router(x))  (not renormalized).
"""

from __future__ import annotations

from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import Tensor, nn


class RouterStats(NamedTuple):
    """Routing of the valid tokens, for analysis (detached). Under ``torch.compile`` the rows are every
    token's (the valid ones' would be a shape that depends on the data); ``tokens_per_expert`` always
    counts the valid tokens only."""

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

        compiling = torch.compiler.is_compiling()
        output = (self._dense_dispatch if compiling else self._dispatch)(x, gate.to(x.dtype), index)
        if valid is None:
            valid = torch.ones(x.shape[0], dtype=torch.bool, device=x.device)
        lb_loss, z_loss = self._aux_losses(logits, probs, index, valid)
        counts = (F.one_hot(index, self.num_experts) * valid[:, None, None]).sum(dim=(0, 1))  # [e]
        if compiling:  # every row: the valid ones' would be a shape that depends on the data
            stats = RouterStats(index.detach(), gate.detach(), probs.detach(), counts)
        else:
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

    def _dense_dispatch(self, x: Tensor, gate: Tensor, index: Tensor) -> Tensor:
        """`_dispatch`'s result with shapes that do not depend on the routing, for ``torch.compile``: every
        expert on every token, weighted by its gate (zero where not chosen): `_dispatch`'s output up to float
        rounding (an expert's matmul sees all tokens, not its own). It costs ``e / k`` times the experts'
        FLOPs (FVLMoE's are ~1% of a host's), where `_dispatch`'s per-expert token counts would make a
        compiled graph specialize on the routing and recompile for each new split of the tokens."""
        weights = torch.zeros(x.shape[0], self.num_experts, dtype=gate.dtype, device=x.device)
        weights = weights.scatter_add(1, index, gate)  # [t, e]
        return sum(weights[:, e, None] * expert(x) for e, expert in enumerate(self.experts))

    def _aux_losses(self, logits: Tensor, probs: Tensor, index: Tensor, valid: Tensor) -> tuple[Tensor, Tensor]:
        """Switch's load-balancing and ST-MoE's z losses over the ``valid`` [t] tokens, as masked means
        (static shapes, so they compile into the graph); zero if no token is valid."""
        weight = valid.to(probs.dtype)  # [t]
        count = weight.sum().clamp_min(1.0)
        zero = logits.new_zeros(())
        lb_loss = zero
        if self.load_balance_coef > 0:
            routed = F.one_hot(index, self.num_experts).to(probs.dtype).sum(dim=1)  # [t, e]
            fraction = (routed * weight[:, None]).sum(dim=0) / count / self.top_k
            mean_probs = (probs * weight[:, None]).sum(dim=0) / count
            lb_loss = self.load_balance_coef * self.num_experts * (fraction * mean_probs).sum()
        z_loss = zero
        if self.router_z_loss_coef > 0:
            z_loss = self.router_z_loss_coef * (torch.logsumexp(logits, dim=-1).square() * weight).sum() / count
        return lb_loss, z_loss
