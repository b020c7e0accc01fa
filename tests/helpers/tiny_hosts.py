"""The three LeRobot hosts' tiny random base policies, for the shared layer's tests parametrized over hosts."""

import torch
from lerobot_policy_pi0_force.sized_pi0 import SizedPI0Policy
from lerobot_policy_pi0_force.testing import tiny_config as pi0_config
from lerobot_policy_pi05_force.sized_pi05 import SizedPI05Policy
from lerobot_policy_pi05_force.testing import tiny_config as pi05_config
from lerobot_policy_smolvla_force.sized_smolvla import SizedSmolVLAPolicy
from lerobot_policy_smolvla_force.testing import tiny_config as smolvla_config

HOSTS = {"pi0": (SizedPI0Policy, pi0_config), "pi05": (SizedPI05Policy, pi05_config),
         "smolvla": (SizedSmolVLAPolicy, smolvla_config)}  # fmt: skip


def tiny_policy(host: str, seed: int = 0, **overrides) -> torch.nn.Module:
    """A fresh tiny base policy of ``host`` ("pi0", "pi05", "smolvla"), its weights drawn from ``seed``."""
    policy_class, make_config = HOSTS[host]
    torch.manual_seed(seed)
    return policy_class(make_config(**overrides))


def seeded(fn, seed: int = 1):
    """``fn()`` with torch seeded first, so two calls on equal policies draw the same noise."""
    torch.manual_seed(seed)
    return fn()
