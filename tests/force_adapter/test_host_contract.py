"""The host contract: what every installed host guarantees, checked on each (PEFT-style, one suite for all).

Claims: a fresh wrap equals the base (loss, actions and every gradient: the split pass is the joint
pass), the force is read, FVLMoE runs once per chunk, unwrap restores, bad requests and inputs are
refused, a checkpoint round-trips strictly, LoRA's default targets exist and LoRA round-trips and
merges, and (host x fusion) every fusion a host declares acts as its row of the fusion table says. The
cases are the toy host's and
every ``force_adapter.host_cases`` entry point (one per installed integration), so a new host is
held to the same claims by installing it.
"""

import re
from importlib.metadata import entry_points

import pytest
import torch
from safetensors.torch import load_file, save_file

from force_adapter import (
    ConfigError,
    ForceAdapterConfig,
    ForceToken,
    FVLMoE,
    find_host,
    register_host,
    unwrap_policy,
    wrap_policy,
)
from force_adapter.fusions import FUSIONS, fusions_where
from force_adapter.lora import apply_lora, load_lora, merge_lora, save_lora
from force_adapter.testing import HostCase, ToyHost, toy_case

register_host(ToyHost())
CASES = {"toy": toy_case} | {point.name: point.load() for point in entry_points(group="force_adapter.host_cases")}
ACTIVE = ForceAdapterConfig(zero_init_output=False, num_experts=2)


def trained_lora(policy):
    """Rank-2 LoRA on ``policy`` with its B matrices drawn (PEFT starts them at zero: LoRA a no-op)."""
    model = apply_lora(policy, r=2)
    with torch.no_grad():
        for name, param in model.named_parameters():
            if "lora_B" in name:
                param.normal_(std=0.1)
    return model


@pytest.fixture(params=sorted(CASES))
def case(request) -> HostCase:
    return CASES[request.param]()


def test_the_installed_integrations_bring_their_cases():
    assert {"lerobot_pi0", "lerobot_pi05", "lerobot_smolvla"} <= set(
        CASES
    )  # installed by the set-up: else the suite shrinks


@pytest.mark.parametrize("injection", ["suffix_embeddings", "expert_output"])
def test_a_fresh_wrap_equals_the_base_exactly(case, injection):
    batch = case.make_batch()
    base, wrapped = case.make_policy(0), wrap_policy(case.make_policy(0), ForceAdapterConfig(injection=injection))
    assert torch.equal(case.loss(wrapped, batch), case.loss(base, batch))
    assert torch.equal(case.actions(wrapped, batch), case.actions(base, batch))
    assert isinstance(wrapped, type(base))  # still an instance of its class: its API is kept


def test_a_fresh_wrap_gives_the_base_gradients(case):
    """With the adapter contributing zero, the wrapped pass (the split pass on a real host) has the
    base pass's gradient on every base parameter."""
    batch = case.make_batch()
    base, wrapped = case.make_policy(0), wrap_policy(case.make_policy(0))
    for policy in (base, wrapped):
        case.loss(policy, batch).backward()
    base_params = dict(base.named_parameters())
    compared = 0
    for name, param in wrapped.named_parameters():
        if ".force_adapter." in f".{name}":
            continue
        # No gradient and a zero gradient are the same here: e.g. the VLM's last-layer queries only
        # shape the prefix output, which the joint pass discards (zero) and the split pass detaches (none).
        grad, expected = (p.grad if p.grad is not None else torch.zeros_like(p) for p in (param, base_params[name]))
        torch.testing.assert_close(grad, expected, rtol=1e-4, atol=1e-7, msg=name)
        compared += int(expected.abs().sum() > 0)
    assert compared >= 4


def test_a_trained_adapter_reads_the_force(case):
    batch = case.make_batch()
    policy = wrap_policy(case.make_policy(0), ACTIVE)
    flipped = {**batch, "observation.force": -batch["observation.force"]}
    assert not torch.allclose(case.actions(policy, batch), case.actions(policy, flipped))


