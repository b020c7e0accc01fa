"""force_adapter.lora on a wrapped tiny policy of every host: what trains, what is saved, strict reload, merge."""

import pytest
import torch
from safetensors import safe_open
from tiny_hosts import seeded

from force_adapter import ForceAdapterConfig, wrap_policy
from force_adapter.lora import apply_lora, load_lora, lora_config, merge_lora, save_lora

ADAPTER = ForceAdapterConfig(num_experts=3)
# The transformers LoRA reaches by default: pi0's and pi05's VLM and expert; SmolVLA's expert only, as
# SmolVLA trains (its VLM stays frozen by default).
TRANSFORMERS_TRAINED = {"pi0": ("gemma_expert", "language_model"), "pi05": ("gemma_expert", "language_model"),
                        "smolvla": ("lm_expert",)}  # fmt: skip


def train_a_little(model, batch, steps: int = 3) -> None:
    optimizer = torch.optim.AdamW([p for p in model.parameters() if p.requires_grad], lr=1e-2)
    model.train()
    for _ in range(steps):
        loss, _ = model(batch)
        loss.backward()
        optimizer.step()
        optimizer.zero_grad()
    model.eval()


def test_only_lora_and_the_whole_adapter_train(make_policy, host):
    model = apply_lora(wrap_policy(make_policy(), ADAPTER), r=4)
    trainable = {name for name, p in model.named_parameters() if p.requires_grad}
    adapter = {n for n in trainable if ".force_adapter.modules_to_save." in n}
    lora = {n for n in trainable if ".lora_" in n}
    assert trainable == adapter | lora
    assert len(adapter) == len(list(model.base_model.model.model.force_adapter.original_module.parameters()))
    assert all(any(f".{part}." in n for n in lora) for part in TRANSFORMERS_TRAINED[host])
    assert not any("vision" in n or ".force_adapter." in n for n in lora)


def test_the_adapter_stays_trained_when_the_user_lists_other_modules(make_policy):
    policy = wrap_policy(make_policy(), ADAPTER)
    config = lora_config(policy, r=4, modules_to_save=["model.action_out_proj"])
    assert config.modules_to_save == ["model.force_adapter", "model.action_out_proj"]


def test_save_reload_gives_identical_actions_and_merge_matches(make_policy, make_batch, tmp_path):
    batch = make_batch()
    model = apply_lora(wrap_policy(make_policy(seed=0), ADAPTER), r=4)
    train_a_little(model, batch)
    save_lora(model, tmp_path)
    with safe_open(str(tmp_path / "adapter_model.safetensors"), "pt") as saved:
        keys = list(saved.keys())
    assert all(".lora_" in k or ".force_adapter." in k for k in keys)
    adapter_bytes = (tmp_path / "adapter_model.safetensors").stat().st_size
    full_bytes = sum(p.numel() * 4 for p in make_policy().parameters())
    assert adapter_bytes < full_bytes / 4

    reloaded = load_lora(wrap_policy(make_policy(seed=0), ADAPTER), tmp_path)
    expected = seeded(lambda: model.predict_action_chunk(batch))
    assert torch.equal(seeded(lambda: reloaded.predict_action_chunk(batch)), expected)
    merged = merge_lora(reloaded)
    assert not any(".lora_" in name for name, _ in merged.named_parameters())
    torch.testing.assert_close(seeded(lambda: merged.predict_action_chunk(batch)), expected, rtol=1e-4, atol=1e-5)
    assert not torch.equal(
        expected, seeded(lambda: wrap_policy(make_policy(seed=0), ADAPTER).predict_action_chunk(batch))
    )


def test_loading_into_a_policy_without_the_adapter_fails(make_policy, tmp_path):
    save_lora(apply_lora(wrap_policy(make_policy(), ADAPTER), r=4), tmp_path)
    with pytest.raises(ValueError, match="has no force adapter; call force_adapter.wrap_policy"):
        load_lora(make_policy(), tmp_path)


@pytest.mark.parametrize(
    ("change", "message"),
    [({"num_experts": 2}, "num_experts: checkpoint 3, policy 2"), ({"top_k": 2}, "top_k: checkpoint 1, policy 2"),
     ({"injection": "expert_output"}, "injection: checkpoint 'suffix_embeddings', policy 'expert_output'"),
     ({"router_jitter": 0.1}, "router_jitter: checkpoint 0.0, policy 0.1")],
)  # fmt: skip
def test_loading_into_a_differently_configured_adapter_fails(make_policy, tmp_path, change, message):
    save_lora(apply_lora(wrap_policy(make_policy(), ADAPTER), r=4), tmp_path)
    other = ForceAdapterConfig(**{**ADAPTER.to_dict(), **change})
    with pytest.raises(ValueError, match=f"was saved with another force-adapter config \\({message}\\)"):
        load_lora(wrap_policy(make_policy(), other), tmp_path)


def test_lora_on_an_unwrapped_policy_is_refused(make_policy):
    with pytest.raises(ValueError, match="has no force adapter"):
        apply_lora(make_policy(), r=4)
