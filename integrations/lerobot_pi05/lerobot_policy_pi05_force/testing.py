"""Tiny random pi05 policies (2 layers, 8 heads, 56 px, two cameras) and the pi05 host's case for the
core's host contract suite. Not imported by the package:
``from lerobot_policy_pi05_force.testing import tiny_config``.
"""

from __future__ import annotations

from force_adapter.testing import HostCase
from force_adapter_lerobot.testing import lerobot_case, tiny_settings

from .sized_pi05 import SizedPI05Config, SizedPI05Policy


def tiny_config(**overrides) -> SizedPI05Config:
    """`SizedPI05Config.tiny` with `force_adapter_lerobot.testing.tiny_settings`."""
    return SizedPI05Config.tiny(**{**tiny_settings(), **overrides})


def pi05_case() -> HostCase:
    return lerobot_case("lerobot_pi05", tiny_config, SizedPI05Policy)