def test_fvlmoe_runs_once_per_action_chunk(case):
    """Not once per denoising step: the guidance is computed with the VLM output and reused."""
    policy = wrap_policy(case.make_policy(0), ACTIVE)
    adapters = [module for module in policy.modules() if isinstance(module, FVLMoE)]
    assert len(adapters) == 1
    calls = []
    handle = adapters[0].register_forward_hook(lambda *_: calls.append(1))
    try:
        case.actions(policy, case.make_batch())
    finally:
        handle.remove()
    assert len(calls) == 1


def test_unwrap_restores_the_class_and_every_parameter(case):
    policy = case.make_policy(0)
    kind, before = type(policy), {k: v.clone() for k, v in policy.state_dict().items()}
    restored = unwrap_policy(wrap_policy(policy, ACTIVE))
    assert restored is policy and type(restored) is kind
    after = restored.state_dict()
    assert after.keys() == before.keys() and all(torch.equal(after[k], before[k]) for k in before)


def test_bad_requests_and_inputs_are_refused_naming_what_is_wrong(case):
    policy = wrap_policy(case.make_policy(0))
    with pytest.raises(ValueError, match="is already wrapped with a force adapter; unwrap_policy it first"):
        wrap_policy(policy)
    with pytest.raises(ValueError, match="is not wrapped with a force adapter; nothing to unwrap"):
        unwrap_policy(case.make_policy(0))
    batch = case.make_batch()
    without = {k: v for k, v in batch.items() if k != "observation.force"}
    with pytest.raises(KeyError, match="batch has no force key 'observation.force'"):
        case.actions(policy, without)
    with pytest.raises(ValueError, match="observation.force"):
        case.actions(policy, {**batch, "observation.force": batch["observation.force"][:, :3]})


def test_lora_round_trips_through_its_checkpoint(case, tmp_path):
    model = trained_lora(wrap_policy(case.make_policy(0), ACTIVE))
    batch = case.make_batch()
    expected = case.actions(model, batch)
    save_lora(model, tmp_path)
    reloaded = load_lora(wrap_policy(case.make_policy(0), ACTIVE), tmp_path)
    # equal weights; PEFT's inference-mode path may round differently (seen: 2e-7 on pi0)
    torch.testing.assert_close(case.actions(reloaded, batch), expected, rtol=1e-5, atol=1e-6)
    assert not torch.allclose(case.actions(wrap_policy(case.make_policy(0), ACTIVE), batch), expected)  # LoRA mattered


def test_lora_default_targets_name_modules_the_policy_has_and_merge_keeps_its_actions(case):
    policy = wrap_policy(case.make_policy(0), ACTIVE)
    targets = find_host(policy).default_lora_targets(policy)
    names = [name for name, _ in policy.named_modules()]
    if isinstance(targets, str):
        matched = [name for name in names if re.fullmatch(targets, name)]
        own = re.search(r"model\\\.\(([\w|]+)\)", targets)  # a LeRobot host's "model\.(a|b|...)" group
        for projection in own.group(1).split("|") if own else ():
            assert f"model.{projection}" in names, f"LoRA default target model.{projection} is not a module"
    else:
        matched = [name for name in names if any(name == t or name.endswith(f".{t}") for t in targets)]
    assert len(matched) >= 2
    model = trained_lora(policy)
    batch = case.make_batch()
    expected = case.actions(model, batch)
    merged = merge_lora(model)
    assert not any(".lora_" in name for name, _ in merged.named_parameters())
    torch.testing.assert_close(case.actions(merged, batch), expected, rtol=1e-5, atol=1e-6)


CHECKPOINT_CASES = sorted(name for name, make in CASES.items() if make().save is not None)


