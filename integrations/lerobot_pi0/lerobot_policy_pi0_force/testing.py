"""Tiny random pi0 policies (2 layers, 8 heads, 56 px, two cameras) and the pi0 host's case for the
core's host contract suite. Not imported by the package:
``from lerobot_policy_pi0_force.testing import tiny_config``.
"""

from __future__ import annotations

from force_adapter.testing import HostCase
from force_adapter_lerobot.testing import lerobot_case, tiny_settings

from .sized_pi0 import SizedPI0Config, SizedPI0Policy


def tiny_config(**overrides) -> SizedPI0Config:
    """`SizedPI0Config.tiny` with `force_adapter_lerobot.testing.tiny_settings`."""
    return SizedPI0Config.tiny(**{**tiny_settings(), **overrides})


def pi0_case() -> HostCase:
    return lerobot_case("lerobot_pi0", tiny_config, SizedPI0Policy)
