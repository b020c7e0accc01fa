"""`ForceSimExpert` (``--teleop.type=forcesim_expert``): the task's scripted expert as a LeRobot teleoperator.

It plays the operator of a connected `ForceSimRobot` (the one with ``--teleop.robot_id``, or the
only one): at each new episode of the robot it restarts the task's expert on that episode's scene,
and `get_action` returns the expert's next delta pose. ``lerobot-record --robot.type=... --teleop.type=
forcesim_expert`` then records the expert as an operator's demonstrations on hardware.
"""

from __future__ import annotations

from dataclasses import dataclass

from lerobot.teleoperators import Teleoperator, TeleoperatorConfig

from .experts import Expert, make_expert
from .record import ACTION_NAMES
from .robot import live_robot


@TeleoperatorConfig.register_subclass("forcesim_expert")
@dataclass(kw_only=True)
class ForceSimExpertConfig(TeleoperatorConfig):
    robot_id: str | None = None  # the forcesim robot to operate (its --robot.id); None: the only one
    use_force: bool = True  # False: the expert that ignores the F/T reading


class ForceSimExpert(Teleoperator):
    config_class = ForceSimExpertConfig
    name = "forcesim_expert"

    def __init__(self, config: ForceSimExpertConfig) -> None:
        super().__init__(config)
        self.config = config
        self._connected = False
        self._expert: Expert | None = None
        self._episode: tuple[int, int] | None = None  # (id of the robot, its episode) the expert plays

    @property
    def action_features(self) -> dict:
        return dict.fromkeys(ACTION_NAMES, float)

    @property
    def feedback_features(self) -> dict:
        return {}

    @property
    def is_connected(self) -> bool:
        return self._connected

    @property
    def is_calibrated(self) -> bool:
        return True

    def connect(self, calibrate: bool = True) -> None:
        self._connected = True  # the robot may connect later (lerobot-record connects the teleoperator first)

    def calibrate(self) -> None: ...

    def configure(self) -> None: ...

    def get_action(self) -> dict:
        if not self._connected:
            raise RuntimeError("the forcesim expert is not connected; call connect() first")
        robot = live_robot(self.config.robot_id)
        if self._episode != (id(robot), robot.episode):
            self._expert = make_expert(robot.config.task, self.config.use_force)
            self._expert.reset(robot.env, robot.env_observation)
            self._episode = (id(robot), robot.episode)
        action = self._expert.act(robot.env_observation)
        return dict(zip(ACTION_NAMES, map(float, action), strict=True))

    def send_feedback(self, feedback: dict) -> None: ...

    def disconnect(self) -> None:
        self._connected, self._expert, self._episode = False, None, None
