"""wrap_policy on LeRobot's pi0, inside its modules: equivalence with a missing camera, the split pass's
gradients, where the guidance enters, gradient checkpointing, the state with the force (what every host
does: `tests/integrations/lerobot_common/test_force_aware.py`)."""

import pytest
import torch
from tiny_hosts import seeded

from force_adapter import ForceAdapterConfig, wrap_policy

NONZERO = ForceAdapterConfig(zero_init_output=False)


def adapter(policy):
    return policy.model.force_adapter


@pytest.mark.parametrize("injection", ["suffix_embeddings", "expert_output"])
def test_freshly_wrapped_policy_equals_the_base_policy(make_policy, make_batch, injection):
    base, wrapped = make_policy(), wrap_policy(make_policy(), ForceAdapterConfig(injection=injection))
    batch = make_batch(cameras=("observation.images.front",))  # the wrist camera is missing: masked
    for policy in (base, wrapped):
        policy.eval()
    base_loss, _ = seeded(lambda: base.forward(batch))
    wrapped_loss, _ = seeded(lambda: wrapped.forward(batch))
    assert wrapped_loss.item() == base_loss.item()
    base_actions = seeded(lambda: base.predict_action_chunk(batch))
    wrapped_actions = seeded(lambda: wrapped.predict_action_chunk(batch))
    assert torch.equal(wrapped_actions, base_actions)


def test_split_pass_gradients_equal_the_joint_pass(make_policy, make_batch):
    """With the adapter contributing zero, the split pass is pi0's joint pass, gradients included."""
    base, wrapped = make_policy(), wrap_policy(make_policy())
    batch = make_batch()
    for policy in (base, wrapped):
        seeded(lambda p=policy: p.forward(batch))[0].backward()
    base_grads = dict(base.named_parameters())
    compared = 0
    for name, param in wrapped.named_parameters():
        if name.startswith("model.force_adapter."):
            continue
        # No gradient and a zero gradient are the same here: e.g. the VLM's last-layer queries only
        # shape the prefix output, which pi0 discards (a zero gradient) and the split pass detaches (none).
        grad, expected = (p.grad if p.grad is not None else torch.zeros_like(p) for p in (param, base_grads[name]))
        torch.testing.assert_close(grad, expected, rtol=1e-4, atol=1e-7, msg=name)
        compared += int(expected.abs().sum() > 0)
    assert compared > 50


def test_gradients_reach_the_adapter_and_the_vlm_through_the_cache(make_policy, make_batch):
    policy = wrap_policy(make_policy())  # zero output projection: the VLM is reached only via keys/values
    seeded(lambda: policy.forward(make_batch()))[0].backward()
    assert adapter(policy).out_proj.weight.grad.abs().sum() > 0
    vlm = policy.model.paligemma_with_expert.paligemma.model.language_model
    assert vlm.layers[-1].self_attn.k_proj.weight.grad.abs().sum() > 0
    assert vlm.layers[-1].self_attn.v_proj.weight.grad.abs().sum() > 0

    policy = wrap_policy(make_policy(), NONZERO)
    seeded(lambda: policy.forward(make_batch()))[0].backward()
    for name, param in adapter(policy).named_parameters():
        if ".experts." in name:
            continue  # an expert gets gradient only if a token was routed to it; checked below
        assert param.grad is not None and param.grad.abs().sum() > 0, name
    used = policy.adapter_output().router.tokens_per_expert.nonzero().flatten().tolist()
    assert used
    for i in used:
        assert adapter(policy).moe.experts[i].fc1.weight.grad.abs().sum() > 0


def test_fvlmoe_runs_once_per_action_chunk(make_policy, make_batch):
    policy = wrap_policy(make_policy(num_inference_steps=10), NONZERO)
    calls = []
    adapter(policy).register_forward_hook(lambda *args: calls.append(1))
    expert_calls = []
    policy.model.paligemma_with_expert.gemma_expert.model.layers[0].register_forward_hook(
        lambda *args: expert_calls.append(1)
    )
    policy.predict_action_chunk(make_batch())
    assert len(calls) == 1 and len(expert_calls) == 10
    policy.reset()
    for _ in range(2 * policy.config.n_action_steps):
        policy.select_action(make_batch(batch_size=1))
    assert len(calls) == 3


