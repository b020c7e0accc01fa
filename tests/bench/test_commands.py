"""The command lines the benchmark runs: a user's lerobot-train / lerobot-eval / forcesim-record calls."""

import json
from pathlib import Path

import pytest
from force_adapter_bench.commands import eval_argv, record_argv, resume_argv, train_argv, windows_argv
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import parse_plan

PLAN = parse_plan(
    'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\nimage_size = 48\n'
    "[record]\nepisodes = 3\nseed = 7\n[train]\nsteps = 9\nbatch_size = 2\n"
    "[train.policy]\nvlm_width = 64\nimage_resolution = [48, 48]\nvision_patch_size = 8\n"
    "[eval]\nepisodes = 4\nseed = 500\nnoisy_sensor = {force_noise = 0.5}\n"
)
LAYOUT = Layout(Path("/o"), Path("/r"))


def flags(argv):
    return dict(arg.removeprefix("--").split("=", 1) for arg in argv[1:] if arg.startswith("--") and "=" in arg)


def test_training_differs_between_fusions_only_by_the_fusion_flag():
    none, fvlmoe = (train_argv(PLAN, LAYOUT, "press_pump", f, "cpu") for f in ("none", "fvlmoe"))
    assert Path(none[0]).name == "lerobot-train"
    assert {a for a in none if "fusion" not in a and "output_dir" not in a} == {
        a for a in fvlmoe if "fusion" not in a and "output_dir" not in a
    }
    f = flags(fvlmoe)
    assert f["policy.type"] == "pi0_force" and f["policy.force_adapter.fusion"] == "fvlmoe"
    assert f["policy.tokenizer"] == "/o/tokenizer" and f["policy.vlm_width"] == "64"
    assert f["policy.image_resolution"] == "[48,48]" and f["dataset.root"] == "/o/data/press_pump"
    assert f["dataset.video_backend"] == "pyav" and f["steps"] == "9" and f["batch_size"] == "2"
    assert f["output_dir"] == "/o/train/press_pump/fvlmoe"


def test_a_variant_trains_with_its_options_on_its_windowed_dataset():
    plan = parse_plan(
        'name = "t"\ntasks = ["press_pump"]\nfusions = ["fvlmoe", "history"]\n[train.policy]\nchunk_size = 8\nn_action_steps = 8\n'
        '[variants.history]\nfusion = "fvlmoe"\nforce_adapter = {force_history = 3, future_force_coef = 0.1}\n'
    )
    f = flags(train_argv(plan, LAYOUT, "press_pump", "history", "cpu"))
    assert f["policy.force_adapter.fusion"] == "fvlmoe" and f["policy.force_adapter.force_history"] == "3"
    assert f["policy.force_adapter.future_force_coef"] == "0.1" and f["dataset.root"] == "/o/data/press_pump__history"
    assert flags(train_argv(plan, LAYOUT, "press_pump", "fvlmoe", "cpu"))["dataset.root"] == "/o/data/press_pump"
    windows = windows_argv(plan, LAYOUT, "press_pump", "history")
    assert Path(windows[0]).name == "force-adapter-force-windows"
    assert windows[1:] == ["--input-root", "/o/data/press_pump", "--input-repo-id", "local/forcesim_press_pump",
                           "--output-root", "/o/data/press_pump__history", "--history", "3", "--future", "8"]  # fmt: skip
    assert plan.conditions("press_pump", "history")[:3] == ["nominal", "force_zero", "force_replay"]


@pytest.mark.parametrize("saved", [{}, {"text_tokenizer_name": "/elsewhere/tokenizer"}])
def test_resume_points_at_the_checkpoint_it_is_given_and_the_folders_as_they_are_now(tmp_path, saved):
    """A checkpoint's train_config.json names the folders the run started in, not where a copy of it is."""
    checkpoint = tmp_path / "pretrained_model"
    checkpoint.mkdir()
    (checkpoint / "train_config.json").write_text(
        json.dumps({"policy": {"tokenizer": "/elsewhere/tokenizer", **saved}})
    )
    expected = {
        "config_path": f"{checkpoint}/train_config.json", "resume": "true", "dataset.root": "/o/data/press_pump",
        "policy.tokenizer": "/o/tokenizer", "output_dir": "/o/train/press_pump/none",
    }  # fmt: skip
    if saved:  # pi0's and pi05's mirror of the tokenizer moves with it, or their config refuses the pair
        expected["policy.text_tokenizer_name"] = "/o/tokenizer"
    assert flags(resume_argv(PLAN, LAYOUT, "press_pump", "none", checkpoint)) == expected


