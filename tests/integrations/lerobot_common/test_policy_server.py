"""Async inference: LeRobot's policy server (through ``force-adapter-policy-server``'s set-up) serving a
``pi0_force`` checkpoint to LeRobot's robot client driving the simulator with its wrist sensor, on the loopback."""

import threading
import time
from concurrent import futures

import grpc
import numpy as np
import pytest
from cli import free_port
from lerobot.async_inference.configs import PolicyServerConfig, RobotClientConfig
from lerobot.async_inference.constants import SUPPORTED_POLICIES
from lerobot.async_inference.policy_server import PolicyServer
from lerobot.async_inference.robot_client import RobotClient
from lerobot.transport import services_pb2_grpc
from lerobot_env_forcesim.ft_sensor import ForceSimSensorConfig
from lerobot_env_forcesim.robot import ForceSimRobotConfig
from lerobot_policy_pi0_force.modeling_pi0_force import PI0ForcePolicy
from lerobot_robot_ft import AXES, WithFTSensorConfig
from sim_policy import save_sim_policy

from force_adapter_lerobot.policy_server import allow_force_aware_policies, force_aware_policy_types


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    return save_sim_policy(tmp_path_factory.mktemp("pi0_force"))


def test_the_server_accepts_the_force_aware_types():
    assert "pi0_force" in force_aware_policy_types() and "pi0" not in force_aware_policy_types()
    allow_force_aware_policies()
    assert "pi0_force" in SUPPORTED_POLICIES


def test_chunks_are_served_actions_applied_and_the_force_carried_to_the_server(checkpoint, tmp_path, monkeypatch):
    allow_force_aware_policies()
    served_forces, sent_forces = [], []
    predict = PI0ForcePolicy.predict_action_chunk

    def recording_predict(self, batch, **kwargs):  # what the server's policy is given, after the processors
        served_forces.append(batch["observation.force"].clone())
        return predict(self, batch, **kwargs)

    monkeypatch.setattr(PI0ForcePolicy, "predict_action_chunk", recording_predict)
    port = free_port()
    server = PolicyServer(PolicyServerConfig(host="127.0.0.1", port=port, fps=20))
    grpc_server = grpc.server(futures.ThreadPoolExecutor(max_workers=4))
    services_pb2_grpc.add_AsyncInferenceServicer_to_server(server, grpc_server)
    grpc_server.add_insecure_port(f"127.0.0.1:{port}")
    grpc_server.start()
    arm = ForceSimRobotConfig(task="press_pump", image_size=32, fps=20, calibration_dir=tmp_path)
    robot = WithFTSensorConfig(robot=arm, sensor=ForceSimSensorConfig(), calibration_dir=tmp_path, max_age_s=1.0)
    client = RobotClient(RobotClientConfig(
        policy_type="pi0_force", pretrained_name_or_path=str(checkpoint), robot=robot, actions_per_chunk=4,
        server_address=f"127.0.0.1:{port}", task="press the pump", fps=20, chunk_size_threshold=0.5,
    ))  # fmt: skip
    observe = client.robot.get_observation

    def recording_observe():  # what the client's robot observed
        observation = observe()
        sent_forces.append(np.array([observation[f"force.{axis}"] for axis in AXES]))
        return observation

    client.robot.get_observation = recording_observe

    def stop_after_12_steps() -> None:
        deadline = time.monotonic() + 120
        while client.robot.robot.env.steps < 12 and time.monotonic() < deadline:
            time.sleep(0.05)
        client.shutdown_event.set()  # ends the control loop; the robot is closed in the thread that opened it

    receiver = threading.Thread(target=client.receive_actions, daemon=True)
    try:
        assert client.start()
        receiver.start()
        threading.Thread(target=stop_after_12_steps, daemon=True).start()
        client.control_loop(task="press the pump")  # in this thread, as LeRobot's client runs it (EGL rendering)
        steps = client.robot.robot.env.steps
    finally:
        client.stop()
        if receiver.is_alive():
            receiver.join(timeout=10)
        grpc_server.stop(0)
    assert steps >= 12  # actions from served chunks moved the simulated arm
    assert served_forces and sent_forces
    sent = np.stack(sent_forces)
    for force in served_forces:  # each force the policy got is one the client's sensor read
        assert force.shape == (1, 6)
        assert np.abs(sent - force.numpy()).max(axis=1).min() < 1e-5
