"""`SmolVLAForcePolicy` (``smolvla_force``): LeRobot's SmolVLA with the force adapter, built from `SmolVLAForceConfig`.

The same force-aware SmolVLA that `wrap_policy` makes, as a class LeRobot can construct, save,
load, train with ``--peft.*`` and evaluate (`force_adapter_lerobot.registered`). ``from_pretrained``
accepts a ``smolvla_force`` checkpoint or a SmolVLA one (then the adapter starts fresh), and is
strict about every other key.
"""

from __future__ import annotations

from force_adapter_lerobot.registered import RegisteredForcePolicy

from .configuration_smolvla_force import SmolVLAForceConfig
from .force_aware import ForceAwareSmolVLAPolicy
from .host import SmolVLAHost
from .sized_smolvla import SizedSmolVLAPolicy


class SmolVLAForcePolicy(RegisteredForcePolicy, ForceAwareSmolVLAPolicy, SizedSmolVLAPolicy):
    """SmolVLA whose action expert is guided by FVLMoE(VLM output, force); reads ``batch[config.force_key]``."""

    config_class = SmolVLAForceConfig
    name = "smolvla_force"
    force_base_class = SizedSmolVLAPolicy
    host = SmolVLAHost()
    base_type = "smolvla"