def _capture_input(module, store):
    return module.register_forward_hook(lambda m, inputs, output: store.append(inputs[0].detach().clone()))


def test_suffix_embeddings_injection_adds_guidance_to_the_action_tokens(make_policy, make_batch):
    base = make_policy()
    wrapped = wrap_policy(make_policy(), NONZERO)
    batch = make_batch()
    seen_base, seen_wrapped = [], []
    _capture_input(base.model.paligemma_with_expert.gemma_expert.model.layers[0].input_layernorm, seen_base)
    _capture_input(wrapped.model.paligemma_with_expert.gemma_expert.model.layers[0].input_layernorm, seen_wrapped)
    seeded(lambda: base.forward(batch))
    seeded(lambda: wrapped.forward(batch))
    guidance = wrapped.adapter_output().guidance
    delta = seen_wrapped[0] - seen_base[0]  # [b, 1 + H, D]
    assert delta[:, 0].abs().max().item() == 0.0  # the state token is untouched
    torch.testing.assert_close(delta[:, 1:], guidance, rtol=1e-5, atol=1e-6)


@pytest.mark.parametrize("injection", ["suffix_embeddings", "expert_output"])
def test_gradient_checkpointing_gives_the_same_loss_and_gradients(make_policy, make_batch, injection):
    config = ForceAdapterConfig(injection=injection, zero_init_output=False)
    plain = wrap_policy(make_policy(), config)
    checkpointed = wrap_policy(make_policy(gradient_checkpointing=True), config)
    assert checkpointed.model.gradient_checkpointing_enabled
    batch = make_batch()
    losses = []
    for policy in (plain, checkpointed):
        policy.train()
        loss, _ = seeded(lambda p=policy: p.forward(batch))
        loss.backward()
        losses.append(loss.item())
    assert losses[0] == pytest.approx(losses[1], rel=1e-6)
    grads = dict(plain.named_parameters())
    for name, param in checkpointed.named_parameters():
        if param.grad is not None:
            torch.testing.assert_close(param.grad, grads[name].grad, rtol=1e-4, atol=1e-6, msg=name)


def test_state_concat_appends_the_force_to_the_state(make_policy, make_batch):
    policy = wrap_policy(make_policy(), ForceAdapterConfig(fusion="state_concat"))
    assert not hasattr(policy.model, "force_adapter")
    batch = make_batch()
    seen = []
    _capture_input(policy.model.state_proj, seen)
    seeded(lambda: policy.forward(batch))
    expected = torch.cat([batch["observation.state"], batch["observation.force"]], -1)
    torch.testing.assert_close(seen[0][:, :11], expected)
    assert seen[0][:, 11:].abs().max().item() == 0.0
    a = seeded(lambda: policy.predict_action_chunk(batch))
    b = seeded(lambda: policy.predict_action_chunk(dict(batch, **{"observation.force": -batch["observation.force"]})))
    assert (a - b).abs().max() > 1e-4


@pytest.mark.parametrize("vlm_gradient", [True, False])
def test_vlm_gradient_controls_the_path_through_the_vlm_output(make_policy, make_batch, vlm_gradient):
    policy = wrap_policy(make_policy(), ForceAdapterConfig(zero_init_output=False, vlm_gradient=vlm_gradient))
    seeded(lambda: policy.forward(make_batch()))[0].backward()
    vlm = policy.model.paligemma_with_expert.paligemma.model.language_model
    final_norm_grad = vlm.norm.weight.grad
    assert (final_norm_grad is not None and final_norm_grad.abs().sum() > 0) == vlm_gradient
    assert vlm.layers[-1].self_attn.k_proj.weight.grad.abs().sum() > 0  # keys/values: trained either way
    assert policy.model.force_adapter.attn.k_proj.weight.grad.abs().sum() > 0
