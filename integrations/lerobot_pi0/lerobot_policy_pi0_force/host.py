"""`PI0Host`: the force-adapter host for LeRobot's `PI0Policy` and its subclasses."""

from __future__ import annotations

from functools import cache

from lerobot.policies.pi0.modeling_pi0 import PI0Policy, PI0Pytorch
from lerobot.utils.constants import OBS_STATE
from torch import nn

from force_adapter import ForceAdapterConfig, HostSpec

from .force_aware import ADAPTER_ATTR, ForceAwarePI0Model, ForceAwarePI0Policy
from .split_pass import use_eager_attention
from .training_rng import RNG_ATTR

# LoRA defaults: both Gemmas' attention projections, and pi0's own state/action/time projections
# (LeRobot's pi0 LoRA default), minus any module that must train in full.
_GEMMA_ATTENTION = r".*\.(paligemma\.model\.language_model|gemma_expert\.model)\.layers\.\d+\.self_attn\.[qkvo]_proj"
_PI0_PROJECTIONS = ("state_proj", "action_in_proj", "action_out_proj", "action_time_mlp_in", "action_time_mlp_out")


@cache
def _force_aware(base: type, mixin: type) -> type:
    """``ForceAware<base>``: ``mixin`` placed before ``base`` (made once per base class); ``base``
    itself if it already is force-aware (a class such as `PI0ForcePolicy` that attaches in its constructor)."""
    if issubclass(base, mixin):
        return base
    return type(f"ForceAware{base.__name__}", (mixin, base), {"force_base_class": base, "__module__": base.__module__})


class PI0Host:
    """Wraps `PI0Policy` in place: class swap to the force-aware subclasses, adapter at ``model.force_adapter``."""

    name = "lerobot_pi0"

    def supports(self, policy: nn.Module) -> bool:
        return isinstance(policy, PI0Policy)

    def spec(self, policy: PI0Policy) -> HostSpec:
        pwe = policy.model.paligemma_with_expert
        state = policy.config.input_features.get(OBS_STATE)
        return HostSpec(
            vlm_width=pwe.paligemma.config.text_config.hidden_size,
            expert_width=pwe.gemma_expert.config.hidden_size,
            chunk_size=policy.config.chunk_size,
            state_dim=state.shape[0] if state is not None else policy.config.max_state_dim,
            max_state_dim=policy.config.max_state_dim,
        )

    def is_wrapped(self, policy: PI0Policy) -> bool:
        return isinstance(policy, ForceAwarePI0Policy)

    def attach(self, policy: PI0Policy, adapter: nn.Module | None, config: ForceAdapterConfig) -> None:
        model = policy.model
        if not isinstance(model, PI0Pytorch):
            raise TypeError(f"policy.model must be a PI0Pytorch, got {type(model).__name__}")
        if config.fusion == "fvlmoe":
            parameter = next(model.parameters())
            model.add_module(ADAPTER_ATTR, adapter.to(parameter.device))
            model.force_adapter_config = config
            model.__class__ = _force_aware(type(model), ForceAwarePI0Model)
            use_eager_attention(model)
        policy.force_adapter_config = config
        policy.__class__ = _force_aware(type(policy), ForceAwarePI0Policy)

    def adapter_config(self, policy: PI0Policy) -> ForceAdapterConfig:
        return policy.force_adapter_config

    def full_training_modules(self, policy: PI0Policy) -> list[str]:
        names = {
            "fvlmoe": [f"model.{ADAPTER_ATTR}"],
            "state_concat": ["model.state_proj"],  # its new input columns (the force) start at their init
            "none": [],
        }[policy.force_adapter_config.fusion]
        if hasattr(policy, RNG_ATTR):  # PI0ForcePolicy: its buffers must be saved for exact resumes
            names.append(RNG_ATTR)
        return names

    def default_lora_targets(self, policy: PI0Policy) -> str:
        full = {name.removeprefix("model.") for name in self.full_training_modules(policy)}
        projections = "|".join(p for p in _PI0_PROJECTIONS if p not in full)
        return rf"({_GEMMA_ATTENTION}|model\.({projections}))"

    def detach(self, policy: PI0Policy) -> None:
        model = policy.model
        if isinstance(model, ForceAwarePI0Model):
            delattr(model, ADAPTER_ATTR)
            for attribute in ("force_adapter_config", "last_adapter_output", "_force"):
                model.__dict__.pop(attribute, None)
            model.__class__ = model.force_base_class
        del policy.force_adapter_config
        policy.__class__ = policy.force_base_class
