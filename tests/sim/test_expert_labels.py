"""Expert labels of the states a policy visits: the shadowing expert, the env's per-episode files, the dataset."""

import numpy as np
import pytest
from lerobot.datasets.lerobot_dataset import LeRobotDataset
from lerobot_env_forcesim.env import ACTION_LIMIT, ForceSimEnv
from lerobot_env_forcesim.expert_labels import ShadowExpert, labelled_dataset, main
from lerobot_env_forcesim.experts import make_expert, run_episode
from noisy_expert import drive

CAMERA_KEYS = ["observation.images.front", "observation.images.wrist"]


# press_pump's on-the-head rule on 20 seeds: a looser one fired on 5 of them while the tool settled below hovering
@pytest.mark.parametrize(
    ("task", "seed"), [("insert_plug", 3), *(("press_pump", s) for s in range(20)), ("wipe_board", 3)]
)
def test_shadowing_the_experts_own_episode_labels_every_step_with_its_action(make_env, task, seed):
    env = make_env(task, cameras=())
    shadow, actions, labels = ShadowExpert(task), [], []

    def compare(observation, action):
        if not actions:
            shadow.reset(env, observation)
        labels.append(shadow.label(env, observation))
        actions.append(action)

    info = run_episode(env, make_expert(task), seed=seed, on_step=compare)
    assert info["is_success"] and len(labels) > 20
    np.testing.assert_allclose(np.stack(labels), np.stack(actions), atol=1e-6)


def test_a_label_is_the_experts_move_from_the_envs_setpoint_not_its_own(make_env):
    env = make_env("press_pump", cameras=())
    observation, _ = env.reset(seed=1)
    own, shadow = make_expert("press_pump"), ShadowExpert("press_pump")
    own.reset(env, observation)
    shadow.reset(env, observation)
    above = env.perceived_target() + np.array([0, 0, 0.012])  # where the expert's approach goes
    while np.linalg.norm(env.target_pos - above) > 0.008:  # the expert drives most of its approach
        observation, *_ = env.step(own.act(observation))
    observation, *_ = env.step(np.array([0.004, -0.004, 0.004, 0, 0, 0], np.float32))  # then someone else moves it
    label = shadow.label(env, observation)
    np.testing.assert_allclose(label[:3], above - env.target_pos, atol=1e-6)
    np.testing.assert_allclose(own.act(observation)[:3] - label[:3], [0.004, -0.004, 0.004], atol=1e-6)


def test_on_the_head_the_shadow_presses_until_the_stroke_is_done_however_the_policy_got_there(make_env):
    """A policy that comes down 20 mm beside the hover point and lifts mid-stroke: every label on the head says
    press (the phase machine alone said "back to the hover point"); once the stroke is done, lift off."""
    env = make_env("press_pump", cameras=())
    observation, _ = env.reset(seed=1)
    shadow = ShadowExpert("press_pump")
    shadow.reset(env, observation)
    goal = env.perceived_target() + np.array([0.02, 0, -0.03])  # the expert presses through from 30 mm off
    on_head, lifted = [], False
    for _ in range(150):
        label = shadow.label(env, observation)
        if observation["force"][2] > 1.0:
            on_head.append(label[:3])
        if env.task.pressed >= 0.95:
            break
        speed = 0.01 if env.target_pos[2] > goal[2] + 0.06 else 0.002  # fast from the start 40 cm up, then slow
        move = np.clip(goal - env.target_pos, -speed, speed)
        if env.task.pressed > 0.4 and not lifted:
            move, lifted = np.array([0, 0, 0.002]), True
        observation, *_ = env.step(np.concatenate([move, np.zeros(3)]).astype(np.float32))
    assert env.task.pressed >= 0.95 and lifted and len(on_head) > 5
    np.testing.assert_allclose(np.stack(on_head), [[0, 0, -0.001]] * len(on_head), atol=1e-6)
    late = ShadowExpert("press_pump")  # one that starts shadowing now, in its approach phase
    late.reset(env, observation)
    assert late.label(env, observation)[2] == pytest.approx(ACTION_LIMIT[2])  # lift off, as fast as allowed


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_expert_presses_the_head_through_from_the_on_head_distance_off_its_axis(make_env, seed):
    env = make_env("press_pump", cameras=())
    expert = make_expert("press_pump")
    observation, _ = env.reset(seed=seed)
    expert.reset(env, observation)
    expert.target = expert.target + expert.ON_HEAD * np.array([np.cos(seed), np.sin(seed), 0])
    for _ in range(env.task.max_steps):
        observation, _, terminated, _, info = env.step(expert.act(observation))
        if terminated:
            break
    assert info["is_success"]


@pytest.fixture(scope="module")
def labelled(tmp_path_factory):
    """Two seeded press_pump episodes of a noisy driver, labelled; a third, unseeded, cut short."""
    folder = tmp_path_factory.mktemp("labels")
    env = ForceSimEnv("press_pump", image_size=32, expert_labels=folder)
    try:
        taken = {seed: drive(env, seed) for seed in (7, 8)}
        env.reset()  # no seed, as a vector env's own reset: not labelled
        env.step(np.zeros(6, np.float32))
        env.end_episode()
    finally:
        env.close()
    return folder, taken


