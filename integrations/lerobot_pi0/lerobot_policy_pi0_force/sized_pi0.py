"""pi0 at any width: a `PI0Config` whose model sizes are fields, for tests, simulation and benchmarks.

`SizedPI0Config` is pi0's config with `PaliGemmaSizes`' fields (defaults: the full pi0), and
`SizedPI0Policy` builds the same module tree as `PI0Policy` at those sizes, so state dicts keep
pi0's key names.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig
from lerobot.policies.pi0.configuration_pi0 import PI0Config
from lerobot.policies.pi0.modeling_pi0 import PaliGemmaWithExpertModel, PI0Policy, PI0Pytorch
from torch import nn

from force_adapter_lerobot.paligemma.backbone import PaliGemmaSizes, build_backbone, finish_model
from force_adapter_lerobot.sized import SizedPolicyMixin


@PreTrainedConfig.register_subclass("pi0_sized")
@dataclass
class SizedPI0Config(PaliGemmaSizes, PI0Config):
    """`PI0Config` plus explicit model sizes (defaults reproduce gemma_2b + gemma_300m + SigLIP-so400m)."""


class SizedPaliGemmaWithExpert(PaliGemmaWithExpertModel):
    """pi0's `PaliGemmaWithExpertModel` built from `SizedPI0Config` sizes instead of fixed variants."""

    def __init__(self, config: SizedPI0Config) -> None:
        nn.Module.__init__(self)
        build_backbone(self, config, expert_adarms=False)


class SizedPI0Pytorch(PI0Pytorch):
    """`PI0Pytorch` with the sized backbone; the rest of pi0 is unchanged."""

    def __init__(self, config: SizedPI0Config, rtc_processor=None) -> None:
        nn.Module.__init__(self)
        self.config = config
        self.rtc_processor = rtc_processor
        self.paligemma_with_expert = SizedPaliGemmaWithExpert(config)
        self.action_in_proj = nn.Linear(config.max_action_dim, config.expert_width)
        self.action_out_proj = nn.Linear(config.expert_width, config.max_action_dim)
        self.state_proj = nn.Linear(config.max_state_dim, config.expert_width)
        self.action_time_mlp_in = nn.Linear(2 * config.expert_width, config.expert_width)
        self.action_time_mlp_out = nn.Linear(config.expert_width, config.expert_width)
        finish_model(self, config)


class SizedPI0Policy(SizedPolicyMixin, PI0Policy):
    """`PI0Policy` whose model is built from the sizes in `SizedPI0Config`."""

    config_class = SizedPI0Config
    name = "pi0_sized"
    sized_model_class = SizedPI0Pytorch
    force_loader = "lerobot_policy_pi0_force.force_aware.ForceAwarePI0Policy"
