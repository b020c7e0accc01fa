"""force_adapter.lora on the toy host: what trains, strict save/load with the adapter's config, merge."""

import pytest
import torch

from force_adapter import ForceAdapterConfig, register_host, wrap_policy
from force_adapter.lora import apply_lora, load_lora, merge_lora, save_lora
from force_adapter.testing import ToyHost, ToyPolicy, toy_batch

register_host(ToyHost())
ACTIVE = ForceAdapterConfig(zero_init_output=False, num_experts=2)


def wrapped(seed: int = 0, config: ForceAdapterConfig = ACTIVE) -> ToyPolicy:
    torch.manual_seed(seed)
    return wrap_policy(ToyPolicy(), config)


def test_lora_trains_its_targets_and_the_whole_adapter_only():
    model = apply_lora(wrapped(), r=2)
    trainable = {n for n, p in model.named_parameters() if p.requires_grad}
    assert trainable and all("lora_" in n or ".force_adapter." in n for n in trainable)
    assert any(".vlm.lora_A" in n for n in trainable) and any(".expert.lora_B" in n for n in trainable)
    assert sum(".force_adapter." in n for n in trainable) == sum(1 for _ in wrapped().force_adapter.parameters())


def test_save_load_round_trip_and_merge(tmp_path):
    model = apply_lora(wrapped(), r=2)
    with torch.no_grad():
        for name, param in model.named_parameters():
            if "lora_B" in name:
                param.normal_()
    batch = toy_batch()
    expected = model(batch)
    save_lora(model, tmp_path)
    assert (tmp_path / "force_adapter.json").is_file()
    reloaded = load_lora(wrapped(seed=0), tmp_path)
    assert torch.equal(reloaded(batch), expected)
    torch.testing.assert_close(merge_lora(reloaded)(batch), expected, rtol=1e-4, atol=1e-5)


def test_a_differently_configured_adapter_is_refused(tmp_path):
    save_lora(apply_lora(wrapped(), r=2), tmp_path)
    other = ForceAdapterConfig(**{**ACTIVE.to_dict(), "top_k": 2})
    with pytest.raises(ValueError, match=r"another force-adapter config \(top_k: checkpoint 1, policy 2\)"):
        load_lora(wrapped(config=other), tmp_path)
