"""`SmolVLAHost`: the force-adapter host for LeRobot's `SmolVLAPolicy` and its subclasses."""

from __future__ import annotations

from lerobot.policies.smolvla.modeling_smolvla import SmolVLAPolicy, VLAFlowMatching

from force_adapter import HostSpec
from force_adapter_lerobot.host import LeRobotHost

from .force_aware import ForceAwareSmolVLAModel, ForceAwareSmolVLAPolicy


class SmolVLAHost(LeRobotHost):
    """Wraps `SmolVLAPolicy` in place: class swap to the force-aware subclasses, adapter at ``model.force_adapter``."""

    name = "lerobot_smolvla"
    policy_class = SmolVLAPolicy
    model_class = VLAFlowMatching
    policy_mixin = ForceAwareSmolVLAPolicy
    model_mixin = ForceAwareSmolVLAModel
    # LoRA defaults: the expert's attention (SmolVLA trains the expert only by default; LeRobot's
    # own default is its q/v) and SmolVLA's projections, minus any module that trains in full.
    attention_targets = r"model\.vlm_with_expert\.lm_expert\.layers\.\d+\.self_attn\.[qkvo]_proj"
    projections = ("state_proj", "action_in_proj", "action_out_proj", "action_time_mlp_in", "action_time_mlp_out")
    state_concat_modules = ("model.state_proj",)

    def spec(self, policy: SmolVLAPolicy) -> HostSpec:
        backbone = policy.model.vlm_with_expert
        return HostSpec(
            vlm_width=backbone.config.text_config.hidden_size,
            expert_width=backbone.expert_hidden_size,
            horizon=policy.config.chunk_size,
        )
