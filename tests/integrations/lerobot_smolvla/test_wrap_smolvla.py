"""What is specific to the SmolVLA host: the force's time axis, select_action's own path, state_concat."""

import pytest
import torch
from lerobot_policy_smolvla_force.sized_smolvla import SizedSmolVLAConfig, SizedSmolVLAPolicy
from lerobot_policy_smolvla_force.testing import tiny_config

from force_adapter import ConfigError, ForceAdapterConfig, wrap_policy
from force_adapter_lerobot.testing import tiny_batch

ACTIVE = ForceAdapterConfig(zero_init_output=False, num_experts=2)


def seeded(fn, seed: int = 1):
    torch.manual_seed(seed)
    return fn()


def make(config: ForceAdapterConfig = ACTIVE) -> SizedSmolVLAPolicy:
    return wrap_policy(seeded(lambda: SizedSmolVLAPolicy(tiny_config()), 0), config)


def test_a_training_batch_with_a_time_axis_gives_the_loss_of_the_flat_one():
    policy, batch = make(), tiny_batch()
    with_axis = {**batch, "observation.force": batch["observation.force"][:, None],
                 "observation.state": batch["observation.state"][:, None]}  # fmt: skip
    assert torch.equal(seeded(lambda: policy.forward(with_axis))[0], seeded(lambda: policy.forward(batch))[0])


def test_select_action_reads_the_force_as_predict_action_chunk_does():
    policy, batch = make(), tiny_batch()
    policy.eval()
    chunk = seeded(lambda: policy.predict_action_chunk(batch))
    policy.reset()
    first = seeded(lambda: policy.select_action(batch))
    assert torch.equal(first, chunk[:, 0])
    policy.reset()
    pushed = {**batch, "observation.force": batch["observation.force"] + 1.0}
    assert not torch.allclose(seeded(lambda: policy.select_action(pushed)), first)


def test_state_concat_appends_the_force_to_the_state_before_its_projection():
    policy, batch = make(ForceAdapterConfig(fusion="state_concat")), tiny_batch()
    state = policy.prepare_state(batch)
    assert state.shape == (3, 12)
    torch.testing.assert_close(state[:, 5:11], batch["observation.force"])
    assert torch.equal(state[:, :5], batch["observation.state"]) and not state[:, 11:].any()


@pytest.mark.parametrize(
    ("sizes", "message"),
    [({"vlm_width": 64, "vlm_heads": 15, "vlm_kv_heads": 5}, r"vlm_width \(64\) must be a multiple of vlm_heads \(15\)"),
     ({"vision_width": 32, "vision_heads": 3}, r"vision_width \(32\) must be a multiple of vision_heads \(3\)")],
)  # fmt: skip
def test_widths_that_do_not_split_into_heads_are_refused_at_creation_naming_both_fields(sizes, message):
    """Before, a width of 64 with SmolVLA's 15 heads passed and failed later inside transformers."""
    with pytest.raises(ConfigError, match=message):
        SizedSmolVLAConfig.tiny(**sizes)
