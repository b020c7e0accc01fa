"""Force/torque sensors for robots: what a policy's ``observation.force`` is read from on hardware.

`ForceTorqueSensor` is the interface (connect, read the latest wrench, tare, disconnect); `NetFTSensor`
speaks ATI's Net F/T raw-data-transfer protocol over UDP; `NetFTEmulator` plays the device on the
loopback, for tests and for trying the driver without one.
"""

from .netft import NetFTConfig, NetFTSensor
from .netft_emulator import NetFTEmulator
from .sensor import ForceTorqueSensor, SensorError, StaleReading, WrenchReading

__all__ = [
    "ForceTorqueSensor", "NetFTConfig", "NetFTEmulator", "NetFTSensor", "SensorError", "StaleReading", "WrenchReading",
]  # fmt: skip
