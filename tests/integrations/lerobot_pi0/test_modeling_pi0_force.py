"""`PI0ForceConfig` / `PI0ForcePolicy`: CLI options, feature checks, strict pi0 loading, training RNG."""

import draccus
import pytest
import torch
from lerobot.configs.types import FeatureType, NormalizationMode, PolicyFeature
from lerobot.policies.factory import get_policy_class
from lerobot_policy_pi0_force.configuration_pi0_force import PI0ForceConfig
from lerobot_policy_pi0_force.modeling_pi0_force import PI0ForcePolicy
from lerobot_policy_pi0_force.sized_pi0 import SizedPI0Policy
from lerobot_policy_pi0_force.testing import tiny_config
from lerobot_policy_pi0_force.testing import tiny_force_config as force_config
from safetensors.torch import load_file, save_file
from tiny_hosts import seeded

from force_adapter import ConfigError, ForceAdapterConfig, wrap_policy


def test_the_type_is_registered_and_every_adapter_option_is_a_cli_flag():
    assert get_policy_class("pi0_force") is PI0ForcePolicy
    config = draccus.parse(
        PI0ForceConfig,
        args=["--force_adapter.num_experts=8", "--force_adapter.fusion=state_concat", "--force_normalization=MIN_MAX"],
    )
    assert config.force_adapter == ForceAdapterConfig(num_experts=8, fusion="state_concat")
    assert config.normalization_mapping["ENV"] is NormalizationMode.MIN_MAX
    with pytest.raises(ConfigError, match="num_experts must be a positive int"):
        PI0ForceConfig(force_adapter=ForceAdapterConfig(num_experts=0))


def test_the_force_feature_is_checked_and_typed_env():
    policy = PI0ForcePolicy(force_config())
    assert policy.config.input_features["observation.force"].type is FeatureType.ENV
    assert policy.config.input_features["observation.state"].type is FeatureType.STATE
    config = force_config()
    del config.input_features["observation.force"]
    with pytest.raises(
        ValueError, match=r"reads the force from 'observation.force', but the input features .*'observation.state'"
    ):
        PI0ForcePolicy(config)
    config = force_config()
    config.input_features["observation.force"] = PolicyFeature(FeatureType.STATE, (3,))
    with pytest.raises(ValueError, match=r"must have shape \(6,\) .*got \(3,\)"):
        PI0ForcePolicy(config)


def test_starting_from_a_pi0_checkpoint_keeps_its_weights_and_actions(make_policy, make_batch, tmp_path):
    pi0 = make_policy(seed=4)
    pi0.save_pretrained(tmp_path)
    policy = PI0ForcePolicy.from_pretrained(tmp_path, config=force_config())
    base = pi0.state_dict()
    state = policy.state_dict()
    assert all(torch.equal(state[k], v) for k, v in base.items())
    assert {k for k in state if k not in base} >= {"model.force_adapter.out_proj.weight", "training_rng.seed"}
    pi0.eval()
    batch = make_batch()
    assert torch.equal(
        seeded(lambda: policy.predict_action_chunk(batch)), seeded(lambda: pi0.predict_action_chunk(batch))
    )


@pytest.mark.parametrize("damage", ["extra", "missing", "partial_adapter"])
def test_a_checkpoint_with_wrong_keys_is_refused(make_policy, tmp_path, damage):
    if damage == "partial_adapter":
        PI0ForcePolicy(force_config()).save_pretrained(tmp_path)
    else:
        make_policy().save_pretrained(tmp_path)
    weights = load_file(tmp_path / "model.safetensors")
    if damage == "extra":
        weights["model.normalize_inputs.mean"] = torch.zeros(3)
    elif damage == "missing":
        del weights["model.state_proj.weight"]
    else:
        del weights["model.force_adapter.moe.router.weight"]
    save_file(weights, tmp_path / "model.safetensors")
    with pytest.raises(KeyError, match="does not match PI0ForcePolicy") as error:
        PI0ForcePolicy.from_pretrained(tmp_path, config=force_config())
    assert {"extra": "normalize_inputs", "missing": "state_proj", "partial_adapter": "moe.router"}[damage] in str(
        error.value
    )


