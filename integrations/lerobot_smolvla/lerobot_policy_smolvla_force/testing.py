"""Tiny random SmolVLA policies (4+4 layers, 64 px, two cameras) and the SmolVLA host's case for the
core's host contract suite. Not imported by the package:
``from lerobot_policy_smolvla_force.testing import tiny_config``.
"""

from __future__ import annotations

from force_adapter.testing import HostCase
from force_adapter_lerobot.testing import lerobot_case, tiny_settings

from .sized_smolvla import SizedSmolVLAConfig, SizedSmolVLAPolicy


def tiny_config(**overrides) -> SizedSmolVLAConfig:
    """`SizedSmolVLAConfig.tiny` with `force_adapter_lerobot.testing.tiny_settings` (SmolVLA's ``num_steps``)."""
    settings = tiny_settings()
    settings["num_steps"] = settings.pop("num_inference_steps")
    return SizedSmolVLAConfig.tiny(**{**settings, **overrides})


def smolvla_case() -> HostCase:
    return lerobot_case("lerobot_smolvla", tiny_config, SizedSmolVLAPolicy)
