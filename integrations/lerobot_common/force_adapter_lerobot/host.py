"""`LeRobotHost`: the `PolicyHost` skeleton for LeRobot's flow-matching policies.

Wrapping swaps the policy's class for ``ForceAware<Policy>`` (the host's policy mixin placed before
it) and, when the model takes the force (FVLMoE, a force token) or trains on several flow samples, the
inner model's for ``ForceAware<Model>`` (the template), attaching the adapter at ``model.force_adapter``;
unwrapping restores both classes and removes what was added. A host
subclass names its classes and modules and says how to read its sizes (`spec`).
"""

from __future__ import annotations

from functools import cache
from typing import ClassVar

from lerobot.utils.constants import OBS_STATE
from torch import nn

from force_adapter import ConfigError, ForceAdapterConfig, HostSpec
from force_adapter.force_history import ForceHistory
from force_adapter.fusions import FUSIONS

from .compiled import compiled_again
from .force_aware_model import ADAPTER_ATTR, ForceAwareModel, ForceChannel
from .force_aware_policy import ForceAwarePolicy
from .training_rng import RNG_ATTR


@cache
def force_aware_class(base: type, mixin: type) -> type:
    """``ForceAware<base>``: ``mixin`` placed before ``base`` (made once per base class); ``base``
    itself if it already is force-aware (a registered type, which attaches in its constructor)."""
    if issubclass(base, mixin):
        return base
    return type(f"ForceAware{base.__name__}", (mixin, base), {"force_base_class": base, "__module__": base.__module__})


class LeRobotHost:
    """Wraps a LeRobot policy in place. Subclasses set the class attributes and `spec`."""

    name: ClassVar[str]
    policy_class: ClassVar[type]  # the base policy class it wraps (and its subclasses)
    model_class: ClassVar[type]  # the class ``policy.model`` must be
    policy_mixin: ClassVar[type[ForceAwarePolicy]]
    model_mixin: ClassVar[type[ForceAwareModel]]
    attention_targets: ClassVar[str]  # LoRA default: a regex of both transformers' attention projections
    projections: ClassVar[tuple[str, ...]]  # LoRA default: the model's own projections (``model.<name>``)
    state_concat_modules: ClassVar[tuple[str, ...]] = ()  # trained in full when the force enters the state

    def supports(self, policy: nn.Module) -> bool:
        return isinstance(policy, self.policy_class)

    def spec(self, policy: nn.Module) -> HostSpec:
        raise NotImplementedError

    def supported_fusions(self, policy: nn.Module) -> tuple[str, ...]:
        """Every fusion: the template and its seams serve each place the force can enter."""
        return tuple(FUSIONS)

    def check_fusion(self, policy: nn.Module, config: ForceAdapterConfig) -> None:
        """Raise `ConfigError` if ``policy`` cannot take ``config.fusion`` as sized. By default a force
        entering the state needs room in the padded state the model projects (``max_state_dim``)."""
        supported = self.supported_fusions(policy)
        if config.fusion not in supported:
            raise refuse_fusion(self.name, config.fusion, f"it takes {list(supported)}")
        if config.fusion_spec.enters != "state":
            return
        state = policy.config.input_features.get(OBS_STATE)
        state_dim = state.shape[0] if state is not None else policy.config.max_state_dim
        if state_dim + config.force_dim > policy.config.max_state_dim:
            raise refuse_fusion(
                self.name, config.fusion,
                f"it needs state_dim + force_dim <= max_state_dim, got {state_dim} + {config.force_dim} > "
                f"{policy.config.max_state_dim}",
            )  # fmt: skip

    def check_policy(self, policy: nn.Module) -> None:
        """Raise `ConfigError` for a base-policy option the force-aware classes do not support."""

    def prepare_model(self, model: nn.Module) -> None:
        """Anything the split pass needs of the model before its first call (e.g. eager attention)."""

    def is_wrapped(self, policy: nn.Module) -> bool:
        return isinstance(policy, self.policy_mixin)

    def attach(self, policy: nn.Module, adapter: nn.Module | None, config: ForceAdapterConfig) -> None:
        model = policy.model
        if not isinstance(model, self.model_class):
            raise TypeError(f"policy.model must be a {self.model_class.__name__}, got {type(model).__name__}")
        self.check_policy(policy)
        self.check_fusion(policy, config)
        if adapter is not None:  # FVLMoE or a force token: the model takes the force
            model.add_module(ADAPTER_ATTR, adapter.to(next(model.parameters()).device))
        if adapter is not None or config.flow_samples > 1:  # the template's split pass runs
            model.force_adapter_config = config
            model.force_channel = ForceChannel()
            with compiled_again(model, policy.config):
                model.__class__ = force_aware_class(type(model), self.model_mixin)
            self.prepare_model(model)
        policy.force_adapter_config = config
        if config.force_history > 1:
            policy.force_readings = ForceHistory(config.force_history)
        policy.__class__ = force_aware_class(type(policy), self.policy_mixin)

    def adapter_config(self, policy: nn.Module) -> ForceAdapterConfig:
        return policy.force_adapter_config

    def full_training_modules(self, policy: nn.Module) -> list[str]:
        config = policy.force_adapter_config
        names = [f"model.{ADAPTER_ATTR}"] if config.fusion_spec.model_reads_force else []
        if config.fusion_spec.enters == "state":
            names = list(self.state_concat_modules)  # their new input columns (the force) start at init
        if hasattr(policy, RNG_ATTR):  # a registered type: its buffers must be saved for exact resumes
            names.append(RNG_ATTR)
        return names

    def default_lora_targets(self, policy: nn.Module) -> str:
        full = {name.removeprefix("model.") for name in self.full_training_modules(policy)}
        projections = "|".join(p for p in self.projections if p not in full)
        return rf"({self.attention_targets}|model\.({projections}))"

    def detach(self, policy: nn.Module) -> None:
        model = policy.model
        if isinstance(model, self.model_mixin):
            if hasattr(model, ADAPTER_ATTR):
                delattr(model, ADAPTER_ATTR)
            del model.force_adapter_config, model.force_channel
            with compiled_again(model, policy.config):
                model.__class__ = model.force_base_class
        del policy.force_adapter_config
        policy.__dict__.pop("force_readings", None)
        policy.__class__ = policy.force_base_class


def refuse_fusion(host: str, fusion: str, reason: str) -> ConfigError:
    """The error a host raises for a fusion it cannot take."""
    return ConfigError(f"the {host} host cannot take fusion={fusion!r}: {reason}")