@pytest.mark.parametrize("value", [float("nan"), float("inf")])
def test_a_checkpoint_with_non_finite_weights_is_refused(make_policy, tmp_path, value):
    make_policy().save_pretrained(tmp_path)
    weights = load_file(tmp_path / "model.safetensors")
    weights["model.action_in_proj.weight"][0, 0] = value
    save_file(weights, tmp_path / "model.safetensors")
    with pytest.raises(
        ValueError, match=r"non-finite \(NaN or inf\) values in 1 weights \['model.action_in_proj.weight'\]"
    ):
        PI0ForcePolicy.from_pretrained(tmp_path, config=force_config())


def test_a_checkpoint_of_other_sizes_is_refused(make_policy, tmp_path):
    make_policy().save_pretrained(tmp_path)
    with pytest.raises(RuntimeError, match="size mismatch"):
        PI0ForcePolicy.from_pretrained(tmp_path, config=force_config(expert_width=48, expert_mlp_dim=96))


def test_a_pi0_config_is_not_taken_for_a_pi0_force_one(make_policy, tmp_path):
    make_policy().save_pretrained(tmp_path)
    with pytest.raises(TypeError, match="holds a 'pi0_sized' config; start pi0_force from a pi0 checkpoint"):
        PI0ForcePolicy.from_pretrained(tmp_path)


def test_round_trip_and_equivalence_with_wrap_policy(make_policy, make_batch, tmp_path):
    adapter = ForceAdapterConfig(zero_init_output=False, num_experts=3)
    torch.manual_seed(2)
    policy = PI0ForcePolicy(force_config(force_adapter=adapter))
    policy.save_pretrained(tmp_path)
    loaded = PI0ForcePolicy.from_pretrained(tmp_path)
    assert type(loaded) is PI0ForcePolicy and loaded.config.force_adapter == adapter
    batch = make_batch()
    policy.eval()
    assert torch.equal(
        seeded(lambda: loaded.predict_action_chunk(batch)), seeded(lambda: policy.predict_action_chunk(batch))
    )

    wrapped = wrap_policy(SizedPI0Policy(tiny_config()), adapter)
    wrapped.load_state_dict({k: v for k, v in policy.state_dict().items() if not k.startswith("training_rng.")})
    wrapped.eval()
    assert torch.equal(
        seeded(lambda: wrapped.predict_action_chunk(batch)), seeded(lambda: policy.predict_action_chunk(batch))
    )


def test_training_draws_follow_the_checkpointed_rng_and_leave_the_global_one_alone(make_batch):
    torch.manual_seed(0)
    policy = PI0ForcePolicy(force_config(force_adapter=ForceAdapterConfig(router_jitter=0.1)))
    policy.train()
    batch = make_batch()
    before = torch.random.get_rng_state()
    first = policy(batch)[0].item()
    assert torch.equal(torch.random.get_rng_state(), before)
    assert int(policy.training_rng.step) == 1
    second = policy(batch)[0].item()
    assert first != second  # a new step draws new noise
    policy.training_rng.step.fill_(0)
    torch.manual_seed(123)  # the global RNG does not matter
    assert policy(batch)[0].item() == first


def test_missing_and_lora_checkpoints_are_named_as_such(tmp_path):
    for missing in (tmp_path / "nope", "./outputs/nope", "nope"):
        with pytest.raises(FileNotFoundError, match="does not exist"):
            PI0ForcePolicy.from_pretrained(missing, config=force_config())
    (tmp_path / "lora").mkdir()
    (tmp_path / "lora" / "adapter_config.json").write_text("{}")
    with pytest.raises(FileNotFoundError, match="is a LoRA checkpoint"):
        PI0ForcePolicy.from_pretrained(tmp_path / "lora")
