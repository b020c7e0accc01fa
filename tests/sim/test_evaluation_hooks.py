"""What evaluations need from the env: a metrics line per finished episode, and the force taken away."""

import json
import pickle

import gymnasium as gym
import numpy as np
import pytest
from lerobot.envs.factory import make_env
from lerobot_env_forcesim import gym_id
from lerobot_env_forcesim.env import ForceSimEnv
from lerobot_env_forcesim.experts import make_expert, run_episode
from lerobot_env_forcesim.lerobot_config import ForceSimEnvConfig
from lerobot_env_forcesim.tasks import make_task


def test_each_finished_episode_appends_one_line_keyed_by_its_seed(tmp_path):
    path = tmp_path / "metrics.jsonl"
    env = gym.make(gym_id("press_pump"), image_size=32, metrics_path=path)
    try:
        infos = [run_episode(env.unwrapped, make_expert("press_pump"), seed) for seed in (3, 4)]
        env.reset(seed=9)  # a time-limited episode: the line is written at its last step
        for _ in range(env.spec.max_episode_steps):
            *_, terminated, truncated, _ = env.step(np.zeros(6))
            if terminated or truncated:
                break
        assert truncated and not terminated
        env.step(np.zeros(6))  # stepping on after the end writes nothing more
    finally:
        env.close()
    rows = [json.loads(line) for line in path.read_text().splitlines()]
    assert [row["seed"] for row in rows] == [3, 4, 9]
    for row, info in zip(rows, infos):
        assert row["is_success"] == info["is_success"] is True and row["peak_force"] == info["peak_force"]
        assert row["task"] == "press_pump" and row["time_s"] == row["steps"] / 20 and row["max_stroke_fraction"] >= 0.95
        assert 1.0 < row["mean_contact_force"] <= row["peak_force"]
    assert rows[2]["is_success"] is False and rows[2]["steps"] == 200 and rows[2]["mean_contact_force"] == 0.0


def test_the_force_observation_can_be_zeroed_or_replaced_without_changing_the_physics(tmp_path):
    traces = np.arange(2 * 3 * 6, dtype=np.float32).reshape(2, 3, 6)
    np.save(tmp_path / "traces.npy", traces)
    runs = {}
    for override in (None, "zero", str(tmp_path / "traces.npy")):
        env = ForceSimEnv("press_pump", image_size=32, cameras=(), force_override=override)
        observation, _ = env.reset(seed=5)
        forces, poses = [observation["force"]], []
        for _ in range(4):
            observation, *_, info = env.step(np.array([0, 0, -0.01, 0, 0, 0]))
            forces.append(observation["force"])
            poses.append(observation["agent_pos"])
        runs[override] = (np.array(forces), np.array(poses), info["peak_force"])
        env.close()
    assert np.array_equal(runs["zero"][0], np.zeros((5, 6)))
    assert np.array_equal(runs[str(tmp_path / "traces.npy")][0], traces[5 % 2][[0, 1, 2, 2, 2]])
    for override in ("zero", str(tmp_path / "traces.npy")):
        assert np.array_equal(runs[override][1], runs[None][1]) and runs[override][2] == runs[None][2]
    assert np.abs(runs[None][0]).max() > 0


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("ones", "force_override must be 'zero' or an existing .npy file"),
        ("bad_shape", r"must hold \[episodes, steps, 6\]"),
    ],
)
def test_bad_force_overrides_are_refused(tmp_path, override, message):
    np.save(tmp_path / "bad_shape.npy", np.zeros((2, 3, 5)))
    with pytest.raises(ValueError, match=message):
        ForceSimEnv(
            "press_pump",
            cameras=(),
            force_override=str(tmp_path / f"{override}.npy") if override == "bad_shape" else override,
        )


def test_the_lerobot_config_passes_the_evaluation_options_and_tasks_pickle():
    config = ForceSimEnvConfig(task="wipe_board", metrics_path="/m.jsonl", force_override="zero")
    assert config.gym_kwargs["metrics_path"] == "/m.jsonl" and config.gym_kwargs["force_override"] == "zero"
    task = pickle.loads(pickle.dumps(make_task("insert_plug", "tight")))  # AsyncVectorEnv's env.call("task")
    assert task.name == "insert_plug" and task.variant == "tight"


@pytest.mark.parametrize(
    ("settings", "message"),
    [({"task": "peel"}, r"--env.task must be one of \['insert_plug', 'press_pump', 'press_pump_v1', 'wipe_board'\], got 'peel'"),
     ({"task": "press_pump", "variant": "tight"}, r"--env.variant must be one of \['default', 'high', 'occluded'\]")],
)  # fmt: skip
def test_an_unknown_task_or_variant_lists_the_known_ones(settings, message):
    with pytest.raises(ValueError, match=message):
        _ = ForceSimEnvConfig(**settings).gym_id


def test_vector_envs_report_success_as_bools_when_one_episode_ends_early():
    """A numpy bool in info made gymnasium pad the other envs with None, which crashed lerobot-eval."""
    env = make_env(ForceSimEnvConfig(task="insert_plug", image_size=32), n_envs=2)["insert_plug"][0]
    try:
        env.reset(seed=[1, 2])
        action = np.zeros((2, 6), np.float32)
        action[0, 2] = -0.01  # env 0 drives the plug into the cover until the force limit ends its episode
        for _ in range(120):
            *_, terminated, _, info = env.step(action)
            if terminated.any():
                break
        assert terminated.tolist() == [True, False]
        assert info["is_success"].dtype == np.bool_ and info["is_success"].tolist() == [False, False]
    finally:
        env.close()
