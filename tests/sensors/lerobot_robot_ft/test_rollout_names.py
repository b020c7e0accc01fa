"""`RolloutNames` and ``--robot.rollout_names``: every scalar named as ``lerobot-rollout`` keeps it."""

import numpy as np
import pytest
from fake_arm import NAMES, WRENCH, robot_from_flags
from lerobot_robot_ft import NetFTEmulator
from lerobot_robot_ft.rollout_names import RolloutNames

FEATURES = {"x": float, "shoulder.pos": float, "wheel.vel": float, "front": (8, 8, 3), "dz": float}


def test_other_scalars_gain_the_suffix_in_order_and_cameras_and_kept_names_do_not():
    names = RolloutNames.of(FEATURES)
    assert list(names.features(FEATURES)) == ["x.pos", "shoulder.pos", "wheel.vel", "front", "dz.pos"]
    assert names.features(FEATURES)["front"] == (8, 8, 3)
    image = np.zeros((8, 8, 3))
    out = names.outgoing({"x": 1.0, "shoulder.pos": 2.0, "front": image})
    assert out["x.pos"] == 1.0 and out["shoulder.pos"] == 2.0 and out["front"] is image


def test_actions_come_back_under_the_robots_own_names():
    names = RolloutNames.of({"dx": float, "dy": float, "grip.pos": float})
    assert names.incoming({"dx.pos": 0.1, "dy.pos": -0.2, "grip.pos": 1.0}) == {"dx": 0.1, "dy": -0.2, "grip.pos": 1.0}


@pytest.mark.parametrize("action", [{"dx": 0.1}, {"x.pos": 0.3}, {"dx.pos": 0.1, "dx.vel": 0.0}])
def test_an_action_name_that_is_not_an_exposed_one_is_refused(action):
    names = RolloutNames.of({"dx": float})
    with pytest.raises(KeyError, match=r"unknown action names .*this robot's actions are \['dx.pos'\]"):
        names.incoming(action)


def test_the_wrapper_exposes_the_wrench_and_the_robots_scalars_under_rollout_names(tmp_path):
    with NetFTEmulator(wrench=lambda t: WRENCH) as device:
        robot = robot_from_flags(
            device, tmp_path, '--robot.robot.observe=["x", "shoulder.pos"]', "--robot.rollout_names=true",
            "--robot.tare_on_connect=false",
        )  # fmt: skip
        exposed = [f"{name}.pos" for name in NAMES]
        assert list(robot.observation_features) == ["x.pos", "shoulder.pos", *exposed]
        assert list(robot.action_features) == ["shoulder.pos", "elbow.pos"]  # already kept: unchanged
        robot.connect()
        try:
            observation = robot.get_observation()
            assert list(observation) == list(robot.observation_features)
            np.testing.assert_allclose([observation[name] for name in exposed], WRENCH, atol=1e-6)
            assert observation["x.pos"] == 0.5
            assert robot.send_action({"shoulder.pos": 0.1, "elbow.pos": 0.2}) == {"shoulder.pos": 0.1, "elbow.pos": 0.2}
            assert robot.robot.sent[-1] == {"shoulder.pos": 0.1, "elbow.pos": 0.2}
            with pytest.raises(KeyError, match="unknown action names"):
                robot.send_action({"x.pos": 0.0})
        finally:
            robot.disconnect()
