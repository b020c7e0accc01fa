"""SmolVLA at any width, built offline: a `SmolVLAConfig` whose VLM sizes are fields.

LeRobot's SmolVLA reads its VLM's sizes from the hub (``AutoConfig.from_pretrained(vlm_model_name)``)
and builds the SmolVLM processor (a hub download) only to read two special-token ids. `SizedSmolVLAConfig`
names the sizes instead (defaults: the public SmolVLM2-500M-Video-Instruct config, so a
``smolvla_base`` checkpoint loads into it; a mismatch is refused by the strict loader, naming keys), and
`SizedSmolVLAPolicy` builds the same module tree as `SmolVLAPolicy` from them, with random VLM
weights, so state dicts keep SmolVLA's key names. The VLM is still cut to ``num_vlm_layers`` and the
expert derived from it exactly as SmolVLA does.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

from lerobot.configs import PreTrainedConfig
from lerobot.policies.smolvla.configuration_smolvla import SmolVLAConfig
from lerobot.policies.smolvla.modeling_smolvla import SmolVLAPolicy, VLAFlowMatching
from lerobot.policies.smolvla.smolvlm_with_expert import SmolVLMWithExpertModel, get_intermediate_size
from torch import nn
from transformers import AutoModel, LlamaConfig, SmolVLMConfig, SmolVLMForConditionalGeneration
from transformers.models.smolvlm.configuration_smolvlm import SmolVLMVisionConfig

from force_adapter import ConfigError
from force_adapter.config import check_positive_int
from force_adapter_lerobot.compiled import compile_methods
from force_adapter_lerobot.sized import SizedPolicyMixin

SIZE_FIELDS = (
    "vlm_width", "vlm_mlp_dim", "vlm_depth", "vlm_heads", "vlm_kv_heads", "head_dim", "vocab_size",
    "vision_width", "vision_mlp_dim", "vision_depth", "vision_heads", "vision_patch_size", "vision_image_size",
    "scale_factor",
)  # fmt: skip
TINY_SIZES = {
    "vlm_width": 64, "vlm_mlp_dim": 128, "vlm_depth": 4, "vlm_heads": 4, "vlm_kv_heads": 2, "head_dim": 16,
    "vocab_size": 1024, "vision_width": 32, "vision_mlp_dim": 64, "vision_depth": 2, "vision_heads": 2,
    "vision_patch_size": 16, "vision_image_size": 64, "scale_factor": 2, "num_vlm_layers": 4,
    "resize_imgs_with_padding": (64, 64),
}  # fmt: skip


@PreTrainedConfig.register_subclass("smolvla_sized")
@dataclass
class SizedSmolVLAConfig(SmolVLAConfig):
    """`SmolVLAConfig` plus the VLM's sizes (defaults: SmolVLM2-500M's SmolLM2 decoder and SigLIP encoder)."""

    vlm_width: int = 960
    vlm_mlp_dim: int = 2560
    vlm_depth: int = 32  # before SmolVLA keeps the first num_vlm_layers
    vlm_heads: int = 15
    vlm_kv_heads: int = 5
    head_dim: int = 64
    vocab_size: int = 49_280
    vision_width: int = 768
    vision_mlp_dim: int = 3072
    vision_depth: int = 12
    vision_heads: int = 12
    vision_patch_size: int = 16
    vision_image_size: int = 512
    scale_factor: int = 4

    def __post_init__(self) -> None:
        try:
            super().__post_init__()
        except ValueError as error:  # SmolVLA's own checks: as ConfigError, so that the CLI shows the reason
            raise ConfigError(str(error)) from error
        for name in SIZE_FIELDS:
            check_positive_int(name, getattr(self, name))
        for width, heads in (("vlm_width", "vlm_heads"), ("vision_width", "vision_heads")):
            if getattr(self, width) % getattr(self, heads):  # transformers would refuse it only when building
                raise ConfigError(
                    f"{width} ({getattr(self, width)}) must be a multiple of {heads} ({getattr(self, heads)})"
                )
        if self.vlm_heads % self.vlm_kv_heads:
            raise ConfigError(f"vlm_kv_heads ({self.vlm_kv_heads}) must divide vlm_heads ({self.vlm_heads})")
        if self.num_vlm_layers > self.vlm_depth:
            raise ConfigError(f"num_vlm_layers ({self.num_vlm_layers}) must be <= vlm_depth ({self.vlm_depth})")
        patches = self.vision_image_size // self.vision_patch_size
        if self.vision_image_size % self.vision_patch_size or patches % self.scale_factor:
            raise ConfigError(
                f"vision_image_size ({self.vision_image_size}) must be a multiple of vision_patch_size "
                f"({self.vision_patch_size}) with a patch grid divisible by scale_factor ({self.scale_factor})"
            )
        if tuple(self.resize_imgs_with_padding) != (self.vision_image_size,) * 2:
            raise ConfigError(
                f"resize_imgs_with_padding {tuple(self.resize_imgs_with_padding)} must be the vision encoder's "
                f"image size ({self.vision_image_size}, {self.vision_image_size})"
            )
        if self.add_image_special_tokens:
            raise ConfigError(
                "add_image_special_tokens needs the SmolVLM processor's token ids; the sized model has none"
            )

    @classmethod
    def tiny(cls, **overrides) -> SizedSmolVLAConfig:
        """A 4-layer SmolVLA (VLM width 64, expert 48, vision 32 at 64 px, vocabulary 1024) for tests and demos."""
        return cls(**{**TINY_SIZES, **overrides})


def smolvlm_config(config: SizedSmolVLAConfig) -> SmolVLMConfig:
    """The SmolVLM config (decoder, vision encoder, pixel-shuffle connector) at ``config``'s sizes."""
    text = LlamaConfig(
        hidden_size=config.vlm_width, intermediate_size=config.vlm_mlp_dim, num_hidden_layers=config.vlm_depth,
        num_attention_heads=config.vlm_heads, num_key_value_heads=config.vlm_kv_heads, head_dim=config.head_dim,
        vocab_size=config.vocab_size, pad_token_id=0,
    )  # fmt: skip
    vision = SmolVLMVisionConfig(
        hidden_size=config.vision_width, intermediate_size=config.vision_mlp_dim,
        num_hidden_layers=config.vision_depth, num_attention_heads=config.vision_heads,
        patch_size=config.vision_patch_size, image_size=config.vision_image_size,
    )  # fmt: skip
    return SmolVLMConfig(
        text_config=text.to_dict(), vision_config=vision.to_dict(), scale_factor=config.scale_factor,
        vocab_size=config.vocab_size,
    )  # fmt: skip


