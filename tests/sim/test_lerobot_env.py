"""``--env.type=forcesim``: LeRobot makes the env, maps its keys, and ``lerobot-eval`` runs a policy on it.

The end-to-end test records the press_pump expert, trains a tiny ``pi0_force`` on it for two
steps with ``lerobot-train``, and evaluates that checkpoint with ``lerobot-eval`` on the simulator.
"""

import json
from collections.abc import Callable
from pathlib import Path

import draccus
import numpy as np
import pytest
from cli import BIN, run
from lerobot.datasets.lerobot_dataset import LeRobotDataset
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


@pytest.fixture(scope="module")
def trained(recorded, tmp_path_factory) -> Callable[[str], Path]:
    """kind -> the checkpoint of a tiny ``<kind>_force`` trained 2 steps on the recording, once a kind (read only)."""
    checkpoints: dict[str, Path] = {}

    def train(kind: str) -> Path:
        if kind not in checkpoints:
            install_tokenizer()
            folder = tmp_path_factory.mktemp(kind)
            run([str(BIN / "lerobot-train"), f"--policy.type={kind}_force", *cli_size_args(kind),
                 "--policy.push_to_hub=false", "--dataset.repo_id=local/forcesim_press_pump", f"--dataset.root={recorded}",
                 "--batch_size=2", "--steps=2", "--save_freq=2", "--num_workers=0", "--trackio.enable=false",
                 f"--output_dir={folder / 'train'}"], folder)  # fmt: skip
            checkpoints[kind] = folder / "train" / "checkpoints" / "000002" / "pretrained_model"
        return checkpoints[kind]

    return train


@pytest.mark.parametrize("kind", ["pi0", "pi05"])
def test_lerobot_eval_runs_a_policy_trained_on_recorded_episodes(tmp_path, trained, kind):
    run([str(BIN / "lerobot-eval"), f"--policy.path={trained(kind)}", "--env.type=forcesim", "--env.task=press_pump",
         "--env.image_size=64", "--eval.n_episodes=1", "--eval.batch_size=1", "--policy.device=cpu",
         f"--output_dir={tmp_path / 'eval'}"], tmp_path)  # fmt: skip
    info = json.loads((tmp_path / "eval" / "eval_info.json").read_text())
    assert info["overall"]["n_episodes"] == 1 and info["overall"]["pc_success"] in (0.0, 100.0)
    videos = list((tmp_path / "eval" / "videos").rglob("*.mp4"))
    assert len(videos) == 1 and videos[0].stat().st_size > 1000
    assert 0.0 <= info["overall"]["avg_sum_reward"] <= 1.0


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


def test_a_dagger_round_through_the_clis_labels_a_policys_episodes_and_merges_them_with_the_recording(
    tmp_path, recorded, trained
):
    """lerobot-eval with --env.expert_labels, forcesim-labelled-dataset, then lerobot-edit-dataset's merge with the
    recording: one LeRobotDataset of the recording's features, the labels its actions."""
    (tmp_path / "labels").mkdir()
    run([str(BIN / "lerobot-eval"), f"--policy.path={trained('pi0')}",
         "--env.type=forcesim", "--env.task=press_pump", "--env.image_size=64", f"--env.expert_labels={tmp_path / 'labels'}",
         "--eval.n_episodes=2", "--eval.batch_size=2", "--seed=500", "--policy.device=cpu",
         f"--output_dir={tmp_path / 'eval'}"], tmp_path)  # fmt: skip
    assert sorted(p.name for p in (tmp_path / "labels").iterdir()) == ["seed_500.npz", "seed_501.npz"]
    run([str(BIN / "forcesim-labelled-dataset"), "--labels", str(tmp_path / "labels"), "--root", str(tmp_path / "labelled")],
        tmp_path)  # fmt: skip
    run([str(BIN / "lerobot-edit-dataset"), "--new_repo_id=local/aggregated", f"--new_root={tmp_path / 'aggregated'}",
         "--operation.type=merge", "--operation.repo_ids=['local/forcesim_press_pump', 'local/forcesim_press_pump_labelled']",
         f"--operation.roots=['{recorded}', '{tmp_path / 'labelled'}']"], tmp_path)  # fmt: skip
    merged = LeRobotDataset("local/aggregated", root=tmp_path / "aggregated")
    demonstrations = LeRobotDataset("local/forcesim_press_pump", root=recorded)
    labels = [np.load(tmp_path / "labels" / f"seed_{seed}.npz")["action"] for seed in (500, 501)]
    assert merged.meta.total_episodes == 4 and len(merged) == len(demonstrations) + sum(map(len, labels))
    # the merge keeps the recording's episodes first, then the labelled ones
    first_labelled = merged[len(demonstrations)]
    np.testing.assert_array_equal(first_labelled["action"].numpy(), labels[0][0])
    assert first_labelled["observation.images.front"].shape == (3, 64, 64)
