"""Force/torque sensors for LeRobot robots: what a policy's ``observation.force`` is read from on hardware.

`ForceTorqueSensor` is the interface (connect, read the latest wrench, tare, disconnect); `NetFTSensor`
speaks ATI's Net F/T raw-data-transfer protocol over UDP; `NetFTEmulator` plays the device on the
loopback, for tests and for trying the driver without one. `WithFTSensor`
(``--robot.type=with_ft_sensor``) adds a sensor's wrench to any LeRobot robot's observation.
LeRobot imports this package by itself (its name starts with ``lerobot_robot_``), which registers both.
"""

from .config_with_ft_sensor import WithFTSensorConfig
from .netft import NetFTConfig, NetFTSensor
from .netft_emulator import NetFTEmulator
from .sensor import (
    AXES,
    ConfigError,
    ForceTorqueSensor,
    ForceTorqueSensorConfig,
    SensorError,
    StaleReading,
    WrenchReading,
)
from .with_ft_sensor import WithFTSensor

__all__ = [
    "AXES", "ConfigError", "ForceTorqueSensor", "ForceTorqueSensorConfig", "NetFTConfig", "NetFTEmulator", "NetFTSensor",
    "SensorError", "StaleReading", "WithFTSensor", "WithFTSensorConfig", "WrenchReading",
]  # fmt: skip
