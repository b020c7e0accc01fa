"""Fixtures of tiny random pi0 policies (`tiny_hosts`) and batches."""

import pytest
from tiny_hosts import tiny_policy

from force_adapter_lerobot.testing import tiny_batch


@pytest.fixture
def make_policy():
    return lambda seed=0, **overrides: tiny_policy("pi0", seed, **overrides)


@pytest.fixture
def make_batch():
    return tiny_batch
