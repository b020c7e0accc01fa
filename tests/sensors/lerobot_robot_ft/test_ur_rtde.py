"""A UR e-series arm's wrist sensor over RTDE, against the loopback emulator: the handshake, the wrench
turned into the tool frame, a refused handshake named, a dropped connection opened again; the shared
contract is `test_source_contract.py`."""

import math
import time

import numpy as np
import pytest
from lerobot_robot_ft import ConfigError, RTDEEmulator, SensorError, URRTDEConfig
from lerobot_robot_ft.sensor import StaleReading
from lerobot_robot_ft.ur_rtde import rotation_matrix

WRENCH = (1.5, -2.25, -10.0, 0.125, -0.5, 0.03)


def connected(device, **config):
    sensor = URRTDEConfig(host=device.host, port=device.port, **config).make_sensor()
    sensor.connect()
    return sensor


def test_the_handshake_asks_for_version_2_and_the_wrench_pose_and_clock():
    with RTDEEmulator(lambda t: WRENCH) as device:
        sensor = connected(device, frame="base", frequency_hz=250)
        assert device.requests[:3] == ["V", "O", "S"]
        np.testing.assert_allclose(sensor.read().wrench, WRENCH)
        time.sleep(0.2)
        assert 25 <= sensor.received <= 60  # 250 Hz asked for (fewer on a loaded machine)
        sensor.disconnect()


def test_the_tool_frame_turns_the_base_frame_wrench_with_the_tcp_pose():
    """UR gives the TCP wrench in the base frame; a tool turned 90 degrees about z sees base x as its -y."""
    base = (2.0, 0.0, -5.0, 0.1, 0.0, 0.0)
    with RTDEEmulator(lambda t: base, pose=(0.4, 0.0, 0.3, 0.0, 0.0, math.pi / 2)) as device:
        tool = connected(device).read().wrench
    np.testing.assert_allclose(tool, (0.0, -2.0, -5.0, 0.0, -0.1, 0.0), atol=1e-9)
    turn = rotation_matrix(np.array([0.3, -0.2, 0.5]))
    np.testing.assert_allclose(turn @ turn.T, np.eye(3), atol=1e-12)  # a rotation
    np.testing.assert_allclose(rotation_matrix(np.zeros(3)), np.eye(3))


@pytest.mark.parametrize(
    ("fault", "message"),
    [({"refuse_version": True}, "refused RTDE protocol version 2"),
     ({"unknown_variable": True}, r"serves \{'actual_TCP_force': 'NOT_FOUND'.*is it an e-series controller")],
)  # fmt: skip
def test_a_refused_handshake_is_named(fault, message):
    with RTDEEmulator(lambda t: WRENCH, **fault) as device, pytest.raises(SensorError, match=message):
        connected(device)


def test_a_dropped_connection_is_opened_again_and_read():
    with RTDEEmulator(lambda t: WRENCH) as device:
        sensor = connected(device, timeout_s=0.05)
        device.drop()  # the controller restarted
        deadline = time.monotonic() + 3
        while sensor.reconnects == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        # the first reading of the new connection: on a loaded machine it may come later than the 50 ms timeout
        while True:
            try:
                reading = sensor.read()
                break
            except StaleReading:
                assert time.monotonic() < deadline + 3, "no fresh reading within 3 s of the reconnect"
                time.sleep(0.01)
        assert sensor.reconnects == 1 and device.connections == 2
        np.testing.assert_allclose(reading.wrench, WRENCH, atol=1e-9)  # the default pose: tool axes = base axes
        sensor.disconnect()


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [("frame", "flange", r"frame must be one of \['tool', 'base'\]"), ("frequency_hz", 1000, "must be <= 500"),
     ("timeout_s", float("nan"), "timeout_s must be a finite number > 0"), ("port", 0, "port must be in 1..65535")],
)  # fmt: skip
def test_bad_settings_are_refused(field, value, message):
    with pytest.raises(ConfigError, match=message):
        URRTDEConfig(**{field: value})
