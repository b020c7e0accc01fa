"""Bad input to wrapped pi0 policies: each error names the problem, what was expected and what came."""

import pytest
import torch
from torch import nn

from force_adapter import ConfigError, ForceAdapterConfig, unwrap_policy, wrap_policy


@pytest.fixture(params=["fvlmoe", "state_concat"])
def wrapped(request, make_policy):
    return wrap_policy(make_policy(), ForceAdapterConfig(fusion=request.param))


def test_batch_without_the_force_key(wrapped, make_batch):
    batch = make_batch()
    del batch["observation.force"]
    with pytest.raises(
        KeyError, match=r"no force key 'observation.force'; it has keys \['action', 'observation.images"
    ):
        wrapped.forward(batch)
    with pytest.raises(KeyError, match="no force key 'observation.force'"):
        wrapped.predict_action_chunk(batch)


@pytest.mark.parametrize(
    ("force", "error", "message"),
    [
        (torch.randn(3, 3), ValueError, r"must have shape \[3, 6\], got \[3, 3\]"),
        (torch.randn(2, 6), ValueError, r"must have shape \[3, 6\], got \[2, 6\]"),
        (torch.ones(3, 6, dtype=torch.int32), TypeError, r"floating-point tensor, got dtype torch.int32"),
        (torch.full((3, 6), float("nan")), ValueError, r"non-finite values \(NaN or inf\) in samples \[0, 1, 2\]"),
        (torch.randn(3, 6, device="meta"), ValueError, r"is on meta, but the policy is on cpu"),
    ],
)
def test_bad_force_tensors(wrapped, make_batch, force, error, message):
    with pytest.raises(error, match=message):
        wrapped.forward(dict(make_batch(), **{"observation.force": force}))


def test_config_that_disagrees_with_the_host(make_policy):
    with pytest.raises(ConfigError, match="vlm_width=128 disagrees with the host policy, which has vlm_width=64"):
        wrap_policy(make_policy(), ForceAdapterConfig(vlm_width=128))
    with pytest.raises(ConfigError, match="horizon=50 disagrees with the host policy, which has horizon=6"):
        wrap_policy(make_policy(), ForceAdapterConfig(horizon=50))
    with pytest.raises(ConfigError, match=r"state_dim \+ force_dim <= max_state_dim, got 5 \+ 6 > 8"):
        wrap_policy(make_policy(max_state_dim=8), ForceAdapterConfig(fusion="state_concat"))


def test_wrapping_twice_and_unwrapping_an_unwrapped_policy(make_policy):
    policy = wrap_policy(make_policy())
    with pytest.raises(ValueError, match="is already wrapped with a force adapter; unwrap_policy it first"):
        wrap_policy(policy)
    unwrap_policy(policy)
    with pytest.raises(ValueError, match="SizedPI0Policy is not wrapped with a force adapter"):
        unwrap_policy(policy)


def test_unsupported_policy_class():
    with pytest.raises(
        TypeError, match=r"unsupported policy class torch.nn.modules.linear.Linear; registered hosts: \[.*'lerobot_pi0'"
    ):
        wrap_policy(nn.Linear(2, 2))
    with pytest.raises(TypeError, match="unsupported policy class"):
        unwrap_policy(nn.Linear(2, 2))


def test_calling_the_model_without_a_force_reading(make_policy, make_batch):
    policy = wrap_policy(make_policy())
    with pytest.raises(RuntimeError, match="called without a force reading; call the policy"):
        policy.model.sample_actions([], [], None, None, torch.zeros(1, 12))


def test_a_force_so_large_that_actions_overflow_is_refused(make_policy, make_batch):
    policy = wrap_policy(make_policy(), ForceAdapterConfig(zero_init_output=False)).eval()
    batch = make_batch()
    batch["observation.force"] = torch.full((3, 6), 1e25)
    with pytest.raises(ValueError, match=r"predicted actions are not finite; the largest \|force\| value is 1e\+25"):
        policy.predict_action_chunk(batch)
