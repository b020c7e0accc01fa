"""`ForceSimSensor` (``--robot.sensor.type=forcesim``): the simulated wrist F/T sensor behind the
`lerobot_robot_ft` interface, so ``--robot.type=with_ft_sensor`` runs on the simulator as on hardware.

It reads the wrench of a connected `ForceSimRobot` (``robot_id``, or the only one): the env's
reading, averaged over the last control step, with its `SensorModel`'s noise, drift and saturation,
tared by the env at every reset. The simulation is synchronous, so a reading is never older than
the robot's last step (its age is 0); a missing robot is a `SensorError`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from lerobot_robot_ft import ForceTorqueSensor, ForceTorqueSensorConfig, SensorError, WrenchReading

from .robot import ForceSimRobot, live_robot


@ForceTorqueSensorConfig.register_subclass("forcesim")
@dataclass(frozen=True)
class ForceSimSensorConfig(ForceTorqueSensorConfig):
    robot_id: str | None = None  # the forcesim robot whose wrist it is (its --robot.robot.id); None: the only one

    def make_sensor(self) -> ForceSimSensor:
        return ForceSimSensor(self)


class ForceSimSensor(ForceTorqueSensor):
    def __init__(self, config: ForceSimSensorConfig) -> None:
        self.config = config
        self.bias = np.zeros(6)
        self._robot: ForceSimRobot | None = None

    def connect(self) -> None:
        try:
            self._robot = live_robot(self.config.robot_id)
        except RuntimeError as error:
            raise SensorError(f"the forcesim sensor has no robot to read: {error}") from error

    def read(self) -> WrenchReading:
        robot = self._robot
        if robot is None or not robot.is_connected:
            raise SensorError("the forcesim sensor is not connected to a connected forcesim robot; call connect()")
        wrench = np.asarray(robot.env_observation["force"], np.float64) - self.bias
        return WrenchReading(wrench=wrench, age_s=0.0, sequence=robot.env.steps)

    def tare(self, samples: int = 100) -> np.ndarray:
        """The current reading becomes the zero (the simulation does not advance while it tares)."""
        if samples < 1:
            raise ValueError(f"samples must be >= 1, got {samples}")
        self.bias = np.zeros(6)
        self.bias = self.read().wrench.copy()
        return self.bias.copy()

    def disconnect(self) -> None:
        self._robot = None
