"""Bad force input to a wrapped policy of every host: each error names the problem, what was expected and what came."""

import pytest
import torch

from force_adapter import ForceAdapterConfig, find_host, unwrap_policy, wrap_policy
from force_adapter.fusions import FUSIONS


def force_readers(policy) -> list[str]:
    """FVLMoE, and the force in the state where the host takes it: the two ways the policy reads the force."""
    supported = find_host(policy).supported_fusions(policy)
    return [name for name in ("fvlmoe", "state_concat") if name in supported and FUSIONS[name].reads_force]


def test_a_batch_without_the_force_key_is_refused_listing_its_keys(make_policy, make_batch):
    for fusion in force_readers(make_policy()):
        wrapped = wrap_policy(make_policy(), ForceAdapterConfig(fusion=fusion))
        batch = make_batch()
        del batch["observation.force"]
        with pytest.raises(KeyError, match=r"no force key 'observation.force'; it has keys \['action', 'observation"):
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
def test_bad_force_tensors_are_refused(make_policy, make_batch, force, error, message):
    for fusion in force_readers(make_policy()):
        wrapped = wrap_policy(make_policy(), ForceAdapterConfig(fusion=fusion))
        with pytest.raises(error, match=message):
            wrapped.forward(dict(make_batch(), **{"observation.force": force}))


def test_wrapping_twice_and_unwrapping_an_unwrapped_policy_are_refused(make_policy):
    policy = wrap_policy(make_policy())
    with pytest.raises(ValueError, match="is already wrapped with a force adapter; unwrap_policy it first"):
        wrap_policy(policy)
    unwrap_policy(policy)
    with pytest.raises(ValueError, match=f"{type(policy).__name__} is not wrapped with a force adapter"):
        unwrap_policy(policy)


def test_the_model_called_without_a_force_reading_says_to_call_the_policy(make_policy):
    policy = wrap_policy(make_policy())
    with pytest.raises(RuntimeError, match="called without a force reading; call the policy"):
        policy.model._prefix_pass(())


def test_a_force_so_large_that_actions_overflow_is_refused(make_policy, make_batch):
    policy = wrap_policy(make_policy(), ForceAdapterConfig(zero_init_output=False)).eval()
    batch = make_batch()
    batch["observation.force"] = torch.full((3, 6), 1e25)
    with pytest.raises(ValueError, match=r"predicted actions are not finite; the largest \|force\| value is 1e\+25"):
        policy.predict_action_chunk(batch)
