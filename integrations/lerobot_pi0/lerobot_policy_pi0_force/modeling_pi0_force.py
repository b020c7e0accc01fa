"""`PI0ForcePolicy` (``pi0_force``): LeRobot's pi0 with the force adapter, built from `PI0ForceConfig`.

The same force-aware pi0 that `wrap_policy` makes, as a class LeRobot can construct, save, load,
train with ``--peft.*`` and evaluate. ``from_pretrained`` accepts a ``pi0_force`` checkpoint or a
plain pi0 one (then the adapter starts fresh), and is strict about every other key.
"""

from __future__ import annotations

from pathlib import Path

from huggingface_hub.constants import SAFETENSORS_SINGLE_FILE
from lerobot.configs import PreTrainedConfig
from lerobot.policies.factory import make_pre_post_processors
from torch import Tensor

from force_adapter.lora import with_adapter_trained, with_required
from force_adapter.wrap import attach_adapter

from .configuration_pi0_force import PI0ForceConfig
from .force_aware import ADAPTER_ATTR, ForceAwarePI0Policy
from .host import PI0Host
from .pretrained_weights import checkpoint_file, hub_kwargs, load_strict, pi0_state_dict
from .sized_pi0 import SizedPI0Policy
from .training_rng import RNG_ATTR, TrainingRNG


class PI0ForcePolicy(ForceAwarePI0Policy, SizedPI0Policy):
    """pi0 whose action expert is guided by FVLMoE(VLM output, force); reads ``batch[config.force_key]``."""

    config_class = PI0ForceConfig
    name = "pi0_force"
    force_base_class = SizedPI0Policy

    def __init__(self, config: PI0ForceConfig, **kwargs) -> None:
        if not isinstance(config, PI0ForceConfig):
            raise TypeError(f"PI0ForcePolicy needs a PI0ForceConfig, got {type(config).__name__}")
        SizedPI0Policy.__init__(self, config)
        attach_adapter(PI0Host(), self, config.force_adapter)
        self.add_module(RNG_ATTR, TrainingRNG().to(config.device))

    def forward(self, batch: dict[str, Tensor], reduction: str = "mean") -> tuple[Tensor, dict]:
        """pi0's training loss (plus router losses); in training, random draws follow `TrainingRNG`."""
        if not self.training:
            return super().forward(batch, reduction)
        with self.training_rng.fork():
            return super().forward(batch, reduction)

    @classmethod
    def from_pretrained(
        cls, pretrained_name_or_path: str | Path, *, config: PreTrainedConfig | None = None, **kwargs
    ) -> PI0ForcePolicy:
        """Load a ``pi0_force`` checkpoint, or a pi0 checkpoint plus a fresh adapter (local folder or hub id).

        ``config`` (what ``lerobot-train --policy.type=pi0_force --policy.pretrained_path=...`` passes)
        defaults to the checkpoint's own. Any missing or unexpected key, other than all of the
        adapter's missing from a pi0 checkpoint, raises KeyError.
        """
        source = str(pretrained_name_or_path)
        weights = checkpoint_file(source, SAFETENSORS_SINGLE_FILE, **kwargs)  # first: a clear error if absent
        config = config or PreTrainedConfig.from_pretrained(source, **hub_kwargs(kwargs))
        if not isinstance(config, PI0ForceConfig):
            raise TypeError(
                f"{source} holds a {config.type!r} config; start pi0_force from a pi0 checkpoint with "
                "--policy.type=pi0_force --policy.pretrained_path=<checkpoint> (or pass config=PI0ForceConfig(...))"
            )
        policy = cls(config)
        state = pi0_state_dict(weights)
        load_strict(policy, state, source, optional_prefixes=(f"model.{ADAPTER_ATTR}.", f"{RNG_ATTR}."))
        return policy.to(config.device).eval()

    @classmethod
    def from_pretrained_with_processors(cls, pretrained_name_or_path: str | Path, **kwargs):
        """``(policy, preprocessor, postprocessor)`` of a checkpoint saved by ``lerobot-train``."""
        policy = cls.from_pretrained(pretrained_name_or_path, **kwargs)
        pre, post = make_pre_post_processors(
            policy.config,
            pretrained_path=str(pretrained_name_or_path),
            preprocessor_overrides={"device_processor": {"device": policy.config.device}},
        )
        return policy, pre, post

    def _get_default_peft_targets(self) -> dict:
        host = PI0Host()
        return {"target_modules": host.default_lora_targets(self), "modules_to_save": host.full_training_modules(self)}

    def wrap_with_peft(self, peft_config=None, peft_cli_overrides: dict | None = None):
        """LeRobot's PEFT wrapping, with the adapter's modules always trained in full and saved.

        ``--peft.full_training_modules`` adds to them instead of replacing them.
        """
        if peft_config is not None:
            peft_config = with_adapter_trained(peft_config, self)
        overrides = dict(peft_cli_overrides or {})
        given = overrides.get("full_training_modules") or []
        overrides["full_training_modules"] = with_required(PI0Host().full_training_modules(self), given)
        return super().wrap_with_peft(peft_config=peft_config, peft_cli_overrides=overrides)
