"""The wrist F/T sensor: a static press reads the force the impedance spring applies; the sensor model."""

import numpy as np
import pytest
from lerobot_env_forcesim.env import ForceSimEnv
from lerobot_env_forcesim.sensor import SensorModel, WrenchSensor


def test_a_static_press_reads_the_commanded_force():
    env = ForceSimEnv("wipe_board", variant="flat", image_size=64, sensor=SensorModel.ideal())
    try:
        observation, _ = env.reset(seed=0)
        assert np.abs(observation["force"]).max() < 0.05  # tared in free space
        surface = env.task.perceived_target()[2] - env.task.seen_height_error
        above = np.array([*env.task.centre[:2], surface + 0.01])
        for _ in range(60):
            observation, *_ = env.step(np.r_[np.clip(above - env.target_pos, -0.01, 0.01), 0, 0, 0])
        for _ in range(4):  # setpoint 6 mm below the surface: ~9 N at 1500 N/m
            observation, *_ = env.step(np.r_[0, 0, -0.004, 0, 0, 0])
        for _ in range(20):
            observation, *_ = env.step(np.zeros(6))
        depth = observation["agent_pos"][2] - env.target_pos[2]
        assert 0.005 < depth < 0.008
        np.testing.assert_allclose(observation["force"][2], 1500.0 * depth, rtol=0.03)
        # sideways: only the friction holding the pad against a sub-millimetre lateral setpoint error
        assert np.abs(observation["force"][:2]).max() < 1.0 and np.abs(observation["force"][3:]).max() < 0.1
        for _ in range(15):  # far deeper: the controller's error clip bounds the spring force
            observation, *_ = env.step(np.r_[0, 0, -0.004, 0, 0, 0])
        for _ in range(20):
            observation, *_ = env.step(np.zeros(6))
        assert observation["agent_pos"][2] - env.target_pos[2] > 0.035
        np.testing.assert_allclose(observation["force"][2], 1500.0 * 0.03, rtol=0.03)
    finally:
        env.close()


def test_sensor_model_noise_drift_and_saturation():
    model = SensorModel(
        force_noise=0.1, torque_noise=0.0, force_drift=0.0, torque_drift=0.0, force_range=5.0, torque_range=1.0
    )
    sensor = WrenchSensor(model, np.random.default_rng(0))
    sensor.reset(np.array([1.0, 0, 0, 0, 0, 0]))
    readings = np.stack([sensor.read(np.array([1.0, 2.0, 9.0, 0.5, 3.0, 0.0])) for _ in range(2000)])
    np.testing.assert_allclose(readings[:, 0].mean(), 0.0, atol=0.01)  # tared
    np.testing.assert_allclose(readings[:, 0].std(), 0.1, rtol=0.1)
    assert (readings[:, 2] == 5.0).all() and (readings[:, 4] == 1.0).all()  # saturated
    assert (readings[:, 3] == 0.5).all()  # no torque noise
    drifting = WrenchSensor(SensorModel(0, 0, 0.01, 0, 100, 100), np.random.default_rng(1))
    drifting.reset(np.zeros(6))
    walk = np.stack([drifting.read(np.zeros(6)) for _ in range(400)])
    assert walk[:, :3].std() > 0.02 and (walk[:, 3:] == 0).all()


@pytest.mark.parametrize("field", ["force_noise", "torque_drift", "force_range"])
def test_bad_sensor_settings_are_refused(field):
    with pytest.raises(ValueError, match=f"SensorModel.{field} must be"):
        SensorModel(**{field: -1.0})
