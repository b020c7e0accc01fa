"""``forcesim-expert``: the scripted experts on chosen seeds, the lines lerobot-eval's env would write."""

import json

import pytest
from lerobot_env_forcesim.env import ForceSimEnv
from lerobot_env_forcesim.expert_eval import main, run_expert
from lerobot_env_forcesim.experts import make_expert, run_episode


def lines(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_the_expert_runs_seed_after_seed_and_writes_one_line_an_episode(tmp_path, capsys):
    assert (
        main(
            ["--task", "press_pump", "--seed", "100000", "--episodes", "2", "--metrics-path", str(tmp_path / "e.jsonl")]
        )
        == 0
    )
    guided = lines(tmp_path / "e.jsonl")
    assert [row["seed"] for row in guided] == [100_000, 100_001] and all(row["task"] == "press_pump" for row in guided)
    assert "force-guided expert on press_pump: " in capsys.readouterr().out
    assert main(["--task", "press_pump", "--seed", "100000", "--episodes", "2", "--metrics-path", str(tmp_path / "b.jsonl"),
                 "--blind"]) == 0  # fmt: skip
    assert [row["seed"] for row in lines(tmp_path / "b.jsonl")] == [100_000, 100_001]


def test_not_rendering_the_cameras_changes_nothing_the_episode_does(tmp_path):
    run_expert("press_pump", 100_003, 1, tmp_path / "fast.jsonl", use_force=False)
    env = ForceSimEnv("press_pump", image_size=32, metrics_path=tmp_path / "rendered.jsonl")
    run_episode(env, make_expert("press_pump", use_force=False), 100_003)
    env.close()
    assert lines(tmp_path / "fast.jsonl") == lines(tmp_path / "rendered.jsonl")


@pytest.mark.parametrize(
    ("args", "message"),
    [(["--episodes", "0"], "--episodes must be >= 1"), (["--seed", "-1"], "--seed >= 0, got 1 and -1")],
)
def test_bad_arguments_are_refused(tmp_path, capsys, args, message):
    base = {"--task": "press_pump", "--seed": "0", "--episodes": "1", "--metrics-path": str(tmp_path / "x.jsonl")}
    for key, value in zip(args[::2], args[1::2], strict=True):
        base[key] = value
    with pytest.raises(SystemExit):
        main([item for pair in base.items() for item in pair])
    assert message in capsys.readouterr().err


def test_an_existing_metrics_file_is_refused(tmp_path, capsys):
    (tmp_path / "x.jsonl").write_text("{}\n")
    with pytest.raises(SystemExit):
        main(["--task", "press_pump", "--seed", "0", "--episodes", "1", "--metrics-path", str(tmp_path / "x.jsonl")])
    assert "exists: give a new file" in capsys.readouterr().err
