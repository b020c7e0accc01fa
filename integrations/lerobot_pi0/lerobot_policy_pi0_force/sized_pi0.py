"""pi0 at any width: a `PI0Config` whose model sizes are fields, for tests, simulation and benchmarks.

LeRobot's `PI0Config` only knows the variants ``gemma_2b`` / ``gemma_300m`` and hard-codes the
SigLIP tower and its 2048-wide projection. `SizedPI0Config` names every size instead (defaults:
the full pi0) and `SizedPI0Policy` builds the same module tree as `PI0Policy` at those sizes, so
state dicts keep pi0's key names. pi0 hard-codes 8 attention heads, so ``num_heads`` stays 8.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch
from lerobot.configs import PreTrainedConfig
from lerobot.policies.pi0.configuration_pi0 import PI0Config
from lerobot.policies.pi0.modeling_pi0 import PaliGemmaWithExpertModel, PI0Policy, PI0Pytorch
from lerobot.policies.pi_gemma import PaliGemmaForConditionalGenerationWithPiGemma, PiGemmaForCausalLM
from lerobot.policies.pretrained import PreTrainedPolicy
from torch import nn
from transformers import GemmaConfig, PaliGemmaConfig, SiglipVisionConfig

from force_adapter import ConfigError
from force_adapter.config import check_positive_int

from .pretrained_weights import FORCE_CONFIG_FILE

PI0_NUM_HEADS = 8  # hard-coded in LeRobot's joint attention (compute_layer_complete)
TINY_SIZES = {
    "vlm_width": 64, "vlm_mlp_dim": 128, "expert_width": 32, "expert_mlp_dim": 64, "depth": 2, "head_dim": 8,
    "vision_width": 32, "vision_depth": 2, "vision_mlp_dim": 64, "vision_heads": 2, "vocab_size": 1024,
    "image_resolution": (56, 56),
}  # fmt: skip
SIZE_FIELDS = (
    "vlm_width", "vlm_mlp_dim", "expert_width", "expert_mlp_dim", "depth", "head_dim", "num_kv_heads",
    "vision_width", "vision_depth", "vision_mlp_dim", "vision_heads", "vision_patch_size", "vocab_size",
)  # fmt: skip


@PreTrainedConfig.register_subclass("pi0_sized")
@dataclass
class SizedPI0Config(PI0Config):
    """`PI0Config` plus explicit model sizes (defaults reproduce gemma_2b + gemma_300m + SigLIP-so400m)."""

    vlm_width: int = 2048
    vlm_mlp_dim: int = 16_384
    expert_width: int = 1024
    expert_mlp_dim: int = 4096
    depth: int = 18
    head_dim: int = 256
    num_kv_heads: int = 1
    vision_width: int = 1152
    vision_depth: int = 27
    vision_mlp_dim: int = 4304
    vision_heads: int = 16
    vision_patch_size: int = 14
    vocab_size: int = 257_152

    def __post_init__(self) -> None:
        try:
            super().__post_init__()
        except ValueError as error:  # pi0's own checks: as ConfigError, so that the CLI shows the reason
            raise ConfigError(str(error)) from error
        for name in SIZE_FIELDS:
            check_positive_int(name, getattr(self, name))
        if PI0_NUM_HEADS % self.num_kv_heads:
            raise ConfigError(f"num_kv_heads must divide pi0's {PI0_NUM_HEADS} heads, got {self.num_kv_heads}")
        if self.vision_width % self.vision_heads:
            raise ConfigError(
                f"vision_width ({self.vision_width}) must be divisible by vision_heads ({self.vision_heads})"
            )
        if self.image_resolution[0] % self.vision_patch_size:
            raise ConfigError(
                f"image_resolution {tuple(self.image_resolution)} must be a multiple of vision_patch_size "
                f"({self.vision_patch_size})"
            )

    @classmethod
    def tiny(cls, **overrides) -> SizedPI0Config:
        """A 2-layer pi0 (VLM width 64, expert 32, SigLIP 32, 56 px, vocabulary 1024) for tests and demos."""
        return cls(**{**TINY_SIZES, **overrides})


def model_sizes(model: PI0Pytorch) -> dict[str, int]:
    """The `SizedPI0Config` size fields of a built pi0 model, whatever config built it."""
    vlm = model.paligemma_with_expert.paligemma.config
    text, vision = vlm.text_config, vlm.vision_config
    expert = model.paligemma_with_expert.gemma_expert.config
    return {
        "vlm_width": text.hidden_size, "vlm_mlp_dim": text.intermediate_size, "expert_width": expert.hidden_size,
        "expert_mlp_dim": expert.intermediate_size, "depth": text.num_hidden_layers, "head_dim": text.head_dim,
        "num_kv_heads": text.num_key_value_heads, "vision_width": vision.hidden_size,
        "vision_depth": vision.num_hidden_layers, "vision_mlp_dim": vision.intermediate_size,
        "vision_heads": vision.num_attention_heads, "vision_patch_size": vision.patch_size,
        "vocab_size": text.vocab_size,
    }  # fmt: skip


class SizedPaliGemmaWithExpert(PaliGemmaWithExpertModel):
    """`PaliGemmaWithExpertModel` built from `SizedPI0Config` sizes instead of fixed variants."""

    def __init__(self, config: SizedPI0Config) -> None:
        nn.Module.__init__(self)
        self.freeze_vision_encoder = config.freeze_vision_encoder
        self.train_expert_only = config.train_expert_only
        vision = SiglipVisionConfig(
            hidden_size=config.vision_width,
            intermediate_size=config.vision_mlp_dim,
            num_hidden_layers=config.vision_depth,
            num_attention_heads=config.vision_heads,
            patch_size=config.vision_patch_size,
            image_size=config.image_resolution[0],
            projector_hidden_act="gelu_fast",
            vision_use_head=False,
            dtype="float32",
        )
        text = GemmaConfig(**_gemma_kwargs(config, config.vlm_width, config.vlm_mlp_dim))
        vlm = PaliGemmaConfig(
            vision_config=vision.to_dict(),
            text_config=text.to_dict(),
            projection_dim=config.vlm_width,
            hidden_size=config.vlm_width,
            vocab_size=config.vocab_size,
            image_token_index=config.vocab_size,
        )
        vlm.text_config.use_adarms = False
        vlm.text_config.adarms_cond_dim = None
        expert = GemmaConfig(**_gemma_kwargs(config, config.expert_width, config.expert_mlp_dim))
        expert.use_adarms = False
        expert.adarms_cond_dim = None

        self.paligemma = PaliGemmaForConditionalGenerationWithPiGemma(config=vlm)
        self.gemma_expert = PiGemmaForCausalLM(config=expert)
        self.gemma_expert.model.embed_tokens = None
        self.to_bfloat16_for_selected_params(config.dtype)
        self._set_requires_grad()


def _gemma_kwargs(config: SizedPI0Config, width: int, mlp_dim: int) -> dict:
    return {
        "hidden_size": width,
        "intermediate_size": mlp_dim,
        "num_attention_heads": PI0_NUM_HEADS,
        "num_key_value_heads": config.num_kv_heads,
        "head_dim": config.head_dim,
        "num_hidden_layers": config.depth,
        "vocab_size": config.vocab_size,
        "hidden_activation": "gelu_pytorch_tanh",
        "dtype": "float32",
    }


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
        self.gradient_checkpointing_enabled = False
        if config.compile_model:
            torch.set_float32_matmul_precision("high")
            self.sample_actions = torch.compile(self.sample_actions, mode=config.compile_mode)
            self.forward = torch.compile(self.forward, mode=config.compile_mode)


class SizedPI0Policy(PI0Policy):
    """`PI0Policy` whose model is built from the sizes in `SizedPI0Config`."""

    config_class = SizedPI0Config
    name = "pi0_sized"

    def __init__(self, config: SizedPI0Config, **kwargs) -> None:
        if not isinstance(config, SizedPI0Config):
            raise TypeError(f"SizedPI0Policy needs a SizedPI0Config, got {type(config).__name__}")
        PreTrainedPolicy.__init__(self, config)
        config.validate_features()
        self.config = config
        self.init_rtc_processor()
        self.model = SizedPI0Pytorch(config, rtc_processor=self.rtc_processor)
        if config.gradient_checkpointing:
            self.model.gradient_checkpointing_enable()
        self.model.to(config.device)
        self.reset()

    @classmethod
    def from_pretrained(cls, pretrained_name_or_path: str | Path, **kwargs):
        """LeRobot's loader, refusing a force-aware checkpoint (it would load without its adapter)."""
        if cls is SizedPI0Policy and (Path(str(pretrained_name_or_path)) / FORCE_CONFIG_FILE).is_file():
            raise ValueError(
                f"{pretrained_name_or_path} is a force-aware checkpoint ({FORCE_CONFIG_FILE}); SizedPI0Policy would "
                "load it without its force adapter. Load it with "
                "lerobot_policy_pi0_force.force_aware.ForceAwarePI0Policy.from_pretrained(path)"
            )
        return super().from_pretrained(pretrained_name_or_path, **kwargs)
