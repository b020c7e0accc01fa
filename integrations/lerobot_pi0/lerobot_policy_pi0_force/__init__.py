"""LeRobot plugin ``pi0_force``: ForceVLA's force adapter on LeRobot's pi0.

LeRobot imports this package by itself (its name starts with ``lerobot_policy_``); importing it
registers the ``pi0_force`` and ``pi0_sized`` policy types and the processor step that saved
``pi0_force`` pipelines name (``lerobot-eval`` reloads them before it asks for the policy's code).
"""

from force_adapter_lerobot.processor import ForceShapeProcessorStep

from .configuration_pi0_force import PI0ForceConfig
from .sized_pi0 import SizedPI0Config

__all__ = ["ForceShapeProcessorStep", "PI0ForceConfig", "SizedPI0Config"]
