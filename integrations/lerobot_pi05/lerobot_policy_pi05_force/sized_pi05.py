"""pi05 at any width: a `PI05Config` whose model sizes are fields, for tests, simulation and benchmarks.

`SizedPI05Config` is pi05's config with `PaliGemmaSizes`' fields (defaults: the full pi05), and
`SizedPI05Policy` builds the same module tree as `PI05Policy` at those sizes (the expert's norms
conditioned on the time, adaRMS), so state dicts keep pi05's key names.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig
from lerobot.policies.pi05.configuration_pi05 import PI05Config
from lerobot.policies.pi05.modeling_pi05 import PaliGemmaWithExpertModel, PI05Policy, PI05Pytorch
from torch import nn

from force_adapter import ConfigError
from force_adapter_lerobot.paligemma.backbone import PaliGemmaSizes, build_backbone, finish_model
from force_adapter_lerobot.sized import SizedPolicyMixin


@PreTrainedConfig.register_subclass("pi05_sized")
@dataclass
class SizedPI05Config(PaliGemmaSizes, PI05Config):
    """`PI05Config` plus explicit model sizes (defaults reproduce gemma_2b + gemma_300m + SigLIP-so400m)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.image_resolution[0] != self.image_resolution[1]:
            raise ConfigError(f"pi05 needs a square image_resolution, got {tuple(self.image_resolution)}")


class SizedPaliGemmaWithExpert(PaliGemmaWithExpertModel):
    """pi05's `PaliGemmaWithExpertModel` built from `SizedPI05Config` sizes instead of fixed variants."""

    def __init__(self, config: SizedPI05Config) -> None:
        nn.Module.__init__(self)
        build_backbone(self, config, expert_adarms=True)


class SizedPI05Pytorch(PI05Pytorch):
    """`PI05Pytorch` with the sized backbone; the rest of pi05 is unchanged."""

    def __init__(self, config: SizedPI05Config, rtc_processor=None) -> None:
        nn.Module.__init__(self)
        self.config = config
        self.rtc_processor = rtc_processor
        self.paligemma_with_expert = SizedPaliGemmaWithExpert(config)
        self.action_in_proj = nn.Linear(config.max_action_dim, config.expert_width)
        self.action_out_proj = nn.Linear(config.expert_width, config.max_action_dim)
        self.time_mlp_in = nn.Linear(config.expert_width, config.expert_width)
        self.time_mlp_out = nn.Linear(config.expert_width, config.expert_width)
        finish_model(self, config)


class SizedPI05Policy(SizedPolicyMixin, PI05Policy):
    """`PI05Policy` whose model is built from the sizes in `SizedPI05Config`."""

    config_class = SizedPI05Config
    name = "pi05_sized"
    sized_model_class = SizedPI05Pytorch
    force_loader = "lerobot_policy_pi05_force.force_aware.ForceAwarePI05Policy"