def model_sizes(model: VLAFlowMatching) -> dict[str, int]:
    """The `SizedSmolVLAConfig` size fields of a built SmolVLA model (``vlm_depth``: before the cut to num_vlm_layers)."""
    vlm = model.vlm_with_expert.config
    text, vision = vlm.text_config, vlm.vision_config
    return {
        "vlm_width": text.hidden_size, "vlm_mlp_dim": text.intermediate_size, "vlm_heads": text.num_attention_heads,
        "vlm_kv_heads": text.num_key_value_heads, "head_dim": text.head_dim, "vocab_size": text.vocab_size,
        "vision_width": vision.hidden_size, "vision_mlp_dim": vision.intermediate_size,
        "vision_depth": vision.num_hidden_layers, "vision_heads": vision.num_attention_heads,
        "vision_patch_size": vision.patch_size, "vision_image_size": vision.image_size,
        "scale_factor": vlm.scale_factor, "vlm_depth": text.num_hidden_layers,
    }  # fmt: skip


class SizedSmolVLMWithExpert(SmolVLMWithExpertModel):
    """`SmolVLMWithExpertModel` with its VLM built from `SizedSmolVLAConfig` (random weights, no hub)."""

    def __init__(self, config: SizedSmolVLAConfig) -> None:
        nn.Module.__init__(self)
        self.vlm = SmolVLMForConditionalGeneration(smolvlm_config(config))
        self.config = self.vlm.config
        text_model = self.get_vlm_model().text_model
        if config.num_vlm_layers > 0:
            text_model.layers = text_model.layers[: config.num_vlm_layers]
        self.num_vlm_layers = len(text_model.layers)
        text = self.config.text_config
        expert = copy.deepcopy(text)
        expert.hidden_size = int(text.hidden_size * config.expert_width_multiplier)
        expert.intermediate_size = get_intermediate_size(expert.hidden_size)
        expert.num_hidden_layers = config.num_expert_layers if config.num_expert_layers > 0 else self.num_vlm_layers
        if self.num_vlm_layers % expert.num_hidden_layers:
            raise ConfigError(
                f"num_expert_layers ({expert.num_hidden_layers}) must divide the VLM's {self.num_vlm_layers} layers"
            )
        self.lm_expert = AutoModel.from_config(expert)
        self.num_expert_layers = len(self.lm_expert.layers)
        self.self_attn_every_n_layers = config.self_attn_every_n_layers
        if "cross" in config.attention_mode:  # cross-attention layers read the VLM's keys/values: its KV width in
            kv_width = text.num_key_value_heads * text.head_dim
            for index, layer in enumerate(self.lm_expert.layers):
                if self.self_attn_every_n_layers > 0 and index % self.self_attn_every_n_layers == 0:
                    continue
                out = expert.num_key_value_heads * expert.head_dim
                layer.self_attn.k_proj = nn.Linear(kv_width, out, bias=expert.attention_bias)
                layer.self_attn.v_proj = nn.Linear(kv_width, out, bias=expert.attention_bias)
        self.lm_expert.embed_tokens = None
        self.num_attention_heads = text.num_attention_heads
        self.num_key_value_heads = text.num_key_value_heads
        self.freeze_vision_encoder = config.freeze_vision_encoder
        self.train_expert_only = config.train_expert_only
        self.attention_mode = config.attention_mode
        self.expert_hidden_size = expert.hidden_size
        self.set_requires_grad()


