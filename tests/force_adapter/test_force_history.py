"""A force history: the rolling window a policy keeps, FVLMoE's K force tokens or summary token, the
future-force head, and the options' checks."""

import pytest
import torch

from force_adapter import ConfigError, ForceAdapterConfig, FVLMoE, HostSpec
from force_adapter.force_history import ForceHistory

HOST = HostSpec(vlm_width=16, expert_width=8, horizon=4)


def test_the_first_reading_fills_the_window_and_each_push_shifts_it():
    history = ForceHistory(3)
    one, two, three = (torch.full((2, 6), float(v)) for v in (1, 2, 3))
    assert torch.equal(history.push(one)[:, :, 0], torch.tensor([[1.0, 1, 1]] * 2))
    history.push(two)
    assert torch.equal(history.push(three)[:, :, 0], torch.tensor([[1.0, 2, 3]] * 2))
    history.reset()
    assert torch.equal(history.push(two)[:, :, 0], torch.tensor([[2.0, 2, 2]] * 2))
    with pytest.raises(ValueError, match=r"cannot join a history of \[2, 3, 6\]; reset the policy"):
        history.push(torch.zeros(5, 6))
    with pytest.raises(ValueError, match=r"must be \[B, f\], got \[2, 3, 6\]"):
        history.push(torch.zeros(2, 3, 6))


@pytest.mark.parametrize("tokens", ["each", "summary"])
def test_every_reading_of_the_history_shapes_the_guidance(tokens):
    torch.manual_seed(0)
    config = ForceAdapterConfig(num_heads=2, force_history=3, force_history_tokens=tokens, zero_init_output=False)
    adapter = FVLMoE(config.resolve(HOST))
    vl, valid = torch.randn(2, 5, 16), torch.ones(2, 5, dtype=torch.bool)
    window = torch.randn(2, 3, 6)
    guidance = adapter(vl, valid, window).guidance
    assert guidance.shape == (2, 4, 8)
    older = window.clone()
    older[:, 0] += 1.0  # only the oldest reading changes
    assert not torch.allclose(adapter(vl, valid, older).guidance, guidance)
    with pytest.raises(ValueError, match=r"force_history=3 takes \[b, 3, f\], got \[2, 6\]"):
        adapter(vl, valid, window[:, -1])


def test_a_fresh_history_adapter_guides_with_zeros_and_adds_only_its_own_parameters():
    base = FVLMoE(ForceAdapterConfig(num_heads=2).resolve(HOST))
    each = FVLMoE(ForceAdapterConfig(num_heads=2, force_history=3).resolve(HOST))
    summary = FVLMoE(ForceAdapterConfig(num_heads=2, force_history=3, force_history_tokens="summary").resolve(HOST))
    out = each(torch.randn(2, 5, 16), torch.ones(2, 5, dtype=torch.bool), torch.randn(2, 3, 6))
    assert torch.equal(out.guidance, torch.zeros(2, 4, 8)) and out.future_force is None
    assert set(each.state_dict()) - set(base.state_dict()) == {"history_position"}
    assert summary.state_dict()["force_proj.weight"].shape == (16, 18) and set(summary.state_dict()) == set(
        base.state_dict()
    )


def test_the_future_force_head_predicts_one_reading_per_guidance_token():
    adapter = FVLMoE(ForceAdapterConfig(num_heads=2, future_force_coef=0.5).resolve(HOST))
    out = adapter(torch.randn(2, 5, 16), torch.ones(2, 5, dtype=torch.bool), torch.randn(2, 6))
    assert out.future_force.shape == (2, 4, 6)
    assert torch.equal(out.guidance, torch.zeros(2, 4, 8))  # the head does not change the guidance
    assert {k for k in adapter.state_dict() if "future" in k} == {"future_force_head.weight", "future_force_head.bias"}


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"force_history": 0}, "force_history must be a positive int, got 0"),
        ({"force_history": 2, "fusion": "state_concat"}, "force_history is an option of FVLMoE"),
        ({"future_force_coef": 1.0, "fusion": "linear_before_vlm"}, "future_force_coef is an option of FVLMoE"),
        ({"future_force_coef": -1.0}, "future_force_coef must be >= 0, got -1.0"),
        ({"force_history_tokens": "mean"}, r"force_history_tokens must be one of \['each', 'summary'\]"),
    ],
)
def test_bad_history_and_future_options_are_refused_by_name(options, message):
    with pytest.raises(ConfigError, match=message):
        ForceAdapterConfig(**options)


def test_more_force_tokens_than_guidance_tokens_are_refused_unless_summarized():
    with pytest.raises(ConfigError, match="force_history=5 force tokens do not fit the 4 guidance tokens"):
        ForceAdapterConfig(force_history=5).resolve(HOST)
    assert ForceAdapterConfig(force_history=5, force_history_tokens="summary").resolve(HOST).force_history == 5
