"""The README's "On a real robot" steps, in order and as commands, with the simulator as the arm and
the sensor: ``lerobot-record`` -> ``force-adapter-split-force`` -> ``force-adapter-build-tokenizer`` ->
``lerobot-train`` (``pi0_force``) -> ``lerobot-rollout``."""

import json

from cli import BIN, run
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from offline_assets import cli_size_args

ROBOT = [  # the arm and its wrist sensor, as in each command below
    "--robot.type=with_ft_sensor", "--robot.max_age_s=1", "--robot.robot.type=forcesim",
    "--robot.robot.task=press_pump", "--robot.robot.image_size=32", "--robot.robot.episode_time_s=2",
    "--robot.sensor.type=forcesim",
]  # fmt: skip


def test_record_split_train_and_roll_out_on_the_simulated_robot(tmp_path):
    home = {"cwd": tmp_path}
    calibration = [f"--robot.calibration_dir={tmp_path}", f"--robot.robot.calibration_dir={tmp_path}"]
    run([
        str(BIN / "lerobot-record"), *ROBOT, *calibration, "--teleop.type=forcesim_expert",
        f"--teleop.calibration_dir={tmp_path}", "--dataset.repo_id=local/press_pump_hw",
        f"--dataset.root={tmp_path / 'recorded'}", "--dataset.fps=20", "--dataset.episode_time_s=2",
        "--dataset.reset_time_s=0", "--dataset.num_episodes=2", "--dataset.single_task=press the pump",
        "--dataset.push_to_hub=false", "--dataset.video=false", "--play_sounds=false",
    ], **home)  # fmt: skip
    run([str(BIN / "force-adapter-split-force"), "--input-root", str(tmp_path / "recorded"),
         "--output-root", str(tmp_path / "press_pump"), "--force-slice", "7:13"], **home)  # fmt: skip
    dataset = LeRobotDataset("local/press_pump", root=tmp_path / "press_pump")
    assert dataset.meta.features["observation.state"]["shape"] == (7,)
    assert dataset.meta.features["observation.force"]["shape"] == (6,) and dataset.meta.total_episodes == 2
    run([str(BIN / "force-adapter-build-tokenizer"), "--dataset-root", str(tmp_path / "press_pump"),
         "--output", str(tmp_path / "tokenizer")], **home)  # fmt: skip
    run([
        str(BIN / "lerobot-train"), "--policy.type=pi0_force", *cli_size_args("pi0"),
        f"--policy.tokenizer={tmp_path / 'tokenizer'}", "--policy.push_to_hub=false",
        "--dataset.repo_id=local/press_pump", f"--dataset.root={tmp_path / 'press_pump'}", "--batch_size=2",
        "--steps=2", "--save_freq=2", "--num_workers=0", "--trackio.enable=false", f"--output_dir={tmp_path / 'train'}",
    ], **home)  # fmt: skip
    checkpoint = tmp_path / "train" / "checkpoints" / "last" / "pretrained_model"
    log = run([
        str(BIN / "lerobot-rollout"), "--strategy.type=base", f"--policy.path={checkpoint}", *ROBOT, *calibration,
        "--robot.rollout_names=true", f"--robot.robot.metrics_path={tmp_path / 'episodes.jsonl'}",
        "--task=press the pump", "--fps=20", "--duration=5", "--return_to_initial_position=false",
        "--play_sounds=false", "--inference.type=sync",
    ], **home)  # fmt: skip
    episodes = [json.loads(line) for line in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    assert len(episodes) >= 2 and episodes[0]["steps"] >= 5  # the trained policy moved the arm
    assert "forcesim press_pump episode 0 (seed 0):" in log  # each episode's outcome is reported
    assert "taking its last 6 as the force" in log  # the wrench reached the policy through the state
