"""Tiny random pi0 policies and batches (2 layers, 8 heads, 56 px, two cameras), and the pi0 host's
case for the core's host contract suite. Not imported by the package:
``from lerobot_policy_pi0_force.testing import tiny_config, tiny_batch``.
"""

from __future__ import annotations

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from torch import Tensor

from force_adapter.testing import HostCase

from .sized_pi0 import SizedPI0Config, SizedPI0Policy

CHUNK, STATE, ACTION, PROMPT = 6, 5, 4, 10
CAMERAS = ("observation.images.front", "observation.images.wrist")


def tiny_config(**overrides) -> SizedPI0Config:
    """`SizedPI0Config.tiny` with two 56 px cameras, a [5] state, [6, 4] action chunks, 4 denoising steps."""
    features = {cam: PolicyFeature(FeatureType.VISUAL, (3, 56, 56)) for cam in CAMERAS}
    features["observation.state"] = PolicyFeature(FeatureType.STATE, (STATE,))
    settings = {
        "chunk_size": CHUNK, "n_action_steps": CHUNK, "max_state_dim": 12, "max_action_dim": 8,
        "tokenizer_max_length": PROMPT, "num_inference_steps": 4, "device": "cpu", "input_features": features,
        "output_features": {"action": PolicyFeature(FeatureType.ACTION, (ACTION,))},
    }  # fmt: skip
    return SizedPI0Config.tiny(**{**settings, **overrides})


def tiny_batch(batch_size: int = 3, seed: int = 0, cameras: tuple[str, ...] = CAMERAS) -> dict[str, Tensor]:
    """A preprocessed training batch for `tiny_config`: images, state, force, prompt (the first padded), actions."""
    g = torch.Generator().manual_seed(seed)
    mask = torch.ones(batch_size, PROMPT, dtype=torch.bool)
    mask[0, 6:] = False
    batch = {cam: torch.rand(batch_size, 3, 56, 56, generator=g) for cam in cameras}
    return batch | {
        "observation.state": torch.randn(batch_size, STATE, generator=g),
        "observation.force": torch.randn(batch_size, 6, generator=g),
        "observation.language.tokens": torch.randint(0, 1024, (batch_size, PROMPT), generator=g),
        "observation.language.attention_mask": mask,
        "action": torch.randn(batch_size, CHUNK, ACTION, generator=g),
    }


def pi0_case() -> HostCase:
    """The pi0 host in the contract suite: a tiny `SizedPI0Policy`, its loss and its sampled chunk."""

    def make_policy(seed: int) -> SizedPI0Policy:
        torch.manual_seed(seed)
        return SizedPI0Policy(tiny_config())

    def loss(policy, batch: dict[str, Tensor]) -> Tensor:
        torch.manual_seed(1)  # pi0's noise and time
        return policy.forward(batch)[0]

    def actions(policy, batch: dict[str, Tensor]) -> Tensor:
        torch.manual_seed(1)  # the initial noise
        policy.eval()
        return policy.predict_action_chunk(batch)

    return HostCase("lerobot_pi0", make_policy, tiny_batch, loss, actions)
