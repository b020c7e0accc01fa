"""``torch.compile`` of a wrapped policy: the split pass's prefix and suffix passes trace without a graph
break on every host (counted with ``torch._dynamo.explain``), and the compiled policy
(``compile_model=True``, LeRobot's switch) samples the eager policy's actions. The compiled policy runs
with AOTAutograd's eager backend here: the graphs dynamo captures, without inductor's minutes of code
generation on the CPU (that is `benchmarks/latency.py`'s job)."""

import contextlib
import functools

import pytest
import torch
import torch._dynamo
from tiny_hosts import HOSTS

from force_adapter import ForceAdapterConfig, wrap_policy
from force_adapter_lerobot.testing import tiny_batch

TOLERANCE = 1e-5  # compiled against eager actions, absolute: the same graphs, fused differently


def wrapped(host: str, **config):
    policy_class, make_config = HOSTS[host]
    torch.manual_seed(0)
    policy = policy_class(make_config(**config))
    wrap_policy(policy, ForceAdapterConfig(zero_init_output=False))
    return policy.eval()


def sample(policy, batch):
    torch.manual_seed(1)
    return policy.predict_action_chunk(batch)


@pytest.mark.parametrize("host", sorted(HOSTS))
def test_the_prefix_and_suffix_passes_trace_without_a_graph_break(host, monkeypatch):
    policy = wrapped(host)
    model_class = type(policy.model)
    calls = {}

    def recorded(name, function):
        @functools.wraps(function)
        def record(*args, **kwargs):
            calls.setdefault(name, (args, kwargs))
            return function(*args, **kwargs)

        return record

    run_prefix, velocity = model_class._run_prefix, model_class._velocity
    monkeypatch.setattr(model_class, "_run_prefix", recorded("prefix", run_prefix))
    monkeypatch.setattr(model_class, "_velocity", recorded("suffix", velocity))
    sample(policy, tiny_batch())
    with torch.no_grad():
        for name, function in (("prefix", run_prefix), ("suffix", velocity)):
            args, kwargs = calls[name]
            explanation = torch._dynamo.explain(function)(*args, **kwargs)
            assert explanation.graph_break_count == 0, (name, [str(b.reason)[:200] for b in explanation.break_reasons])
            assert explanation.graph_count == 1


def breaks_in_a_chunk(policy) -> set[str]:
    """Where the model's ``sample_actions`` breaks its graph (the innermost source line of each break),
    called as ``predict_action_chunk`` calls it."""
    model, calls = policy.model, []
    sample_actions = type(model).sample_actions

    def record(self, *args, **kwargs):
        calls.append((args, kwargs))
        return sample_actions(self, *args, **kwargs)

    type(model).sample_actions = record
    try:
        sample(policy, tiny_batch())
    finally:
        type(model).sample_actions = sample_actions
    args, kwargs = calls[0]
    with contextlib.ExitStack() as stack:
        if hasattr(model, "force_input"):  # the force the policy hands its model for the call
            stack.enter_context(model.force_input(policy._read_force(tiny_batch())))
        explanation = torch._dynamo.explain(sample_actions.__get__(model))(*args, **kwargs)
    return {f"{b.user_stack[-1].filename}:{b.user_stack[-1].lineno}" for b in explanation.break_reasons}


@pytest.mark.parametrize(("host", "base_breaks"), [("pi0", 0), ("pi05", 0), ("smolvla", 1)])
def test_the_adapter_adds_no_graph_break_to_a_chunk(host, base_breaks):
    """pi0's and pi05's whole chunk is one graph, FVLMoE's routing included (its experts run densely under
    compile); SmolVLA's vision embedding (transformers' SmolVLM) breaks the base's graph by itself."""
    policy_class, make_config = HOSTS[host]
    torch.manual_seed(0)
    base = breaks_in_a_chunk(policy_class(make_config()).eval())
    assert len(base) == base_breaks and all("/transformers/" in site for site in base)
    assert breaks_in_a_chunk(wrapped(host)) == base


@pytest.mark.parametrize("host", sorted(HOSTS))
def test_a_compiled_wrapped_policy_samples_the_eager_ones_actions(host, monkeypatch):
    batch = tiny_batch()
    eager = sample(wrapped(host), batch)
    torch._dynamo.reset()
    monkeypatch.setattr(torch, "compile", functools.partial(torch.compile, backend="aot_eager"))
    policy = wrapped(host, compile_model=True, compile_mode="default")
    assert getattr(policy.model.sample_actions, "_torchdynamo_orig_callable", None) is not None  # compiled
    compiled = sample(policy, batch)
    assert (compiled - eager).abs().max() <= TOLERANCE
    torch._dynamo.reset()
