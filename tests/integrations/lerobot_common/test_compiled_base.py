"""A base policy built with ``compile_model=True`` (LeRobot compiles its model's ``sample_actions`` and
``forward`` in the constructor, as instance attributes): after `wrap_policy` the force-aware methods are the
ones compiled, so the force reaches the actions; unwrapping compiles the base's again. ``torch.compile`` is
recorded, not run, so the test checks which methods are compiled without inductor's minutes."""

import pytest
import torch
from tiny_hosts import HOSTS

from force_adapter import ForceAdapterConfig, unwrap_policy, wrap_policy
from force_adapter_lerobot.testing import tiny_batch


@pytest.fixture
def compiled(monkeypatch):
    """``torch.compile`` recorded: (the function it was given, its mode) -> that function, marked."""
    calls = []

    def record(function, mode=None, **kwargs):
        def run(*args, **kwargs):
            return function(*args, **kwargs)

        run.compiled_from, run.mode = function, mode
        calls.append(run)
        return run

    monkeypatch.setattr(torch, "compile", record)
    return calls


@pytest.mark.parametrize("host", sorted(HOSTS))
def test_a_compiled_base_is_compiled_force_aware_after_wrapping_and_its_own_after_unwrapping(host, compiled):
    policy_class, config = HOSTS[host]
    torch.manual_seed(0)
    policy = policy_class(config(compile_model=True, compile_mode="default"))
    model = policy.model
    assert {call.compiled_from.__name__ for call in compiled} == {"sample_actions", "forward"}
    wrap_policy(policy, ForceAdapterConfig(zero_init_output=False, num_experts=2)).eval()
    for name in ("sample_actions", "forward"):
        method = getattr(model, name)
        assert method.compiled_from.__func__ is getattr(type(model), name) and method.mode == "default"
    batch = tiny_batch()
    chunks = []
    for force in (batch["observation.force"], -5 * batch["observation.force"]):
        torch.manual_seed(1)
        chunks.append(policy.predict_action_chunk({**batch, "observation.force": force}))
    assert not torch.allclose(chunks[0], chunks[1])  # the adapter ran: the force moved the actions
    unwrap_policy(policy)
    assert model.sample_actions.compiled_from.__func__ is type(model).sample_actions
    assert not hasattr(model, "force_adapter")
