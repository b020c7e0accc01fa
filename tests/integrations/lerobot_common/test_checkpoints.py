"""save_pretrained / from_pretrained of a wrapped policy of every host: round trips, strict keys, damaged files."""

import json
import re

import pytest
import torch
from safetensors.torch import load_file, save_file
from tiny_hosts import seeded

from force_adapter import ForceAdapterConfig, find_host, wrap_policy
from force_adapter_lerobot.force_aware_policy import ForceAwarePolicy


def test_round_trip_gives_identical_outputs(make_policy, make_batch, tmp_path):
    """FVLMoE, and the force in the state where the host's base policy takes it (every fusion's refusal
    or support: the host contract suite)."""
    supported = find_host(make_policy()).supported_fusions(make_policy())
    for fusion in (f for f in ("fvlmoe", "state_concat") if f in supported):
        config = ForceAdapterConfig(fusion=fusion, injection="expert_output", zero_init_output=False, num_experts=3)
        policy = wrap_policy(make_policy(), config)
        policy.save_pretrained(tmp_path / fusion)
        saved = json.loads((tmp_path / fusion / "force_adapter.json").read_text())
        vlm_width = find_host(policy).spec(policy).vlm_width
        assert saved["fusion"] == fusion and saved["num_experts"] == 3 and saved["vlm_width"] == vlm_width

        loaded = type(policy).from_pretrained(tmp_path / fusion)
        assert type(loaded) is type(policy) and loaded.force_adapter_config == policy.force_adapter_config
        batch = make_batch()
        policy.eval()
        actions = seeded(lambda p=policy, b=batch: p.predict_action_chunk(b))
        assert torch.equal(seeded(lambda p=loaded, b=batch: p.predict_action_chunk(b)), actions)
        assert (
            seeded(lambda p=loaded, b=batch: p.forward(b))[0].item()
            == seeded(lambda p=policy, b=batch: p.forward(b))[0].item()
        )


def test_adapter_weights_are_saved_under_a_stable_prefix(make_policy, tmp_path):
    policy = wrap_policy(make_policy())
    policy.save_pretrained(tmp_path)
    keys = load_file(tmp_path / "model.safetensors").keys()
    adapter_keys = {k for k in keys if "force" in k}
    assert adapter_keys and all(k.startswith("model.force_adapter.") for k in adapter_keys)
    assert "model.force_adapter.out_proj.weight" in adapter_keys


def test_loading_a_checkpoint_with_missing_or_unexpected_keys_fails(make_policy, tmp_path):
    policy = wrap_policy(make_policy())
    policy.save_pretrained(tmp_path)
    weights = load_file(tmp_path / "model.safetensors")
    del weights["model.force_adapter.out_proj.weight"]
    weights["model.extra.weight"] = torch.zeros(1)
    save_file(weights, tmp_path / "model.safetensors")
    with pytest.raises(KeyError) as error:
        type(policy).from_pretrained(tmp_path)
    assert "model.extra.weight" in str(error.value)
    assert "model.force_adapter.out_proj.weight" in str(error.value)


def test_loading_a_base_checkpoint_as_force_aware_fails(make_policy, tmp_path):
    make_policy().save_pretrained(tmp_path)
    wrapped_class = type(wrap_policy(make_policy()))
    with pytest.raises(FileNotFoundError, match="has no force_adapter.json"):
        wrapped_class.from_pretrained(tmp_path)


def test_force_aware_classes_are_not_constructed_directly(make_policy):
    wrapped_class = type(wrap_policy(make_policy()))
    with pytest.raises(TypeError, match="made by force_adapter.wrap_policy"):
        wrapped_class(make_policy().config)
    assert issubclass(wrapped_class, type(make_policy()))


def save_wrapped(base, folder):
    wrap_policy(base, ForceAdapterConfig(zero_init_output=False, num_experts=3)).save_pretrained(folder)
    return folder


@pytest.mark.parametrize(
    ("name", "damage", "message"),
    [("model.safetensors", "empty", "is not a whole safetensors file"),
     ("model.safetensors", "truncated", "is not a whole safetensors file"),
     ("config.json", "empty", "is not valid JSON"), ("force_adapter.json", "empty", "is not valid JSON")],
)  # fmt: skip
def test_a_damaged_checkpoint_file_is_refused_naming_it_and_what_to_do(make_policy, tmp_path, name, damage, message):
    """A save cut off mid-file: before, "header too small" or a bare JSONDecodeError named no file."""
    save_wrapped(make_policy(), tmp_path / "ckpt")
    path = tmp_path / "ckpt" / name
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2] if damage == "truncated" else b"")
    with pytest.raises(ValueError, match=rf"{re.escape(str(path))} {message} .*use an earlier checkpoint"):
        ForceAwarePolicy.from_pretrained(tmp_path / "ckpt")
