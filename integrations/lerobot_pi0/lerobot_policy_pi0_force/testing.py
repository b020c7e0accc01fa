"""Tiny random pi0 policies (2 layers, 8 heads, 56 px, two cameras) and the pi0 host's case for the
core's host contract suite. Not imported by the package:
``from lerobot_policy_pi0_force.testing import tiny_config``.
"""

from __future__ import annotations

from lerobot.configs.types import FeatureType, PolicyFeature

from force_adapter.testing import HostCase
from force_adapter_lerobot.testing import lerobot_case, tiny_settings

from .configuration_pi0_force import PI0ForceConfig
from .sized_pi0 import SizedPI0Config, SizedPI0Policy


def tiny_config(**overrides) -> SizedPI0Config:
    """`SizedPI0Config.tiny` with `force_adapter_lerobot.testing.tiny_settings`."""
    return SizedPI0Config.tiny(**{**tiny_settings(), **overrides})


def tiny_force_config(**overrides) -> PI0ForceConfig:
    """A tiny `PI0ForceConfig` of `tiny_config`'s sizes, with the force among its input features."""
    base = tiny_config()
    features = {**base.input_features, "observation.force": PolicyFeature(FeatureType.STATE, (6,))}
    names = ("chunk_size", "n_action_steps", "max_state_dim", "max_action_dim", "tokenizer_max_length",
             "num_inference_steps", "device")  # fmt: skip
    fields = {name: getattr(base, name) for name in names}
    return PI0ForceConfig.tiny(
        **{**fields, "input_features": features, "output_features": base.output_features, **overrides}
    )


def pi0_case() -> HostCase:
    return lerobot_case("lerobot_pi0", tiny_config, SizedPI0Policy)
