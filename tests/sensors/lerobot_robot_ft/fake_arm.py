"""`FakeArm` (``fake_arm``) and `FakeLeader` (``fake_leader``): a two-joint robot and its teleoperator
without hardware, to wrap and record with in tests."""

from dataclasses import dataclass

from lerobot.robots import Robot, RobotConfig
from lerobot.teleoperators import Teleoperator, TeleoperatorConfig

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


@TeleoperatorConfig.register_subclass("fake_leader")
@dataclass(kw_only=True)
class FakeLeaderConfig(TeleoperatorConfig):
    pass


class FakeLeader(Teleoperator):
    config_class = FakeLeaderConfig
    name = "fake_leader"
    actions_given = 0  # by every instance: lets a test make the contact begin after a few frames

    def __init__(self, config: FakeLeaderConfig) -> None:
        super().__init__(config)
        self.connected = False

    @property
    def action_features(self) -> dict:
        return dict.fromkeys(JOINTS, float)

    @property
    def feedback_features(self) -> dict:
        return {}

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

    def get_action(self) -> dict:
        FakeLeader.actions_given += 1
        return {"shoulder.pos": 0.1, "elbow.pos": -0.1}

    def send_feedback(self, feedback: dict) -> None: ...

    def disconnect(self) -> None:
        self.connected = False