class SizedVLAFlowMatching(VLAFlowMatching):
    """`VLAFlowMatching` with the sized backbone; the rest of SmolVLA is unchanged."""

    def __init__(self, config: SizedSmolVLAConfig, rtc_processor=None) -> None:
        nn.Module.__init__(self)
        self.config = config
        self.vlm_with_expert = SizedSmolVLMWithExpert(config)
        width, expert = config.vlm_width, self.vlm_with_expert.expert_hidden_size
        self.state_proj = nn.Linear(config.max_state_dim, width)
        self.action_in_proj = nn.Linear(config.max_action_dim, expert)
        self.action_out_proj = nn.Linear(expert, config.max_action_dim)
        self.action_time_mlp_in = nn.Linear(2 * expert, expert)
        self.action_time_mlp_out = nn.Linear(expert, expert)
        self.set_requires_grad()
        self.add_image_special_tokens = False  # refused by the config: no SmolVLM processor, no token ids
        self.prefix_length = config.prefix_length
        self.rtc_processor = rtc_processor
        compile_methods(self, config)  # as SmolVLA's constructor, with compile_model


class SizedSmolVLAPolicy(SizedPolicyMixin, SmolVLAPolicy):
    """`SmolVLAPolicy` whose model is built from the sizes in `SizedSmolVLAConfig` (not moved to the
    device by its constructor, as SmolVLA's)."""

    config_class = SizedSmolVLAConfig
    name = "smolvla_sized"
    sized_model_class = SizedVLAFlowMatching
    moves_to_device = False
    force_loader = "lerobot_policy_smolvla_force.force_aware.ForceAwareSmolVLAPolicy"
