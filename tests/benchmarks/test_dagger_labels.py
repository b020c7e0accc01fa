"""`benchmarks/dagger_labels.py` replays labelled episodes, labels them again and refuses a replay that strays."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from lerobot_env_forcesim.env import ForceSimEnv
from noisy_expert import drive
from script_loader import load_script

SCRIPT = Path(__file__).parents[2] / "benchmarks" / "dagger_labels.py"
dagger_labels = load_script(SCRIPT)  # in this process: the replays are quick, a new interpreter is not


@pytest.fixture(scope="module")
def labels(tmp_path_factory) -> Path:
    """Two press_pump episodes of a noisy expert as the policy, labelled by the current expert."""
    folder = tmp_path_factory.mktemp("labels")
    env = ForceSimEnv("press_pump", image_size=32, expert_labels=folder)
    try:
        for seed in (4, 5):
            drive(env, seed)
    finally:
        env.close()
    return folder


def run(folder: Path, monkeypatch, capsys) -> dict:
    monkeypatch.setattr(sys, "argv", ["dagger_labels.py", str(folder)])
    dagger_labels.main()
    return json.loads(capsys.readouterr().out)


def test_labels_of_the_current_expert_are_found_again_on_the_replay(labels, monkeypatch, capsys):
    report = run(labels, monkeypatch, capsys)
    assert report["episodes"] == 2 and report["task"] == "press_pump" and report["replay_max_state_deviation"] < 1e-4
    assert report["current_expert"] == report["stored"] and report["stored"]["contact_steps"] > 10


def test_a_replay_that_strays_from_the_stored_states_is_refused(labels, tmp_path, monkeypatch, capsys):
    episode = dict(np.load(labels / "seed_4.npz"))
    episode["policy_action"] = episode["policy_action"] + np.array([0.005, 0, 0, 0, 0, 0], np.float32)
    np.savez(tmp_path / "seed_4.npz", **episode)
    with pytest.raises(SystemExit, match="seed_4.npz: the replay left the stored states"):
        run(tmp_path, monkeypatch, capsys)


def test_a_folder_without_labels_is_refused(tmp_path, monkeypatch, capsys):
    with pytest.raises(SystemExit) as exit_:
        run(tmp_path, monkeypatch, capsys)
    assert exit_.value.code == 2 and "no seed_<seed>.npz" in capsys.readouterr().err
