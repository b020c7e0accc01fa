"""`benchmarks/dagger_labels.py` replays labelled episodes, labels them again and refuses a replay that strays."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from lerobot_env_forcesim.env import ForceSimEnv
from lerobot_env_forcesim.expert_labels import ShadowExpert

SCRIPT = Path(__file__).parents[2] / "benchmarks" / "dagger_labels.py"


@pytest.fixture(scope="module")
def labels(tmp_path_factory) -> Path:
    """Two press_pump episodes of a noisy expert as the policy, labelled by the current expert."""
    folder = tmp_path_factory.mktemp("labels")
    env = ForceSimEnv("press_pump", image_size=32, expert_labels=folder)
    try:
        for seed in (4, 5):
            rng, driver = np.random.default_rng(seed), ShadowExpert("press_pump")
            observation, _ = env.reset(seed=seed)
            driver.reset(env, observation)
            for _ in range(env.task.max_steps):
                noise = rng.normal(0, 0.001, 6) * [1, 1, 1, 0, 0, 0]
                observation, _, terminated, _, _ = env.step((driver.label(env, observation) + noise).astype(np.float32))
                if terminated:
                    break
    finally:
        env.close()
    return folder


def run(folder: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), str(folder)], capture_output=True, text=True, timeout=600,
                          check=False)  # fmt: skip


def test_labels_of_the_current_expert_are_found_again_on_the_replay(labels):
    done = run(labels)
    assert done.returncode == 0, done.stderr[-2000:]
    report = json.loads(done.stdout)
    assert report["episodes"] == 2 and report["task"] == "press_pump" and report["replay_max_state_deviation"] < 1e-4
    assert report["current_expert"] == report["stored"] and report["stored"]["contact_steps"] > 10


def test_a_replay_that_strays_from_the_stored_states_is_refused(labels, tmp_path):
    episode = dict(np.load(labels / "seed_4.npz"))
    episode["policy_action"] = episode["policy_action"] + np.array([0.005, 0, 0, 0, 0, 0], np.float32)
    np.savez(tmp_path / "seed_4.npz", **episode)
    done = run(tmp_path)
    assert done.returncode != 0 and "seed_4.npz: the replay left the stored states" in done.stderr


def test_a_folder_without_labels_is_refused(tmp_path):
    done = run(tmp_path)
    assert done.returncode == 2 and "no seed_<seed>.npz" in done.stderr
