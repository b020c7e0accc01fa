"""pi0's and pi05's PaliGemma-with-expert backbone: its sizes as fields, built at any width, and its
attention modules' names.

LeRobot's pi0 and pi05 configs only know the variants ``gemma_2b`` / ``gemma_300m`` and hard-code
the SigLIP tower and its 2048-wide projection. `PaliGemmaSizes` names every size instead (defaults:
the full model), and `build_backbone` builds the same module tree at those sizes, so state dicts
keep LeRobot's key names. Both hard-code 8 attention heads, so ``num_heads`` stays 8.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.policies.pi_gemma import PaliGemmaForConditionalGenerationWithPiGemma, PiGemmaForCausalLM
from torch import nn
from transformers import GemmaConfig, PaliGemmaConfig, SiglipVisionConfig

from force_adapter import ConfigError, HostSpec
from force_adapter.config import check_positive_int

from ..compiled import compile_methods

NUM_HEADS = 8  # hard-coded in LeRobot's joint attention (compute_layer_complete)
# Both Gemmas' attention projections: the LoRA default targets inside the backbone.
GEMMA_ATTENTION = r".*\.(paligemma\.model\.language_model|gemma_expert\.model)\.layers\.\d+\.self_attn\.[qkvo]_proj"
TINY_SIZES = {
    "vlm_width": 64, "vlm_mlp_dim": 128, "expert_width": 32, "expert_mlp_dim": 64, "depth": 2, "head_dim": 8,
    "vision_width": 32, "vision_depth": 2, "vision_mlp_dim": 64, "vision_heads": 2, "vocab_size": 1024,
    "image_resolution": (56, 56),
}  # fmt: skip
SIZE_FIELDS = (
    "vlm_width", "vlm_mlp_dim", "expert_width", "expert_mlp_dim", "depth", "head_dim", "num_kv_heads",
    "vision_width", "vision_depth", "vision_mlp_dim", "vision_heads", "vision_patch_size", "vocab_size",
)  # fmt: skip


@dataclass
class PaliGemmaSizes:
    """Model sizes as config fields (defaults: gemma_2b + gemma_300m + SigLIP-so400m); placed before
    the base config (``PI0Config``, ``PI05Config``) in the bases, whose own checks it re-raises as
    `ConfigError` so that the command line shows their reason."""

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
        except ValueError as error:
            raise ConfigError(str(error)) from error
        for name in SIZE_FIELDS:
            check_positive_int(name, getattr(self, name))
        if NUM_HEADS % self.num_kv_heads:
            raise ConfigError(f"num_kv_heads must divide the {NUM_HEADS} attention heads, got {self.num_kv_heads}")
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
    def tiny(cls, **overrides):
        """A 2-layer model (VLM width 64, expert 32, SigLIP 32, 56 px, vocabulary 1024) for tests and demos."""
        return cls(**{**TINY_SIZES, **overrides})


def model_sizes(backbone: nn.Module) -> dict[str, int]:
    """The `PaliGemmaSizes` fields of a built ``paligemma_with_expert``, whatever config built it."""
    vlm = backbone.paligemma.config
    text, vision = vlm.text_config, vlm.vision_config
    expert = backbone.gemma_expert.config
    return {
        "vlm_width": text.hidden_size, "vlm_mlp_dim": text.intermediate_size, "expert_width": expert.hidden_size,
        "expert_mlp_dim": expert.intermediate_size, "depth": text.num_hidden_layers, "head_dim": text.head_dim,
        "num_kv_heads": text.num_key_value_heads, "vision_width": vision.hidden_size,
        "vision_depth": vision.num_hidden_layers, "vision_mlp_dim": vision.intermediate_size,
        "vision_heads": vision.num_attention_heads, "vision_patch_size": vision.patch_size,
        "vocab_size": text.vocab_size,
    }  # fmt: skip


def paligemma_spec(policy: nn.Module) -> HostSpec:
    """A pi0 or pi05 policy's widths (VLM text width, expert width) and chunk size."""
    backbone = policy.model.paligemma_with_expert
    return HostSpec(
        vlm_width=backbone.paligemma.config.text_config.hidden_size,
        expert_width=backbone.gemma_expert.config.hidden_size,
        horizon=policy.config.chunk_size,
    )


def build_backbone(backbone: nn.Module, config: PaliGemmaSizes, expert_adarms: bool) -> None:
    """Fill ``backbone`` (a pi0 or pi05 ``PaliGemmaWithExpertModel``, its ``nn.Module.__init__`` run)
    with the VLM and expert at ``config``'s sizes; ``expert_adarms``: the expert's norms take a
    condition [b, expert_width] (pi05's time)."""
    backbone.freeze_vision_encoder = config.freeze_vision_encoder
    backbone.train_expert_only = config.train_expert_only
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
    expert.use_adarms = expert_adarms
    expert.adarms_cond_dim = config.expert_width if expert_adarms else None

    backbone.paligemma = PaliGemmaForConditionalGenerationWithPiGemma(config=vlm)
    backbone.gemma_expert = PiGemmaForCausalLM(config=expert)
    backbone.gemma_expert.model.embed_tokens = None
    backbone.precision = config.dtype  # read by LeRobot's forward (its bf16 vision autocast at inference)
    backbone.to_bfloat16_for_selected_params(config.dtype)
    backbone._set_requires_grad()


def finish_model(model: nn.Module, config) -> None:
    """What pi0's and pi05's model constructors do once their modules exist: gradient checkpointing
    off, and ``torch.compile`` of ``forward`` and ``sample_actions`` when ``config.compile_model``."""
    model.gradient_checkpointing_enabled = False
    compile_methods(model, config)


def _gemma_kwargs(config: PaliGemmaSizes, width: int, mlp_dim: int) -> dict:
    return {
        "hidden_size": width,
        "intermediate_size": mlp_dim,
        "num_attention_heads": NUM_HEADS,
        "num_key_value_heads": config.num_kv_heads,
        "head_dim": config.head_dim,
        "num_hidden_layers": config.depth,
        "vocab_size": config.vocab_size,
        "hidden_activation": "gelu_pytorch_tanh",
        "dtype": "float32",
    }
