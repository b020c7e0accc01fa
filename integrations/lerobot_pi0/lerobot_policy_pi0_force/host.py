"""`PI0Host`: the force-adapter host for LeRobot's `PI0Policy` and its subclasses."""

from __future__ import annotations

from lerobot.policies.pi0.modeling_pi0 import PI0Policy, PI0Pytorch
from torch import nn

from force_adapter import HostSpec
from force_adapter_lerobot.host import LeRobotHost
from force_adapter_lerobot.paligemma.backbone import GEMMA_ATTENTION, paligemma_spec
from force_adapter_lerobot.paligemma.split_pass import use_eager_attention

from .force_aware import ForceAwarePI0Model, ForceAwarePI0Policy


class PI0Host(LeRobotHost):
    """Wraps `PI0Policy` in place: class swap to the force-aware subclasses, adapter at ``model.force_adapter``."""

    name = "lerobot_pi0"
    policy_class = PI0Policy
    model_class = PI0Pytorch
    policy_mixin = ForceAwarePI0Policy
    model_mixin = ForceAwarePI0Model
    attention_targets = GEMMA_ATTENTION
    # LoRA defaults besides attention: pi0's own projections (LeRobot's pi0 LoRA default), minus the fully trained.
    projections = ("state_proj", "action_in_proj", "action_out_proj", "action_time_mlp_in", "action_time_mlp_out")
    state_concat_modules = ("model.state_proj",)

    def spec(self, policy: PI0Policy) -> HostSpec:
        return paligemma_spec(policy)

    def prepare_model(self, model: nn.Module) -> None:
        use_eager_attention(model)
