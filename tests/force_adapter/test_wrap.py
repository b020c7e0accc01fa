"""wrap_policy / unwrap_policy on the toy host: no framework, only the core's contract."""

import pytest
import torch
from torch import nn

from force_adapter import ConfigError, ForceAdapterConfig, register_host, unwrap_policy, wrap_policy
from force_adapter.testing import ToyHost, ToyPolicy, toy_batch

register_host(ToyHost())


def toy(seed: int = 0) -> ToyPolicy:
    torch.manual_seed(seed)
    return ToyPolicy()


def test_a_fresh_wrap_equals_the_base_and_a_trained_one_reads_the_force():
    base, wrapped = toy(), wrap_policy(toy())
    batch = toy_batch()
    assert torch.equal(wrapped(batch), base(batch)) and isinstance(wrapped, ToyPolicy)
    active = wrap_policy(toy(), ForceAdapterConfig(zero_init_output=False))
    flipped = {**batch, "observation.force": -batch["observation.force"]}
    assert not torch.allclose(active(batch), active(flipped))
    assert torch.equal(base(batch), base(flipped))


def test_the_config_is_resolved_against_the_policy():
    wrapped = wrap_policy(toy())
    assert (wrapped.force_adapter_config.vlm_width, wrapped.force_adapter_config.expert_width) == (16, 8)
    assert wrapped.force_adapter_config.horizon == 3
    with pytest.raises(ConfigError, match="horizon=5 disagrees with the host policy, which has horizon=3"):
        wrap_policy(toy(), ForceAdapterConfig(horizon=5))


def test_unwrap_restores_the_class_and_every_parameter():
    policy = toy()
    before = {k: v.clone() for k, v in policy.state_dict().items()}
    wrapped = wrap_policy(policy, ForceAdapterConfig(zero_init_output=False))
    assert any(k.startswith("force_adapter.") for k in wrapped.state_dict())
    restored = unwrap_policy(wrapped)
    assert restored is policy and type(restored) is ToyPolicy and not hasattr(restored, "force_adapter_config")
    after = restored.state_dict()
    assert after.keys() == before.keys() and all(torch.equal(after[k], before[k]) for k in before)


def test_bad_requests_are_refused_with_what_to_do():
    wrapped = wrap_policy(toy())
    with pytest.raises(ValueError, match="is already wrapped with a force adapter; unwrap_policy it first"):
        wrap_policy(wrapped)
    with pytest.raises(ValueError, match="is not wrapped with a force adapter; nothing to unwrap"):
        unwrap_policy(toy())
    with pytest.raises(
        TypeError, match=r"unsupported policy class torch.nn.modules.linear.Linear; registered hosts: \["
    ):
        wrap_policy(nn.Linear(2, 2))
    with pytest.raises(ValueError, match=r"the toy host supports fusion in \['fvlmoe'\], got 'none'"):
        wrap_policy(toy(), ForceAdapterConfig(fusion="none"))
    batch = toy_batch()
    del batch["observation.force"]
    with pytest.raises(KeyError, match="batch has no force key 'observation.force'"):
        wrapped(batch)