@pytest.mark.parametrize("name", CHECKPOINT_CASES)
def test_a_checkpoint_round_trips_and_a_missing_weight_is_refused(name, tmp_path):
    case = CASES[name]()
    policy = wrap_policy(case.make_policy(0), ACTIVE)
    batch = case.make_batch()
    case.save(policy, tmp_path)
    reloaded = case.load(tmp_path)
    assert torch.equal(case.actions(reloaded, batch), case.actions(policy, batch))
    weights = load_file(tmp_path / "model.safetensors")
    dropped = next(key for key in weights if ".force_adapter." not in key)
    save_file({k: v for k, v in weights.items() if k != dropped}, tmp_path / "model.safetensors")
    with pytest.raises(KeyError, match=rf"1 missing keys \['{re.escape(dropped)}'\]"):
        case.load(tmp_path)


def test_every_real_host_has_checkpoints():
    assert {"lerobot_pi0", "lerobot_pi05", "lerobot_smolvla"} <= set(CHECKPOINT_CASES)


@pytest.mark.parametrize("fusion", fusions_where(lambda f: f.adds_token))
@pytest.mark.parametrize("name", CHECKPOINT_CASES)  # the real hosts (the toy host takes fvlmoe only)
def test_an_ablations_force_token_is_read_once_per_chunk_trained_and_saved(name, fusion, tmp_path):
    case = CASES[name]()
    batch = case.make_batch()
    fresh = wrap_policy(case.make_policy(0), ForceAdapterConfig(fusion=fusion))
    assert (
        not fresh.force_adapter_config.fusion_spec.fresh_equals_base
    )  # as documented: the added token takes attention
    assert not torch.equal(case.actions(fresh, batch), case.actions(case.make_policy(0), batch))
    policy = wrap_policy(case.make_policy(0), ForceAdapterConfig(fusion=fusion, zero_init_output=False, num_experts=2))
    token = policy.model.force_adapter
    assert isinstance(token, ForceToken) and (token.moe is not None) == (fusion == "moe_before_vlm")
    case.loss(policy, batch).backward()
    assert token.proj.weight.grad is not None and token.proj.weight.grad.abs().sum() > 0
    calls = []
    handle = token.register_forward_hook(lambda *_: calls.append(1))
    try:
        actions = case.actions(policy, batch)
    finally:
        handle.remove()
    assert len(calls) == 1  # once per chunk, not per denoising step
    flipped = {**batch, "observation.force": -batch["observation.force"]}
    assert not torch.allclose(actions, case.actions(policy, flipped))
    case.save(policy, tmp_path)
    assert torch.equal(case.actions(case.load(tmp_path), batch), actions)
    base = unwrap_policy(policy)
    assert not hasattr(base.model, "force_adapter") and type(base.model) is type(case.make_policy(0).model)


@pytest.mark.parametrize("fusion", sorted(FUSIONS))
def test_every_fusion_a_host_declares_acts_as_its_table_row_says(case, fusion):
    """Host x fusion: a fusion the host declares wraps, equals the base when fresh exactly when its row
    says so, reads the force exactly when its row says so, trains and unwraps; any other is refused."""
    base, spec = case.make_policy(0), FUSIONS[fusion]
    if fusion not in find_host(base).supported_fusions(base):
        with pytest.raises((ConfigError, ValueError), match=fusion):
            wrap_policy(base, ForceAdapterConfig(fusion=fusion))
        return
    batch = case.make_batch()
    fresh = wrap_policy(case.make_policy(0), ForceAdapterConfig(fusion=fusion))
    equal = torch.equal(case.loss(fresh, batch), case.loss(base, batch))
    assert equal == torch.equal(case.actions(fresh, batch), case.actions(base, batch)) == spec.fresh_equals_base
    active = wrap_policy(case.make_policy(0), ForceAdapterConfig(fusion=fusion, zero_init_output=False, num_experts=2))
    flipped = {**batch, "observation.force": -batch["observation.force"]}
    assert (not torch.equal(case.actions(active, batch), case.actions(active, flipped))) == spec.reads_force
    case.loss(active, batch).backward()
    trained = [name for name, p in active.named_parameters() if p.grad is not None and p.grad.abs().sum() > 0]
    assert trained and type(unwrap_policy(active)) is type(base)
