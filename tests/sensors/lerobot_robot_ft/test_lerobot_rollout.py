"""``lerobot-rollout`` (LeRobot's own command, sync and RTC) running a ``pi0_force`` checkpoint on the
simulated robot with its wrist sensor, as on hardware: actions applied, the sensor's wrench carried to
the policy, each episode's outcome written."""

import json

import pytest
from sim_policy import assert_each_force_given_was_sensed, record_forces, run_lerobot_rollout, save_sim_policy

# Episodes of 5 control steps: a loaded machine that steps the RTC rollout at 2 a second still ends two in 6 s.
EPISODE_S, DURATION_S, FPS = 0.25, 6.0, 20


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory):
    return save_sim_policy(tmp_path_factory.mktemp("pi0_force"))


def rollout_argv(checkpoint, tmp_path, *inference: str) -> list[str]:
    """The command a user runs (README, "On a real robot"), with the simulator for the arm and the sensor."""
    return [
        "lerobot-rollout", "--strategy.type=base", f"--policy.path={checkpoint}", "--policy.device=cpu",
        "--robot.type=with_ft_sensor", "--robot.rollout_names=true", "--robot.max_age_s=1",
        f"--robot.calibration_dir={tmp_path}", "--robot.robot.type=forcesim", "--robot.robot.task=press_pump",
        "--robot.robot.image_size=32", f"--robot.robot.episode_time_s={EPISODE_S}", "--robot.robot.real_time=false",
        f"--robot.robot.metrics_path={tmp_path / 'episodes.jsonl'}", f"--robot.robot.calibration_dir={tmp_path}",
        "--robot.sensor.type=forcesim", "--task=press the pump", f"--fps={FPS}", f"--duration={DURATION_S}",
        "--return_to_initial_position=false", "--play_sounds=false", *inference,
    ]  # fmt: skip


@pytest.mark.parametrize(
    "inference",
    [  # RTC infers again once the queue holds queue_threshold actions or fewer: below the chunk of 4, or it never rests
        ("--inference.type=sync",),
        ("--inference.type=rtc", "--inference.rtc.execution_horizon=4", "--inference.queue_threshold=2"),
    ],
    ids=["sync", "rtc"],
)
def test_lerobot_rollout_drives_the_simulator_with_the_force_the_sensor_read(
    checkpoint, tmp_path, monkeypatch, inference
):
    given, observed = record_forces(monkeypatch)
    run_lerobot_rollout(monkeypatch, rollout_argv(checkpoint, tmp_path, *inference))

    episodes = [json.loads(line) for line in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    assert len(episodes) >= 2  # each ended one written: its time ran out, or the rollout's end cut it
    assert [e["seed"] for e in episodes] == list(range(len(episodes)))
    assert all(isinstance(e["is_success"], bool) and e["task"] == "press_pump" for e in episodes)
    assert episodes[0]["steps"] == EPISODE_S * FPS  # its time on the control-step clock, all of it moved by the policy
    assert_each_force_given_was_sensed(given, observed)
