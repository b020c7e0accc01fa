"""Fixtures of the shared layer's tests: one tiny base policy per host (`tiny_hosts`), and its batches."""

import pytest
from tiny_hosts import HOSTS, tiny_policy

from force_adapter_lerobot.testing import tiny_batch


@pytest.fixture(params=sorted(HOSTS))
def host(request) -> str:
    return request.param


@pytest.fixture
def make_policy(host):
    return lambda seed=0, **overrides: tiny_policy(host, seed, **overrides)


@pytest.fixture
def make_batch():
    return tiny_batch
