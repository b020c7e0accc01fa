"""`SmolVLAForceConfig`, registered as ``smolvla_force``: SmolVLA at any size plus a force adapter.

The adapter's fields and the force's ENV typing are `ForceConfigMixin`'s; the model sizes are
`SizedSmolVLAConfig`'s (defaults: SmolVLM2-500M's, so ``--policy.pretrained_path`` can point at a
SmolVLA checkpoint). The prompt's tokenizer defaults to SmolVLA's VLM's.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig
from torch import nn

from force_adapter_lerobot.configuration import ForceConfigMixin

from .sized_smolvla import SizedSmolVLAConfig, model_sizes

SMOLVLM_TOKENIZER = "HuggingFaceTB/SmolVLM2-500M-Video-Instruct"  # what SmolVLA's own processor uses


@PreTrainedConfig.register_subclass("smolvla_force")
@dataclass
class SmolVLAForceConfig(ForceConfigMixin, SizedSmolVLAConfig):
    """SmolVLA (`SizedSmolVLAConfig`) with ForceVLA's force adapter."""

    tokenizer: str = SMOLVLM_TOKENIZER

    @staticmethod
    def model_sizes(model: nn.Module) -> dict[str, int]:
        return model_sizes(model)
