"""`PI05Host`: the force-adapter host for LeRobot's `PI05Policy` and its subclasses."""

from __future__ import annotations

from lerobot.policies.pi05.modeling_pi05 import PI05Policy, PI05Pytorch
from torch import nn

from force_adapter import ForceAdapterConfig, HostSpec
from force_adapter.fusions import FUSIONS
from force_adapter_lerobot.host import LeRobotHost, refuse_fusion
from force_adapter_lerobot.paligemma.backbone import GEMMA_ATTENTION, paligemma_spec
from force_adapter_lerobot.paligemma.split_pass import use_eager_attention

from .configuration_pi05_force import PI05ForceConfig, refuse_memory
from .force_aware import ForceAwarePI05Model, ForceAwarePI05Policy


class PI05Host(LeRobotHost):
    """Wraps `PI05Policy` in place: class swap to the force-aware subclasses, adapter at ``model.force_adapter``."""

    name = "lerobot_pi05"
    policy_class = PI05Policy
    model_class = PI05Pytorch
    policy_mixin = ForceAwarePI05Policy
    model_mixin = ForceAwarePI05Model
    attention_targets = GEMMA_ATTENTION
    # LoRA defaults besides attention: the projections pi05 really has (LeRobot's pi05 default names
    # pi0's state_proj and action_time_mlp_*, which pi05 lacks). The adaRMS ``dense`` layers stay frozen.
    projections = ("action_in_proj", "action_out_proj", "time_mlp_in", "time_mlp_out")

    def spec(self, policy: PI05Policy) -> HostSpec:
        return paligemma_spec(policy)

    def check_policy(self, policy: PI05Policy) -> None:
        refuse_memory(policy.config)

    def supported_fusions(self, policy: PI05Policy) -> tuple[str, ...]:
        """A force entering the state only on ``pi05_force``: pi05's state exists only as prompt text that
        its processor writes, and ``pi05_force``'s processors are what writes the force beside it."""
        fusions = super().supported_fusions(policy)
        if isinstance(policy.config, PI05ForceConfig):
            return fusions
        return tuple(name for name in fusions if FUSIONS[name].enters != "state")

    def check_fusion(self, policy: PI05Policy, config: ForceAdapterConfig) -> None:
        if config.fusion not in self.supported_fusions(policy):
            raise refuse_fusion(
                self.name, config.fusion,
                "pi05 reads its state only as prompt text written by its processor, so the force can join it only "
                "there; use the pi05_force type (--policy.type=pi05_force, PI05ForcePolicy), whose processors "
                "digitize the normalized force into the prompt beside the state",
            )  # fmt: skip

    def prepare_model(self, model: nn.Module) -> None:
        use_eager_attention(model)
