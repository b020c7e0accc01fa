"""`PI0ForceConfig`, registered as ``pi0_force``: pi0 at any size plus a force adapter.

The adapter's fields and the force's ENV typing are `ForceConfigMixin`'s; the model sizes are
`SizedPI0Config`'s (defaults: the full pi0, so ``--policy.pretrained_path`` can point at a pi0
checkpoint).
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig
from torch import nn

from force_adapter_lerobot.configuration import ForceConfigMixin
from force_adapter_lerobot.paligemma.backbone import model_sizes

from .sized_pi0 import SizedPI0Config


@PreTrainedConfig.register_subclass("pi0_force")
@dataclass
class PI0ForceConfig(ForceConfigMixin, SizedPI0Config):
    """pi0 (`SizedPI0Config`) with ForceVLA's force adapter."""

    @staticmethod
    def model_sizes(model: nn.Module) -> dict[str, int]:
        return model_sizes(model.paligemma_with_expert)
