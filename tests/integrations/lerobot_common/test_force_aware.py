"""What every host's force-aware policy does (pi0, pi05, SmolVLA): the router's losses, the guidance at
the expert's output, unwrapping, and wrapping a policy LeRobot loaded."""

import pytest
import torch
from tiny_hosts import seeded

from force_adapter import ForceAdapterConfig, unwrap_policy, wrap_policy

NONZERO = ForceAdapterConfig(zero_init_output=False)


def _capture_input(module, store):
    return module.register_forward_hook(lambda m, inputs, output: store.append(inputs[0].detach().clone()))


@pytest.mark.parametrize("fusion", ["fvlmoe", "moe_before_vlm"])
def test_auxiliary_losses_are_added_to_the_loss_and_reported(make_policy, make_batch, fusion):
    config = ForceAdapterConfig(
        fusion=fusion, load_balance_coef=0.01, router_z_loss_coef=0.001, zero_init_output=False, num_experts=2
    )
    policy = wrap_policy(make_policy(), config)
    loss, info = seeded(lambda: policy.forward(make_batch()))
    out = policy.adapter_output()
    assert out.load_balance_loss.item() > 0 and out.router_z_loss.item() > 0
    assert loss.item() == pytest.approx(info["action_loss"] + out.aux_loss.item(), rel=1e-6)
    assert info["loss"] == pytest.approx(loss.item())
    assert info["force_adapter/load_balance_loss"] == pytest.approx(out.load_balance_loss.item())
    assert info["force_adapter/router_z_loss"] == pytest.approx(out.router_z_loss.item())
    per_sample, _ = seeded(lambda: policy.forward(make_batch(), reduction="none"))
    assert per_sample.shape == (3,)


def test_expert_output_injection_adds_guidance_before_the_action_projection(make_policy, make_batch):
    base = make_policy()
    wrapped = wrap_policy(make_policy(), ForceAdapterConfig(injection="expert_output", zero_init_output=False))
    batch = make_batch()
    seen_base, seen_wrapped = [], []
    _capture_input(base.model.action_out_proj, seen_base)
    _capture_input(wrapped.model.action_out_proj, seen_wrapped)
    seeded(lambda: base.forward(batch))
    seeded(lambda: wrapped.forward(batch))
    guidance = wrapped.adapter_output().guidance
    torch.testing.assert_close(seen_wrapped[0] - seen_base[0], guidance, rtol=1e-5, atol=1e-6)


def test_unwrap_restores_the_original_policy(make_policy, make_batch):
    policy = make_policy()
    keys = set(policy.state_dict())
    batch = make_batch()
    before = seeded(lambda: policy.predict_action_chunk(batch))
    kind, model_kind = type(policy), type(policy.model)
    wrap_policy(policy, NONZERO)
    assert isinstance(policy, kind) and type(policy) is not kind
    assert {k for k in policy.state_dict() if k not in keys} == {
        k for k in policy.state_dict() if k.startswith("model.force_adapter.")
    }
    assert not torch.equal(seeded(lambda: policy.predict_action_chunk(batch)), before)
    unwrap_policy(policy)
    assert type(policy) is kind and type(policy.model) is model_kind
    assert set(policy.state_dict()) == keys
    assert torch.equal(seeded(lambda: policy.predict_action_chunk(batch)), before)


def test_wraps_a_pretrained_policy_loaded_with_lerobot(make_policy, make_batch, tmp_path):
    trained = make_policy(seed=3)
    trained.save_pretrained(tmp_path)
    pretrained = type(trained).from_pretrained(tmp_path)
    batch = make_batch()
    expected = seeded(lambda: trained.eval().predict_action_chunk(batch))
    wrap_policy(pretrained)
    assert torch.equal(seeded(lambda: pretrained.predict_action_chunk(batch)), expected)
