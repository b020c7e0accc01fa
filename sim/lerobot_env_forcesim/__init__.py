"""forcesim: a MuJoCo Panda with a wrist F/T sensor, contact-rich tasks, scripted experts, LeRobot glue.

Importing the package registers the gymnasium ids (``forcesim/InsertPlug-v0``, ...) and, when
LeRobot is installed, the ``--env.type=forcesim`` env config; LeRobot imports it by itself because
the distribution's name starts with ``lerobot_env_``.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering without a display

from .gym_ids import gym_id, register_envs  # noqa: E402

register_envs()

try:
    from .lerobot_config import ForceSimEnvConfig  # noqa: E402,F401
except ImportError:  # LeRobot is optional for the simulator itself
    pass

__all__ = ["gym_id", "register_envs"]
