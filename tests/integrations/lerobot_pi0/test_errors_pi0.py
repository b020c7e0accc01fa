"""pi0's own refusals: sizes that disagree with the host, and a policy class no host takes (the force's
errors, on every host: `tests/integrations/lerobot_common/test_force_errors.py`)."""

import pytest
from torch import nn

from force_adapter import ConfigError, ForceAdapterConfig, unwrap_policy, wrap_policy


def test_config_that_disagrees_with_the_host(make_policy):
    with pytest.raises(ConfigError, match="vlm_width=128 disagrees with the host policy, which has vlm_width=64"):
        wrap_policy(make_policy(), ForceAdapterConfig(vlm_width=128))
    with pytest.raises(ConfigError, match="horizon=50 disagrees with the host policy, which has horizon=6"):
        wrap_policy(make_policy(), ForceAdapterConfig(horizon=50))
    with pytest.raises(ConfigError, match=r"state_dim \+ force_dim <= max_state_dim, got 5 \+ 6 > 8"):
        wrap_policy(make_policy(max_state_dim=8), ForceAdapterConfig(fusion="state_concat"))


def test_unsupported_policy_class():
    with pytest.raises(
        TypeError, match=r"unsupported policy class torch.nn.modules.linear.Linear; registered hosts: \[.*'lerobot_pi0'"
    ):
        wrap_policy(nn.Linear(2, 2))
    with pytest.raises(TypeError, match="unsupported policy class"):
        unwrap_policy(nn.Linear(2, 2))
