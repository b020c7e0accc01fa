"""Fixtures of tiny random pi0 policies and batches (`lerobot_policy_pi0_force.testing`)."""

import pytest
import torch
from lerobot_policy_pi0_force.sized_pi0 import SizedPI0Policy
from lerobot_policy_pi0_force.testing import tiny_config

from force_adapter_lerobot.testing import tiny_batch


@pytest.fixture
def make_policy():
    def make(seed: int = 0, **overrides) -> SizedPI0Policy:
        torch.manual_seed(seed)
        return SizedPI0Policy(tiny_config(**overrides))

    return make


@pytest.fixture
def make_batch():
    return tiny_batch
