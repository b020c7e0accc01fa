"""forcesim: a MuJoCo Panda with a wrist F/T sensor, contact-rich tasks, scripted experts, LeRobot glue.

Importing the package registers the gymnasium ids (``forcesim/InsertPlug-v0``, ...) and, when
LeRobot is installed, the ``--env.type=forcesim`` env config; LeRobot imports it by itself because
the distribution's name starts with ``lerobot_env_``.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering without a display

from .gym_ids import gym_id, register_envs

register_envs()

try:
    from .lerobot_config import ForceSimEnvConfig  # noqa: F401  (registers --env.type=forcesim)
except ImportError:  # LeRobot is optional for the simulator itself
    pass


def backend() -> dict[str, str]:
    """The MuJoCo version and the OpenGL backend in use, for benchmark reports."""
    import mujoco

    return {"mujoco": mujoco.__version__, "gl": os.environ["MUJOCO_GL"]}


__all__ = ["backend", "gym_id", "register_envs"]
