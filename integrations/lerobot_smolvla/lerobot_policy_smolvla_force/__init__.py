"""LeRobot plugin ``smolvla_force``: ForceVLA's force adapter on LeRobot's SmolVLA.

LeRobot imports this package by itself (its name starts with ``lerobot_policy_``); importing it
registers the ``smolvla_force`` and ``smolvla_sized`` policy types and the processor step their
saved pipelines name.
"""

from force_adapter_lerobot.processor import ForceShapeProcessorStep

from .configuration_smolvla_force import SmolVLAForceConfig
from .sized_smolvla import SizedSmolVLAConfig

__all__ = ["ForceShapeProcessorStep", "SizedSmolVLAConfig", "SmolVLAForceConfig"]
