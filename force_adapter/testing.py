"""A toy host: the smallest pi0-shaped policy and its `PolicyHost`, to test the core without a framework.

`ToyPolicy` has pi0's seam in miniature: a "VLM" turns prompt tokens into output tokens [b, n, d],
and an "expert" turns H action tokens [b, H, e] into actions [b, H, a]; `ToyHost` wraps it the way
a real host does (class swap, adapter attached as a submodule, FVLMoE's guidance added to the H
action tokens) so that `wrap_policy`, `unwrap_policy`, the registry and the LoRA helpers can be
checked on it. Not imported by the package: ``from force_adapter.testing import ToyHost``.

`HostCase` is what the host contract suite (``tests/force_adapter/test_host_contract.py``) needs of
a host; every installed host registers one under the ``force_adapter.host_cases`` entry point.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import torch
from torch import Tensor, nn

from .config import ForceAdapterConfig, HostSpec
from .force_input import get_force
from .fusions import fusions_where

ADAPTER_ATTR = "force_adapter"


class ToyPolicy(nn.Module):
    """batch: ``tokens`` [b, n] (ids, 0 = padding), ``noisy_actions`` [b, H, a]; returns actions [b, H, a]."""

    def __init__(
        self, vlm_width: int = 16, expert_width: int = 8, horizon: int = 3, vocab: int = 32, action_dim: int = 2
    ):
        super().__init__()
        self.horizon = horizon
        self.embed = nn.Embedding(vocab, vlm_width)
        self.vlm = nn.Linear(vlm_width, vlm_width)
        self.action_in = nn.Linear(action_dim, expert_width)
        self.context = nn.Linear(vlm_width, expert_width)
        self.expert = nn.Linear(expert_width, expert_width)
        self.action_out = nn.Linear(expert_width, action_dim)

    def forward(self, batch: dict[str, Tensor]) -> Tensor:
        tokens = self.vlm(self.embed(batch["tokens"]))  # [b, n, d]: the "VLM output"
        mask = batch["tokens"] != 0
        context = (tokens * mask[..., None]).sum(1, keepdim=True) / mask.sum(1, keepdim=True)[..., None]
        suffix = self.action_in(batch["noisy_actions"]) + self.context(context)  # [b, H, e]
        suffix = self.action_tokens(suffix, tokens, mask, batch)
        return self.action_out(torch.relu(self.expert(suffix)))

    def action_tokens(self, suffix: Tensor, tokens: Tensor, mask: Tensor, batch: dict[str, Tensor]) -> Tensor:
        """The H action tokens the expert reads: the seam a force adapter hooks into."""
        return suffix


class ForceAwareToyPolicy(ToyPolicy):
    """`ToyPolicy` with FVLMoE's guidance added to its action tokens."""

    force_adapter_config: ForceAdapterConfig
    force_base_class: type[ToyPolicy]

    def action_tokens(self, suffix: Tensor, tokens: Tensor, mask: Tensor, batch: dict[str, Tensor]) -> Tensor:
        cfg = self.force_adapter_config
        force = get_force(batch, cfg.force_key, cfg.force_dim, suffix.shape[0], suffix.device)
        return suffix + getattr(self, ADAPTER_ATTR)(tokens, mask, force).guidance


@cache
def _force_aware(base: type) -> type:
    return type(f"ForceAware{base.__name__}", (ForceAwareToyPolicy, base), {"force_base_class": base})


class ToyHost:
    """`PolicyHost` for `ToyPolicy` (FVLMoE's fusion only)."""

    name = "toy"

    def supports(self, policy: nn.Module) -> bool:
        return isinstance(policy, ToyPolicy)

    def spec(self, policy: ToyPolicy) -> HostSpec:
        return HostSpec(policy.vlm.out_features, policy.expert.in_features, policy.horizon)

    def supported_fusions(self, policy: ToyPolicy) -> tuple[str, ...]:
        return fusions_where(lambda fusion: fusion.has_fvlmoe)

    def is_wrapped(self, policy: ToyPolicy) -> bool:
        return isinstance(policy, ForceAwareToyPolicy)

    def attach(self, policy: ToyPolicy, adapter: nn.Module | None, config: ForceAdapterConfig) -> None:
        if config.fusion not in self.supported_fusions(policy):
            raise ValueError(
                f"the toy host supports fusion in {list(self.supported_fusions(policy))}, got {config.fusion!r}"
            )
        policy.add_module(ADAPTER_ATTR, adapter)
        policy.force_adapter_config = config
        policy.__class__ = _force_aware(type(policy))

    def detach(self, policy: ToyPolicy) -> None:
        delattr(policy, ADAPTER_ATTR)
        del policy.force_adapter_config
        policy.__class__ = policy.force_base_class

    def adapter_config(self, policy: ToyPolicy) -> ForceAdapterConfig:
        return policy.force_adapter_config

    def full_training_modules(self, policy: ToyPolicy) -> list[str]:
        return [ADAPTER_ATTR]

    def default_lora_targets(self, policy: ToyPolicy) -> list[str]:
        return ["vlm", "expert"]


def toy_batch(batch_size: int = 4, seed: int = 0, policy: ToyPolicy | None = None) -> dict[str, Tensor]:
    """Random tokens (the first sample padded), noisy actions and forces for ``policy``'s sizes."""
    policy = policy or ToyPolicy()
    g = torch.Generator().manual_seed(seed)
    tokens = torch.randint(1, policy.embed.num_embeddings, (batch_size, 5), generator=g)
    tokens[0, 3:] = 0
    actions = torch.randn(batch_size, policy.horizon, policy.action_out.out_features, generator=g)
    return {"tokens": tokens, "noisy_actions": actions, "observation.force": torch.randn(batch_size, 6, generator=g)}


@dataclass(frozen=True)
class HostCase:
    """One host's policy for the contract suite: how to build it, feed it and read its outputs.

    ``loss`` and ``actions`` seed torch themselves, so two calls on equal policies give equal tensors.
    ``save``/``load`` (None for a host without checkpoints) write a wrapped policy to a folder and
    read it back as a user would.
    """

    name: str
    make_policy: Callable[[int], nn.Module]  # a fresh base policy from a seed
    make_batch: Callable[[], dict[str, Tensor]]  # a batch with a [b, 6] force under "observation.force"
    loss: Callable[[nn.Module, dict[str, Tensor]], Tensor]  # the training loss
    actions: Callable[[nn.Module, dict[str, Tensor]], Tensor]  # what the policy outputs at inference
    save: Callable[[nn.Module, Path], None] | None = None
    load: Callable[[Path], nn.Module] | None = None


def toy_case() -> HostCase:
    """The toy host in the contract suite."""

    def make_policy(seed: int) -> ToyPolicy:
        torch.manual_seed(seed)
        return ToyPolicy()

    return HostCase("toy", make_policy, toy_batch, lambda policy, batch: policy(batch).pow(2).mean(),
                    lambda policy, batch: policy(batch))  # fmt: skip