def test_each_condition_changes_only_its_env_flag():
    base = flags(eval_argv(PLAN, LAYOUT, "press_pump", "fvlmoe", "nominal", "cuda"))
    assert base["policy.path"] == "/o/train/press_pump/fvlmoe/checkpoints/last/pretrained_model"
    assert base["policy.device"] == "cuda" and base["seed"] == "500" and base["eval.n_episodes"] == "4"
    assert base["env.metrics_path"] == "/o/eval/press_pump/fvlmoe/nominal/metrics.jsonl"
    expected = {
        "force_zero": {"env.force_override": "zero"},
        "force_replay": {"env.force_override": "/o/data/press_pump_force_traces.npy"},
        "noisy_sensor": {"env.sensor.force_noise": "0.5"},
        "variant_high": {"env.variant": "high"},
    }
    per_cell = {"env.metrics_path", "output_dir"}  # the cell's own folder
    for condition, extra in expected.items():
        f = flags(eval_argv(PLAN, LAYOUT, "press_pump", "fvlmoe", condition, "cuda"))
        assert f["output_dir"] == f"/o/eval/press_pump/fvlmoe/{condition}/lerobot"
        assert {k: v for k, v in f.items() if base.get(k) != v and k not in per_cell} == extra, condition


def test_recording_uses_the_plan_seed_and_size():
    f = dict(zip(record_argv(PLAN, LAYOUT, "press_pump")[1::2], record_argv(PLAN, LAYOUT, "press_pump")[2::2]))
    assert f == {"--task": "press_pump", "--episodes": "3", "--root": "/o/data/press_pump", "--seed": "7",
                 "--image-size": "48", "--repo-id": "local/forcesim_press_pump"}  # fmt: skip


def test_the_tool_wrist_camera_reaches_the_recording_and_every_evaluation_and_legacy_adds_no_flag():
    tool = parse_plan(PLAN.source.replace("image_size = 48\n", 'image_size = 48\nwrist_camera = "tool"\n'))
    assert record_argv(tool, LAYOUT, "press_pump")[-2:] == ["--wrist-camera", "tool"]
    assert "--wrist-camera" not in record_argv(PLAN, LAYOUT, "press_pump")
    for condition in ("nominal", "force_zero", "noisy_sensor"):
        assert flags(eval_argv(tool, LAYOUT, "press_pump", "fvlmoe", condition, "cpu"))["env.wrist_camera"] == "tool"
        assert "env.wrist_camera" not in flags(eval_argv(PLAN, LAYOUT, "press_pump", "fvlmoe", condition, "cpu"))
    with pytest.raises(ValueError, match=r"plan: wrist_camera must be one of \['legacy', 'tool'\], got 'up'"):
        parse_plan(PLAN.source.replace("image_size = 48\n", 'image_size = 48\nwrist_camera = "up"\n'))


def test_the_tokenizer_covers_pi05s_digitized_state_only_for_pi05():
    from force_adapter_bench.commands import tokenizer_argv
    from force_adapter_bench.plan_file import load_plan

    from force_adapter_lerobot.tools.tokenizer import prompt_text

    assert "--extra-text" not in tokenizer_argv(PLAN, LAYOUT) and prompt_text(PLAN.policy_type) == []
    argv = tokenizer_argv(load_plan("hosts_pi05"), LAYOUT)
    assert argv[argv.index("--policy-type") + 1] == "pi05_force"
    texts = prompt_text("pi05_force")
    assert texts[0] == "Task , State : ; Action" and texts[1].split() == [str(b) for b in range(-1, 256)]


def test_the_tokenizer_learns_the_vocabulary_tasks_the_plan_does_not_record():
    from force_adapter_bench.commands import tokenizer_argv
    from force_adapter_bench.plan_file import parse_plan

    plan = parse_plan(
        'name = "t"\ntasks = ["press_pump"]\nvocabulary = ["wipe_board", "press_pump"]\nfusions = ["none"]\n'
    )
    argv = tokenizer_argv(plan, LAYOUT)
    assert argv[argv.index("--dataset-root") + 1] == "/o/data/press_pump" and argv.count("--dataset-root") == 1
    assert [argv[i + 1] for i, arg in enumerate(argv) if arg == "--extra-text"] == ["wipe the marks off the board"]
