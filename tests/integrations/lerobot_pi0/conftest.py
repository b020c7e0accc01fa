"""Tiny random LeRobot pi0 policies and batches (2 layers, 8 heads, 56 px, two camera slots)."""

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot_policy_pi0_force.sized_pi0 import SizedPI0Config, SizedPI0Policy

CHUNK, STATE, ACTION, PROMPT = 6, 5, 4, 10
CAMERAS = ("observation.images.front", "observation.images.wrist")


def tiny_config(**overrides) -> SizedPI0Config:
    features = {cam: PolicyFeature(FeatureType.VISUAL, (3, 56, 56)) for cam in CAMERAS}
    features["observation.state"] = PolicyFeature(FeatureType.STATE, (STATE,))
    settings = {
        "chunk_size": CHUNK,
        "n_action_steps": CHUNK,
        "max_state_dim": 12,
        "max_action_dim": 8,
        "tokenizer_max_length": PROMPT,
        "num_inference_steps": 4,
        "device": "cpu",
        "input_features": features,
        "output_features": {"action": PolicyFeature(FeatureType.ACTION, (ACTION,))},
    }
    return SizedPI0Config.tiny(**{**settings, **overrides})


@pytest.fixture
def make_policy():
    def make(seed: int = 0, **overrides) -> SizedPI0Policy:
        torch.manual_seed(seed)
        return SizedPI0Policy(tiny_config(**overrides))

    return make


@pytest.fixture
def make_batch():
    def make(batch_size: int = 3, seed: int = 0, cameras=CAMERAS) -> dict:
        g = torch.Generator().manual_seed(seed)
        mask = torch.ones(batch_size, PROMPT, dtype=torch.bool)
        mask[0, 6:] = False  # a padded prompt
        batch = {cam: torch.rand(batch_size, 3, 56, 56, generator=g) for cam in cameras}
        batch |= {
            "observation.state": torch.randn(batch_size, STATE, generator=g),
            "observation.force": torch.randn(batch_size, 6, generator=g),
            "observation.language.tokens": torch.randint(0, 1024, (batch_size, PROMPT), generator=g),
            "observation.language.attention_mask": mask,
            "action": torch.randn(batch_size, CHUNK, ACTION, generator=g),
        }
        return batch

    return make


def seeded(fn, seed: int = 1):
    torch.manual_seed(seed)
    return fn()