def test_each_seeded_episode_is_written_with_its_observations_the_policys_actions_and_the_labels(labelled):
    folder, taken = labelled
    assert sorted(p.name for p in folder.iterdir()) == ["seed_7.npz", "seed_8.npz"]
    episode = np.load(folder / "seed_7.npz")
    steps = len(taken[7])
    assert episode["images.front"].shape == episode["images.wrist"].shape == (steps, 32, 32, 3)
    assert episode["state"].shape == (steps, 7) and episode["force"].shape == (steps, 6)
    np.testing.assert_array_equal(episode["policy_action"], taken[7])
    assert episode["action"].shape == (steps, 6) and not np.array_equal(episode["action"], episode["policy_action"])
    assert np.abs(episode["action"] - episode["policy_action"]).max() < 0.02  # a near-expert driver, near-expert labels
    assert (int(episode["seed"]), str(episode["task"]), int(episode["fps"])) == (7, "press_pump", 20)
    assert episode["force"][:, 2].max() > 5.0  # the press is in the labelled states


def test_an_episode_cut_short_is_written_unfinished_and_a_seed_is_labelled_once(tmp_path):
    env = ForceSimEnv("press_pump", image_size=32, expert_labels=tmp_path)
    try:
        drive(env, seed=3, steps=5)
        env.end_episode()
        episode = np.load(tmp_path / "seed_3.npz")
        assert len(episode["action"]) == 5 and not bool(episode["success"])
        drive(env, seed=3, steps=2)
        with pytest.raises(FileExistsError, match="seed_3.npz exists: label each seed once"):
            env.end_episode()
    finally:
        env.close()
    assert len(np.load(tmp_path / "seed_3.npz")["action"]) == 5 and sorted(p.name for p in tmp_path.iterdir()) == [
        "seed_3.npz"
    ]


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"expert_labels": "missing"}, "expert_labels must be an existing folder, got 'missing'"),
        ({"force_override": "zero"}, r"expert_labels needs the true force reading .*force_override='zero'"),
        ({"cameras": ("front",)}, r"and the cameras \['front', 'wrist'\]; got .*cameras=\['front'\]"),
    ],
)
def test_labels_refuse_a_missing_folder_an_overridden_force_or_missing_cameras(tmp_path, kwargs, message):
    with pytest.raises(ValueError, match=message):
        ForceSimEnv("press_pump", image_size=32, **{"expert_labels": tmp_path, **kwargs})


def test_the_labelled_episodes_make_a_dataset_of_the_expert_actions(labelled, tmp_path):
    folder, taken = labelled
    labelled_dataset(folder, tmp_path / "data")
    dataset = LeRobotDataset("local/forcesim_press_pump_labelled", root=tmp_path / "data")
    assert dataset.meta.total_episodes == 2 and dataset.meta.total_frames == len(taken[7]) + len(taken[8])
    frames = dataset.hf_dataset.with_format("numpy")
    np.testing.assert_array_equal(np.stack(frames["action"])[: len(taken[7])], np.load(folder / "seed_7.npz")["action"])
    assert dataset[0]["task"] == "press the pump head all the way down and release it"
    assert dataset.meta.features["observation.force"]["names"] == ["fx", "fy", "fz", "tx", "ty", "tz"]


def test_images_make_the_labelled_dataset_of_a_decoded_recording(labelled, tmp_path, capsys):
    folder, taken = labelled
    assert main(["--labels", str(folder), "--root", str(tmp_path / "images"), "--images"]) == 0
    dataset = LeRobotDataset("local/forcesim_press_pump_labelled", root=tmp_path / "images")
    assert dataset.meta.video_keys == [] and dataset.meta.image_keys == CAMERA_KEYS
    assert {key: dataset.meta.features[key]["dtype"] for key in CAMERA_KEYS} == dict.fromkeys(CAMERA_KEYS, "image")
    frame = dataset[len(taken[7])]  # the second episode's first frame: the stored image, losslessly
    stored = (frame["observation.images.wrist"].permute(1, 2, 0).numpy() * 255).round().astype(np.uint8)
    np.testing.assert_array_equal(stored, np.load(folder / "seed_8.npz")["images.wrist"][0])


def test_the_dataset_cli_refuses_an_empty_folder_an_existing_root_and_mixed_episodes(labelled, tmp_path, capsys):
    assert main(["--labels", str(tmp_path), "--root", str(tmp_path / "out")]) == 2
    assert f"--labels {tmp_path} holds no seed_<seed>.npz files" in capsys.readouterr().err
    assert main(["--labels", str(labelled[0]), "--root", str(tmp_path)]) == 2
    assert f"--root {tmp_path} already exists" in capsys.readouterr().err
    mixed = tmp_path / "mixed"
    mixed.mkdir()
    episode = dict(np.load(labelled[0] / "seed_7.npz"))
    np.savez(mixed / "seed_7.npz", **episode)
    np.savez(mixed / "seed_9.npz", **{**episode, "task": "wipe_board"})
    assert main(["--labels", str(mixed), "--root", str(tmp_path / "data")]) == 2
    assert (
        "seed_9.npz: task 'wipe_board', 20 fps, 32 px frames, but seed_7.npz has 'press_pump'"
        in capsys.readouterr().err
    )
    assert not (tmp_path / "data").exists()  # refused before anything was written
