"""`FakeArm` (``fake_arm``): a two-joint LeRobot robot without hardware, to wrap in tests."""

from dataclasses import dataclass

from lerobot.robots import Robot, RobotConfig

JOINTS = ("shoulder.pos", "elbow.pos")


@RobotConfig.register_subclass("fake_arm")
@dataclass(kw_only=True)
class FakeArmConfig(RobotConfig):
    observe: tuple[str, ...] = JOINTS


class FakeArm(Robot):
    config_class = FakeArmConfig
    name = "fake_arm"

    def __init__(self, config: FakeArmConfig) -> None:
        super().__init__(config)
        self.config = config
        self.connected = False
        self.sent: list[dict] = []

    @property
    def observation_features(self) -> dict:
        return dict.fromkeys(self.config.observe, float)

    @property
    def action_features(self) -> dict:
        return dict.fromkeys(JOINTS, float)

    @property
    def is_connected(self) -> bool:
        return self.connected

    @property
    def is_calibrated(self) -> bool:
        return True

    def connect(self, calibrate: bool = True) -> None:
        self.connected = True

    def calibrate(self) -> None: ...

    def configure(self) -> None: ...

    def get_observation(self) -> dict:
        return {name: 0.5 * (i + 1) for i, name in enumerate(self.config.observe)}

    def send_action(self, action: dict) -> dict:
        self.sent.append(action)
        return action

    def disconnect(self) -> None:
        self.connected = False
