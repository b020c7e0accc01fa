"""``flow_samples``: several flow-matching draws per prefix pass, on every host and for any fusion."""

import pytest
import torch

from force_adapter import ConfigError, ForceAdapterConfig, wrap_policy


def recording(model, draws):
    """Record every (noise or time) draw the model makes, in order."""
    for name in ("sample_noise", "sample_time"):
        draw = getattr(model, name)
        setattr(model, name, lambda *args, draw=draw, name=name: draws.append((name, draw(*args))) or draws[-1][1])


def replaying(model, draws):
    """Make the model draw ``draws`` (as `recording` kept them) instead of fresh ones."""
    queues = {name: [value for kind, value in draws if kind == name] for name in ("sample_noise", "sample_time")}
    for name, queue in queues.items():
        setattr(model, name, lambda *args, queue=queue: queue.pop(0))


@pytest.mark.parametrize("fusion", ["fvlmoe", "none"])
def test_the_loss_is_the_mean_of_one_sample_losses_with_the_same_draws(make_policy, make_batch, fusion):
    batch = make_batch()
    several = wrap_policy(make_policy(), ForceAdapterConfig(fusion=fusion, flow_samples=3, zero_init_output=False))
    one = wrap_policy(make_policy(), ForceAdapterConfig(fusion=fusion, flow_samples=1, zero_init_output=False))
    draws, prefix_passes = [], []
    recording(several.model, draws)
    several.model._run_prefix = lambda prefix, run=several.model._run_prefix: prefix_passes.append(1) or run(prefix)
    torch.manual_seed(1)
    loss, _ = several.forward(batch)
    assert len(prefix_passes) == 1 and [kind for kind, _ in draws].count("sample_noise") == 3
    singles = []
    for k in range(3):
        replaying(one.model, draws[2 * k : 2 * k + 2])
        singles.append(one.forward(batch)[0])
    torch.testing.assert_close(loss, torch.stack(singles).mean(), rtol=1e-5, atol=1e-7)
    loss.backward()
    assert all(torch.isfinite(p.grad).all() for p in several.parameters() if p.grad is not None)


def test_one_sample_leaves_a_force_free_policys_model_as_the_base_built_it(make_policy):
    base_model_class = type(make_policy().model)
    assert type(wrap_policy(make_policy(), ForceAdapterConfig(fusion="none")).model) is base_model_class
    assert (
        type(wrap_policy(make_policy(), ForceAdapterConfig(fusion="none", flow_samples=2)).model)
        is not base_model_class
    )


def test_a_count_below_one_is_refused():
    with pytest.raises(ConfigError, match="flow_samples must be a positive int, got 0"):
        ForceAdapterConfig(flow_samples=0)
