"""``--env.type=forcesim``: LeRobot makes the env, maps its keys, and ``lerobot-eval`` runs a policy on it.

The end-to-end test records the press_pump expert, trains a tiny ``pi0_force`` with a force history and
a future-force head on it for two steps with ``lerobot-train``, and evaluates that checkpoint with
``lerobot-eval`` on the simulator (the plain policy's path, and a DAgger round's labelling and merge, are
the benchmark's tiny plan's: tests/bench/test_end_to_end.py; pi05's evaluation is its CLI test's).
"""

import json
from pathlib import Path

import draccus
import pytest
from cli import BIN, run
from lerobot.envs.factory import make_env
from lerobot.envs.utils import env_to_policy_features, prepare_canonical_observation
from lerobot_env_forcesim.lerobot_config import ForceSimEnvConfig
from lerobot_env_forcesim.record import record
from lerobot_env_forcesim.sensor import SensorModel
from offline_assets import cli_size_args, install_tokenizer, tiny_settings


def test_lerobot_makes_the_env_and_maps_its_keys_to_the_dataset_names():
    config = draccus.parse(ForceSimEnvConfig, args=["--task=wipe_board", "--image_size=64", "--sensor.force_noise=0.2"])
    features = env_to_policy_features(config)
    assert set(features) == {
        "action",
        "observation.state",
        "observation.images.front",
        "observation.images.wrist",
        "observation.force",
    }
    assert features["observation.images.front"].shape == (3, 64, 64)
    assert config.sim_settings()["kwargs"]["gym_kwargs"]["sensor"] == SensorModel(force_noise=0.2)
    envs = make_env(config, n_envs=1)
    env = envs["wipe_board"][0]  # LeRobot 0.7 keys the envs by task
    try:
        observation, _ = env.reset(seed=0)
        batch = prepare_canonical_observation(observation)  # the env already speaks the dataset's names
        assert (
            batch["observation.images.wrist"].shape == (1, 3, 64, 64) and batch["observation.images.wrist"].max() <= 1.0
        )
        assert batch["observation.state"].shape == (1, 7) and batch["observation.force"].shape == (1, 6)
        assert list(env.call("task_description")) == ["wipe the marks off the board"]  # the recorded prompt
        assert env.call("_max_episode_steps")[0] == 300
    finally:
        env.close()


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    """Two press_pump expert episodes at 64 px, which the tests here train on (read only)."""
    root = tmp_path_factory.mktemp("recorded") / "data"
    record("press_pump", 2, root, seed=0, image_size=64, progress=False)
    return root


def test_a_policy_with_a_force_history_and_a_future_force_head_trains_and_runs_in_lerobot_eval(tmp_path, recorded):
    """The windows come from the dataset in training and from the policy's own readings in closed loop."""
    install_tokenizer()
    chunk = str(tiny_settings("pi0")["chunk_size"])  # the future window is one chunk of readings
    run([str(BIN / "force-adapter-force-windows"), "--input-root", str(recorded), "--output-root",
         str(tmp_path / "windows"), "--history", "3", "--future", chunk], tmp_path)  # fmt: skip
    log = run([str(BIN / "lerobot-train"), "--policy.type=pi0_force", *cli_size_args("pi0"), "--policy.push_to_hub=false",
               "--policy.force_adapter.force_history=3", "--policy.force_adapter.future_force_coef=0.5",
               "--dataset.repo_id=local/windows", f"--dataset.root={tmp_path / 'windows'}", "--batch_size=2",
               "--steps=2", "--save_freq=2", "--log_freq=1", "--num_workers=0", "--trackio.enable=false",
               f"--output_dir={tmp_path / 'train'}"], tmp_path)  # fmt: skip
    assert "force_adapter/future_force_loss:" in log
    checkpoint = tmp_path / "train" / "checkpoints" / "000002" / "pretrained_model"
    run([str(BIN / "lerobot-eval"), f"--policy.path={checkpoint}", "--env.type=forcesim", "--env.task=press_pump",
         "--env.image_size=64", "--eval.n_episodes=1", "--eval.batch_size=1", "--policy.device=cpu",
         f"--output_dir={tmp_path / 'eval'}"], tmp_path)  # fmt: skip
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 1
