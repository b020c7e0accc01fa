"""``fusion='none'``: the pi0 baseline through the same wrapped class, config and processors, force ignored."""

import torch
from lerobot_policy_pi0_force.modeling_pi0_force import PI0ForcePolicy
from lerobot_policy_pi0_force.processor_pi0_force import make_pi0_force_pre_post_processors
from lerobot_policy_pi0_force.sized_pi0 import SizedPI0Policy
from lerobot_policy_pi0_force.testing import tiny_force_config as force_config
from tiny_hosts import seeded

from force_adapter import ForceAdapterConfig, unwrap_policy, wrap_policy

NONE = ForceAdapterConfig(fusion="none")


def test_a_none_policy_ignores_the_force_and_needs_none(make_policy, make_batch):
    policy = wrap_policy(make_policy(), NONE).eval()
    batch = make_batch()
    actions = seeded(lambda: policy.predict_action_chunk(batch))
    flipped = seeded(
        lambda: policy.predict_action_chunk({**batch, "observation.force": -100 * batch["observation.force"]})
    )
    without = {k: v for k, v in batch.items() if k != "observation.force"}
    assert torch.equal(actions, flipped)
    assert torch.equal(actions, seeded(lambda: policy.predict_action_chunk(without)))
    assert seeded(lambda: policy.forward(without))[0].isfinite()


def test_a_none_policy_equals_the_unwrapped_pi0_with_the_same_weights(make_policy, make_batch):
    base, wrapped = make_policy(), wrap_policy(make_policy(), NONE)
    batch = make_batch()
    assert {k: v.shape for k, v in wrapped.state_dict().items()} == {k: v.shape for k, v in base.state_dict().items()}
    for policy in (base, wrapped):
        policy.eval()
    assert seeded(lambda: wrapped.forward(batch))[0].item() == seeded(lambda: base.forward(batch))[0].item()
    assert torch.equal(
        seeded(lambda: wrapped.predict_action_chunk(batch)), seeded(lambda: base.predict_action_chunk(batch))
    )
    assert type(unwrap_policy(wrapped)) is SizedPI0Policy


def test_pi0_force_none_has_no_adapter_and_trains_nothing_extra_under_lora():
    policy = PI0ForcePolicy(force_config(force_adapter=NONE))
    assert not any(k.startswith("model.force_adapter.") for k in policy.state_dict())
    assert policy._get_default_peft_targets()["modules_to_save"] == ["training_rng"]
    reference = PI0ForcePolicy(force_config())
    extra = sum(p.numel() for n, p in reference.named_parameters() if n.startswith("model.force_adapter."))
    assert sum(p.numel() for p in reference.parameters()) - sum(p.numel() for p in policy.parameters()) == extra > 0


def test_a_none_config_needs_no_force_feature_nor_force_statistics():
    config = force_config(force_adapter=NONE)
    config.input_features.pop("observation.force")
    config.validate_features()  # a dataset without the force is fine
    stats = {"observation.state": {"mean": torch.zeros(5), "std": torch.ones(5)},
             "action": {"mean": torch.zeros(4), "std": torch.ones(4)}}  # fmt: skip
    from offline_assets import install_tokenizer

    install_tokenizer()
    make_pi0_force_pre_post_processors(config, stats)  # no force statistics needed
