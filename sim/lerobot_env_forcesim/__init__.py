"""forcesim: a MuJoCo Panda with a wrist F/T sensor, contact-rich tasks, scripted experts, LeRobot glue.

Importing the package registers the gymnasium ids (``forcesim/InsertPlug-v0``, ...) and, when
LeRobot is installed, the ``--env.type=forcesim`` env, the ``--robot.type=forcesim`` robot, the
``--teleop.type=forcesim_expert`` teleoperator and the ``--robot.sensor.type=forcesim`` sensor (LeRobot
finds the device classes here, by their configs' names); LeRobot imports it by itself because the
distribution's name starts with ``lerobot_env_``.
"""

import os

os.environ.setdefault("MUJOCO_GL", "egl")  # offscreen rendering without a display

from .gym_ids import gym_id, register_envs

register_envs()

try:
    from .lerobot_config import ForceSimEnvConfig  # noqa: F401  (registers --env.type=forcesim)
except ImportError:  # LeRobot is optional for the simulator itself
    pass
else:  # the simulator as a LeRobot robot, its expert as a teleoperator, its wrist sensor (--robot.sensor.type)
    from .expert_teleop import ForceSimExpert, ForceSimExpertConfig  # noqa: F401
    from .ft_sensor import ForceSimSensor, ForceSimSensorConfig  # noqa: F401
    from .robot import ForceSimRobot, ForceSimRobotConfig  # noqa: F401


def backend() -> dict[str, str]:
    """The MuJoCo version and the OpenGL backend in use, for benchmark reports."""
    import mujoco

    return {"mujoco": mujoco.__version__, "gl": os.environ["MUJOCO_GL"]}


__all__ = ["backend", "gym_id", "register_envs"]
