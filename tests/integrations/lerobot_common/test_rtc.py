"""Real-time chunking (RTC) through the split pass, on every LeRobot host: a fresh wrap still equals
the base with RTC's guidance on, and a trained adapter's force still reaches the guided chunk."""

import pytest
import torch
from lerobot.policies.rtc.configuration_rtc import RTCConfig
from tiny_hosts import HOSTS, tiny_policy

from force_adapter import ForceAdapterConfig, wrap_policy
from force_adapter_lerobot.testing import CHUNK, tiny_batch


def make(host: str) -> torch.nn.Module:
    policy_class, config = HOSTS[host]
    torch.manual_seed(0)
    policy = policy_class(config(rtc_config=RTCConfig(execution_horizon=3)))
    assert policy.supports_rtc() and policy._rtc_enabled()
    return policy.eval()


def guided_chunk(policy, batch) -> torch.Tensor:
    left_over = torch.linspace(-1, 1, 3 * CHUNK * 8).reshape(3, CHUNK, 8)  # the previous chunk, padded width
    torch.manual_seed(1)
    return policy.predict_action_chunk(batch, inference_delay=2, prev_chunk_left_over=left_over, execution_horizon=3)


@pytest.mark.parametrize("host", sorted(HOSTS))
def test_rtc_guided_chunks_of_a_fresh_wrap_equal_the_base_and_read_the_force(host):
    batch = tiny_batch()
    base = guided_chunk(make(host), batch)
    torch.manual_seed(1)
    assert not torch.allclose(make(host).predict_action_chunk(batch), base)  # the guidance did act
    assert torch.equal(guided_chunk(wrap_policy(make(host)), batch), base)
    active = wrap_policy(make(host), ForceAdapterConfig(zero_init_output=False, num_experts=2))
    pushed = {**batch, "observation.force": batch["observation.force"] + 1.0}
    assert not torch.allclose(guided_chunk(active, batch), guided_chunk(active, pushed))


def trained_rtc_pi05(**overrides) -> torch.nn.Module:
    return tiny_policy("pi05", rtc_training_max_delay=2, **overrides)


def test_pi05s_training_time_rtc_loss_of_a_fresh_wrap_equals_the_base():
    """LeRobot 0.7's clean action prefix in training: the wrap's loss keeps the prefix out as the base's does."""
    batch = tiny_batch()
    base, wrapped, plain = trained_rtc_pi05(), wrap_policy(trained_rtc_pi05()), trained_rtc_pi05()
    plain.config.rtc_training_max_delay = 0  # the same weights, no clean prefix
    losses = []
    for policy in (base, wrapped, plain):
        torch.manual_seed(1)
        losses.append(policy.forward(batch)[0])
    assert torch.equal(losses[1], losses[0]) and not torch.equal(losses[2], losses[0])


def test_pi05s_trained_rtc_chunks_of_a_fresh_wrap_equal_the_base_and_keep_the_previous_prefix():
    def chunk(policy):
        left_over = torch.linspace(-1, 1, 3 * CHUNK * 8).reshape(3, CHUNK, 8)
        torch.manual_seed(1)
        actions = policy.eval().predict_action_chunk(
            tiny_batch(), inference_delay=2, prev_chunk_left_over=left_over, execution_horizon=3
        )
        return actions, left_over

    trained = RTCConfig(execution_horizon=3, mode="trained")
    base, left_over = chunk(trained_rtc_pi05(rtc_config=trained))
    assert torch.equal(base[:, :2], left_over[:, :2, : base.shape[2]])  # the delay's actions are the previous ones
    assert torch.equal(chunk(wrap_policy(trained_rtc_pi05(rtc_config=trained)))[0], base)
