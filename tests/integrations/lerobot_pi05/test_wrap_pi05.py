"""What is specific to the pi05 host: adaRMS time, no state in the model, state_concat only in pi05_force."""

import pytest
import torch
from lerobot.configs.types import FeatureType, PolicyFeature
from lerobot_policy_pi05_force.configuration_pi05_force import PI05ForceConfig
from lerobot_policy_pi05_force.modeling_pi05_force import PI05ForcePolicy
from lerobot_policy_pi05_force.sized_pi05 import SizedPI05Policy
from lerobot_policy_pi05_force.testing import tiny_config

from force_adapter import ConfigError, ForceAdapterConfig, wrap_policy
from force_adapter_lerobot.testing import tiny_batch, tiny_settings

ACTIVE = ForceAdapterConfig(zero_init_output=False, num_experts=2)


def seeded(fn, seed: int = 1):
    torch.manual_seed(seed)
    return fn()


def test_gradient_checkpointing_gives_the_same_loss_and_gradients():
    batch = tiny_batch()
    plain = wrap_policy(seeded(lambda: SizedPI05Policy(tiny_config()), 0), ACTIVE)
    checkpointed = wrap_policy(seeded(lambda: SizedPI05Policy(tiny_config(gradient_checkpointing=True)), 0), ACTIVE)
    assert checkpointed.model.gradient_checkpointing_enabled
    losses = [seeded(lambda p=p: p.forward(batch))[0] for p in (plain, checkpointed)]
    assert torch.equal(losses[0], losses[1])
    for loss in losses:
        loss.backward()
    for (name, a), (_, b) in zip(plain.named_parameters(), checkpointed.named_parameters(), strict=True):
        if a.grad is not None:
            torch.testing.assert_close(b.grad, a.grad, rtol=1e-5, atol=1e-7, msg=name)


def test_the_time_conditions_the_experts_norms_and_the_force_reaches_the_actions():
    policy = wrap_policy(seeded(lambda: SizedPI05Policy(tiny_config()), 0), ACTIVE)
    with torch.no_grad():  # adaRMS starts as the identity (zero dense weights): make it matter
        for layer in policy.model.paligemma_with_expert.gemma_expert.model.layers:
            layer.input_layernorm.dense.weight.normal_(std=0.1)
    batch = tiny_batch()
    policy.eval()
    chunk = seeded(lambda: policy.predict_action_chunk(batch))
    pushed = {**batch, "observation.force": batch["observation.force"] + 1.0}
    assert not torch.allclose(seeded(lambda: policy.predict_action_chunk(pushed)), chunk)
    assert torch.equal(seeded(lambda: policy.predict_action_chunk(batch)), chunk)


def test_state_concat_is_refused_on_a_plain_pi05_and_taken_by_pi05_force():
    with pytest.raises(ConfigError, match="pi05 reads its state only as prompt text .* use the pi05_force type"):
        wrap_policy(SizedPI05Policy(tiny_config()), ForceAdapterConfig(fusion="state_concat"))
    settings = tiny_settings()
    settings["input_features"]["observation.force"] = PolicyFeature(FeatureType.ENV, (6,))
    config = PI05ForceConfig.tiny(**settings, force_adapter=ForceAdapterConfig(fusion="state_concat"))
    policy = PI05ForcePolicy(config)
    assert not hasattr(policy.model, "force_adapter")  # the force goes into the prompt, by the processors
    assert torch.isfinite(seeded(lambda: policy.forward(tiny_batch()))[0])


@pytest.mark.parametrize("memory", ["use_visual_memory", "use_proprioceptive_memory"])
def test_pi05s_memory_is_refused_naming_the_option(memory):
    """The split pass embeds the current frame only; pi05's memory would be dropped without a word."""
    with pytest.raises(ConfigError, match=rf"does not support pi05's memory \({memory}=True\)"):
        wrap_policy(SizedPI05Policy(tiny_config(**{memory: True})), ACTIVE)
    settings = tiny_settings() | {memory: True}
    settings["input_features"]["observation.force"] = PolicyFeature(FeatureType.ENV, (6,))
    with pytest.raises(ConfigError, match=rf"\({memory}=True\)"):
        PI05ForceConfig.tiny(**settings)
