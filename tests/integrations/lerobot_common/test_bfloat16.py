"""bfloat16 (``--policy.dtype=bfloat16``, LeRobot's own option) on every host, with the adapter.

LeRobot 0.7.1's pi0 and pi05 keep most weights in bf16 and the norms and projections it names in
fp32; its SmolVLA does not read ``dtype`` (it stays fp32). The adapter stays fp32 (it is ~1% of
the FLOPs, and its router's softmax and top-k want the precision); its output is cast to the
embeddings' dtype where it is added.
"""

import draccus
import pytest
import torch
from lerobot.configs import PreTrainedConfig
from lerobot_policy_pi0_force.sized_pi0 import SizedPI0Policy
from lerobot_policy_pi0_force.testing import tiny_config as pi0_config
from lerobot_policy_pi05_force.sized_pi05 import SizedPI05Policy
from lerobot_policy_pi05_force.testing import tiny_config as pi05_config
from lerobot_policy_smolvla_force.sized_smolvla import SizedSmolVLAPolicy
from lerobot_policy_smolvla_force.testing import tiny_config as smolvla_config

from force_adapter import ForceAdapterConfig, wrap_policy
from force_adapter_lerobot.force_aware_policy import ForceAwarePolicy
from force_adapter_lerobot.testing import tiny_batch

HOSTS = {
    "pi0": (pi0_config, SizedPI0Policy, True),
    "pi05": (pi05_config, SizedPI05Policy, True),
    "smolvla": (smolvla_config, SizedSmolVLAPolicy, False),  # LeRobot 0.7.1's SmolVLA does not read dtype
}


def chunk(policy, batch):
    torch.manual_seed(1)
    policy.eval()
    return policy.predict_action_chunk(batch)


@pytest.mark.parametrize("host", sorted(HOSTS))
def test_a_bf16_wrap_equals_its_base_trains_with_finite_gradients_and_keeps_its_dtypes(host, tmp_path):
    make_config, policy_class, casts = HOSTS[host]
    torch.manual_seed(0)
    policy = policy_class(make_config(dtype=torch.bfloat16))
    assert (torch.bfloat16 in {p.dtype for p in policy.parameters()}) is casts
    batch = tiny_batch()
    base = chunk(policy, batch)
    wrap_policy(policy, ForceAdapterConfig())
    assert torch.equal(chunk(policy, batch), base)  # a fresh wrap is its base, in bf16 too
    adapter = {name: p for name, p in policy.named_parameters() if ".force_adapter." in name}
    assert adapter and {p.dtype for p in adapter.values()} == {torch.float32}

    policy.train()
    torch.manual_seed(1)
    loss = policy.forward(batch)[0]
    loss.backward()
    grads = {name: p.grad for name, p in policy.named_parameters() if p.grad is not None}
    assert torch.isfinite(loss) and all(torch.isfinite(g).all() for g in grads.values())
    assert any(name in grads and grads[name].abs().sum() > 0 for name in adapter)  # the adapter learns

    policy.save_pretrained(tmp_path)
    loaded = ForceAwarePolicy.from_pretrained(tmp_path)
    saved, back = policy.state_dict(), loaded.state_dict()
    assert saved.keys() <= back.keys() and all(back[k].dtype == v.dtype for k, v in saved.items())
    assert torch.equal(chunk(loaded, batch), chunk(policy, batch))


@pytest.mark.parametrize("policy_type", ["pi0_force", "pi05_force", "smolvla_force"])
def test_the_command_lines_dtype_reaches_the_config(policy_type):
    config_class = PreTrainedConfig.get_choice_class(policy_type)
    assert draccus.decode(config_class, {"dtype": "bfloat16", "device": "cpu"}).dtype is torch.bfloat16
