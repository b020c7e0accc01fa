"""`SizedPolicyMixin`: a LeRobot policy built from a config whose model sizes are fields.

LeRobot's policy constructors build their model from fixed variants or hub configs; a host's sized
policy builds its ``sized_model_class`` instead (the same module tree, so the same state-dict keys)
and otherwise sets up exactly as its base, and its loader refuses a force-aware checkpoint, which
the base's loader would load without the adapter.
"""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

from lerobot.policies.pretrained import PreTrainedPolicy
from torch import nn

from .weights import refuse_force_aware


class SizedPolicyMixin:
    """Placed before the base policy class; subclasses set ``config_class``, ``name``,
    ``sized_model_class``, ``moves_to_device`` (as the base's constructor does or not) and ``force_loader``."""

    sized_model_class: ClassVar[type[nn.Module]]
    moves_to_device: ClassVar[bool] = True
    force_loader: ClassVar[str]  # what loads this base's force-aware checkpoints, for the refusal's message

    def __init__(self, config, **kwargs) -> None:
        if not isinstance(config, self.config_class):
            raise TypeError(f"{type(self).__name__} needs a {self.config_class.__name__}, got {type(config).__name__}")
        PreTrainedPolicy.__init__(self, config)
        config.validate_features()
        self.config = config
        self.init_rtc_processor()
        self.model = self.sized_model_class(config, rtc_processor=self.rtc_processor)
        if getattr(config, "gradient_checkpointing", False):
            self.model.gradient_checkpointing_enable()
        if self.moves_to_device:
            self.model.to(config.device)
        self.reset()

    @classmethod
    def from_pretrained(cls, pretrained_name_or_path: str | Path, **kwargs):
        """The base's loader, refusing a force-aware checkpoint (it would load without its adapter)."""
        if SizedPolicyMixin in cls.__bases__:  # the sized class itself, not a force-aware type built on it
            refuse_force_aware(pretrained_name_or_path, cls.__name__, cls.force_loader)
        return super().from_pretrained(pretrained_name_or_path, **kwargs)
