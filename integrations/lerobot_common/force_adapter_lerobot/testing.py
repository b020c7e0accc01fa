"""Tiny random LeRobot policies' settings and batches (two 56 px cameras, a [5] state, [6, 4] action
chunks), and a LeRobot host's case for the core's host contract suite. Not imported by the package:
a host's ``testing`` module builds its tiny config from `TINY_SETTINGS` and its case with `lerobot_case`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from torch import Tensor, nn

from force_adapter.testing import HostCase

from .force_aware_policy import ForceAwarePolicy

CHUNK, STATE, ACTION, PROMPT = 6, 5, 4, 10
CAMERAS = ("observation.images.front", "observation.images.wrist")


def tiny_settings() -> dict:
    """Config fields for a tiny policy: features, [6, 4] chunks, a 10-token prompt, 4 denoising steps."""
    features = {cam: PolicyFeature(FeatureType.VISUAL, (3, 56, 56)) for cam in CAMERAS}
    features["observation.state"] = PolicyFeature(FeatureType.STATE, (STATE,))
    return {
        "chunk_size": CHUNK, "n_action_steps": CHUNK, "max_state_dim": 12, "max_action_dim": 8,
        "tokenizer_max_length": PROMPT, "num_inference_steps": 4, "device": "cpu", "input_features": features,
        "output_features": {"action": PolicyFeature(FeatureType.ACTION, (ACTION,))},
    }  # fmt: skip


def tiny_batch(batch_size: int = 3, seed: int = 0, cameras: tuple[str, ...] = CAMERAS) -> dict[str, Tensor]:
    """A preprocessed training batch for `tiny_settings`: images, state, force, prompt (the first padded), actions."""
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


def tiny_stats() -> dict[str, dict[str, Tensor]]:
    """Dataset statistics for `tiny_settings`' features: the force's (every mode's), the state's and the action's."""
    return {
        "observation.force": {
            "mean": torch.tensor([1.0, 0.0, 1.0, 0.0, 0.0, 0.0]), "std": torch.full((6,), 2.0),
            "min": torch.full((6,), -4.0), "max": torch.full((6,), 4.0),
        },
        "observation.state": {"mean": torch.zeros(STATE), "std": torch.ones(STATE)},
        "action": {"mean": torch.zeros(ACTION), "std": torch.ones(ACTION)},
    }  # fmt: skip


def lerobot_case(name: str, make_config: Callable[[], object], policy_class: type[nn.Module]) -> HostCase:
    """A LeRobot host in the contract suite: a tiny ``policy_class``, its loss and its sampled chunk."""

    def make_policy(seed: int) -> nn.Module:
        torch.manual_seed(seed)
        return policy_class(make_config())

    def loss(policy, batch: dict[str, Tensor]) -> Tensor:
        torch.manual_seed(1)  # the flow-matching noise and time
        return policy.forward(batch)[0]

    def actions(policy, batch: dict[str, Tensor]) -> Tensor:
        torch.manual_seed(1)  # the initial noise
        policy.eval()
        return policy.predict_action_chunk(batch)

    def save(policy, path: Path) -> None:
        policy.save_pretrained(path)

    def load(path: Path) -> nn.Module:
        return ForceAwarePolicy.from_pretrained(path)

    return HostCase(name, make_policy, tiny_batch, loss, actions, save, load)
