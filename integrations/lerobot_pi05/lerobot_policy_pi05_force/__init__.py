"""LeRobot plugin ``pi05_force``: ForceVLA's force adapter on LeRobot's pi05.

LeRobot imports this package by itself (its name starts with ``lerobot_policy_``); importing it
registers the ``pi05_force`` and ``pi05_sized`` policy types and the processor steps their saved
pipelines name.
"""

from force_adapter_lerobot.processor import ForceIntoStateProcessorStep, ForceShapeProcessorStep

from .configuration_pi05_force import PI05ForceConfig
from .sized_pi05 import SizedPI05Config

__all__ = ["ForceIntoStateProcessorStep", "ForceShapeProcessorStep", "PI05ForceConfig", "SizedPI05Config"]
