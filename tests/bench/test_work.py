"""What each stage's work does: resumable, never deleting what it did not make, leaving its marker or result."""

import hashlib
import json
import os
import time

import pytest
import torch
from bench_stages import do, graph, to_run
from force_adapter_bench.checkpoints import intact_checkpoint
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import parse_plan
from force_adapter_bench.processes import StageFailed
from force_adapter_bench.work import begin_stage, remove_stage_folder, write_force_traces
from safetensors.torch import save_file


def test_force_traces_are_one_per_recorded_episode(tmp_path):
    import numpy as np
    import pandas as pd

    (tmp_path / "data" / "chunk-000").mkdir(parents=True)
    frames = pd.DataFrame({"episode_index": [0, 0, 0, 1, 1],
                           "observation.force": [np.full(6, v, np.float32) for v in (1, 2, 3, 7, 8)]})  # fmt: skip
    frames.to_parquet(tmp_path / "data" / "chunk-000" / "file-000.parquet")
    assert write_force_traces(tmp_path, tmp_path / "t.npy") == 2
    traces = np.load(tmp_path / "t.npy")
    assert traces.shape == (2, 3, 6) and traces[1, :, 0].tolist() == [7, 8, 8]


def test_a_recording_of_fewer_episodes_than_the_plans_is_never_marked_finished(tmp_path):
    """Issue: an interrupted forcesim-record once exited 0 with 1 of 3 episodes, and the run trained on it."""
    import numpy as np
    import pandas as pd

    plan = parse_plan('name = "t"\ntasks = ["press_pump"]\nfusions = ["none"]\n[record]\nepisodes = 3\n')
    layout = Layout(tmp_path / "out", tmp_path / "out" / "results")

    class OneEpisode:
        def run(self, argv, log):
            (layout.dataset("press_pump") / "data" / "chunk-000").mkdir(parents=True)
            frames = pd.DataFrame({"episode_index": [0, 0], "observation.force": [np.zeros(6, np.float32)] * 2})
            frames.to_parquet(layout.dataset("press_pump") / "data" / "chunk-000" / "file-000.parquet")

    with pytest.raises(StageFailed, match="record/press_pump holds 1 episodes, not the plan's 3"):
        do(plan, layout, OneEpisode(), "record/press_pump")
    assert not layout.stage_record("record/press_pump").exists()


class FakeRunner:
    """Stands in for lerobot-train: records the argv and leaves a checkpoint at ``reach``."""

    def __init__(self, layout, reach):
        self.layout, self.reach, self.argvs = layout, reach, []

    def run(self, argv, log):
        self.argvs.append(argv)
        if self.reach is not None:
            checkpoint(self.layout, self.reach)


def checkpoint(layout, step):
    """What lerobot-train leaves at ``step``: its step, weights (one tensor holding the step) and configs."""
    folder = layout.train_dir("press_pump", "none") / "checkpoints"
    (folder / f"{step:06d}" / "training_state").mkdir(parents=True, exist_ok=True)
    state = folder / f"{step:06d}" / "training_state"
    (state / "training_step.json").write_text(json.dumps({"step": step}))
    for name in ("rng_state", "optimizer_state"):
        save_file({"state": torch.zeros(1)}, state / f"{name}.safetensors")
    for name in ("scheduler_state", "optimizer_param_groups"):
        (state / f"{name}.json").write_text("{}")
    model = folder / f"{step:06d}" / "pretrained_model"
    model.mkdir(exist_ok=True)
    save_file({"step": torch.tensor([float(step)])}, model / "model.safetensors")
    (model / "config.json").write_text("{}")
    (model / "train_config.json").write_text(json.dumps({"policy": {}}))
    if (folder / "last").is_symlink():
        (folder / "last").unlink()
    (folder / "last").symlink_to(f"{step:06d}")


def test_a_training_starts_fresh_resumes_from_its_checkpoint_or_only_marks_a_finished_one(tmp_path, monkeypatch):
    from force_adapter_bench import work

    monkeypatch.setattr(work, "parameter_count", lambda checkpoint: 7)
    plan = parse_plan('name = "t"\ntasks = ["press_pump"]\nfusions = ["none"]\n[train]\nsteps = 4\n')
    layout = Layout(tmp_path / "o", tmp_path / "r")
    marker = layout.stage_record("train/press_pump/none")

    layout.train_dir("press_pump", "none").mkdir(parents=True)  # started, never checkpointed
    partial = marker.with_suffix(".partial.json")
    partial.parent.mkdir(parents=True)
    partial.write_text(json.dumps({"wall_s": 500.0}))
    runner = FakeRunner(layout, reach=2)
    with pytest.raises(StageFailed, match="ended at step 2, not 4"):
        do(plan, layout, runner, "train/press_pump/none")
    assert "--steps=4" in runner.argvs[0] and not marker.exists()
    assert json.loads(partial.read_text())["wall_s"] < 500  # the lost segment's time is not carried over

    runner = FakeRunner(layout, reach=4)
    do(plan, layout, runner, "train/press_pump/none")
    resumed = layout.train_dir("press_pump", "none") / "checkpoints" / "000002" / "pretrained_model"
    assert runner.argvs[0][1:3] == [f"--config_path={resumed}/train_config.json", "--resume=true"]  # the last one
    done = json.loads(marker.read_text())
    assert done["steps"] == 4 and done["parameters"] == 7 and done["wall_s"] >= 0
    weights = layout.checkpoint("press_pump", "none") / "model.safetensors"
    assert done["checkpoint_sha256"] == hashlib.sha256(weights.read_bytes()).hexdigest()

    marker.unlink()  # finished but cut off before the marker: nothing is run again
    runner = FakeRunner(layout, reach=None)
    do(plan, layout, runner, "train/press_pump/none")
    assert runner.argvs == [] and marker.is_file()


def test_a_training_segment_killed_outright_still_counts_until_its_log_was_last_written(tmp_path, monkeypatch):
    from force_adapter_bench import work

    monkeypatch.setattr(work, "parameter_count", lambda checkpoint: 7)
    plan = parse_plan('name = "t"\ntasks = ["press_pump"]\nfusions = ["none"]\n[train]\nsteps = 4\n')
    layout = Layout(tmp_path / "o", tmp_path / "r")
    checkpoint(layout, 2)  # the killed segment's last checkpoint, which the next one resumes
    stage = "train/press_pump/none"
    partial = layout.stage_record(stage).with_suffix(".partial.json")
    partial.parent.mkdir(parents=True)
    started = time.time() - 1000
    partial.write_text(json.dumps({"wall_s": 50.0, "running_since": started}))  # what a SIGKILL leaves
    layout.log(stage).parent.mkdir(parents=True, exist_ok=True)
    layout.log(stage).write_text("step:2\n")
    os.utime(layout.log(stage), (started + 600, started + 600))  # its last line, 600 s after the start
    do(plan, layout, FakeRunner(layout, reach=4), "train/press_pump/none")
    wall = json.loads(layout.stage_record(stage).read_text())["wall_s"]
    assert 650 <= wall < 660 and not partial.exists()


@pytest.mark.parametrize("name", ["", "..", "../../../x"])
def test_no_stage_deletes_a_folder_that_is_not_its_own(tmp_path, name):
    """Names are checked when the plan loads; the deletion checks its folder again, so nothing else is lost."""
    layout = Layout(tmp_path / "out", tmp_path / "out" / "results")
    other = layout.train_dir("press_pump", "none")
    other.mkdir(parents=True)
    (tmp_path / "x").mkdir()
    with pytest.raises(ValueError, match=f"{name!r} cannot name a folder of the run"):
        layout.train_dir("press_pump", name)
    begin_stage(layout, "train/press_pump/none")
    for folder in (layout.output / "train", layout.output / "train" / ".." / ".." / "x", tmp_path / "x"):
        with pytest.raises(StageFailed, match="refusing to delete"):
            remove_stage_folder(folder, layout, "train/press_pump/none")
    assert other.is_dir() and (tmp_path / "x").is_dir()
    remove_stage_folder(other, layout, "train/press_pump/none")
    assert not other.exists() and layout.output.is_dir()


def test_a_folder_no_run_of_the_bench_began_is_never_deleted(tmp_path):
    """A user's own dataset at ``<output>/data/press_pump`` (the name the robot steps produce), a training
    folder or an evaluation folder were deleted as if they were interrupted stages of the run."""

    plan = parse_plan('name = "t"\ntasks = ["press_pump"]\nfusions = ["none"]\n[train]\nsteps = 4\n')
    layout = Layout(tmp_path / "o", tmp_path / "r")
    theirs = [layout.dataset("press_pump"), layout.train_dir("press_pump", "none"),
              layout.eval_dir("press_pump", "none", "nominal")]  # fmt: skip
    for folder in theirs:
        folder.mkdir(parents=True)
        (folder / "precious.parquet").write_bytes(b"data")
    runner = FakeRunner(layout, reach=None)
    for stage in ("record/press_pump", "train/press_pump/none", "eval/press_pump/none/nominal"):
        with pytest.raises(StageFailed, match="no run of this bench began it .* may be your own data"):
            do(plan, layout, runner, stage)
    assert runner.argvs == [] and all((f / "precious.parquet").read_bytes() == b"data" for f in theirs)
    # a stage the bench began and was cut off: its folder is its own, removed and made again
    begin_stage(layout, "train/press_pump/none")
    do(plan, layout, FakeRunner(layout, reach=4), "train/press_pump/none")
    assert not (layout.train_dir("press_pump", "none") / "precious.parquet").exists()


@pytest.mark.parametrize(
    "damaged",
    ["model.safetensors", "train_config.json", "training_step.json", "rng_state.safetensors", "scheduler_state.json",
     "optimizer_state.safetensors"],
)  # fmt: skip
def test_a_training_resumes_from_its_newest_intact_checkpoint(tmp_path, monkeypatch, damaged):
    """A session that ended while lerobot-train saved leaves a cut-off last checkpoint, which blocked every resume."""
    from force_adapter_bench import work

    monkeypatch.setattr(work, "parameter_count", lambda checkpoint: 7)
    plan = parse_plan('name = "t"\ntasks = ["press_pump"]\nfusions = ["none"]\n[train]\nsteps = 6\n')
    layout = Layout(tmp_path / "o", tmp_path / "r")
    for step in (2, 4):
        checkpoint(layout, step)
    last = layout.train_dir("press_pump", "none") / "checkpoints" / "000004"
    in_state = damaged not in ("model.safetensors", "train_config.json")
    path = last / ("training_state" if in_state else "pretrained_model") / damaged
    path.write_bytes(b"")
    runner = FakeRunner(layout, reach=6)
    do(plan, layout, runner, "train/press_pump/none")
    assert runner.argvs[0][1] == f"--config_path={last.parent / '000002' / 'pretrained_model' / 'train_config.json'}"
    assert json.loads(layout.stage_record("train/press_pump/none").read_text())["steps"] == 6
    assert intact_checkpoint(layout.train_dir("press_pump", "none")) == last.parent / "000006" / "pretrained_model"


def test_a_reference_stage_keeps_the_experts_outcomes_on_the_evaluation_seeds(tmp_path):
    plan = parse_plan('name = "t"\ntasks = ["press_pump"]\nfusions = ["none"]\n[eval]\nepisodes = 3\n')
    layout = Layout(tmp_path / "o", tmp_path / "r")

    class ExpertRunner:
        def run(self, argv, log):
            self.argv = argv
            path = layout.reference_metrics("press_pump", "blind_expert")
            rows = [{"seed": 100_000 + i, "is_success": i != 1, "unstable": False, "time_s": 4.0, "peak_force": 9.0 + i,
                     "mean_contact_force": 3.0, "max_stroke_fraction": 1.0} for i in range(3)]  # fmt: skip
            path.write_text("".join(json.dumps(row) + "\n" for row in rows))

    layout.reference_metrics("press_pump", "blind_expert").parent.mkdir(parents=True)
    layout.reference_metrics("press_pump", "blind_expert").write_text("an interrupted run's line\n")
    runner = ExpertRunner()
    do(plan, layout, runner, "reference/press_pump/blind_expert")
    assert list(runner.argv[1:]) == ["--task", "press_pump", "--seed", "100000", "--episodes", "3", "--metrics-path",
                               str(layout.reference_metrics("press_pump", "blind_expert")), "--blind"]  # fmt: skip
    result = json.loads(layout.reference_result("press_pump", "blind_expert").read_text())
    assert result["successes"] == 2 and result["episodes"] == 3 and result["expert"] == "blind_expert"
    assert [e["success"] for e in result["per_episode"]] == [True, False, True] and result["max_peak_force"] == 11.0
    assert [name for name in to_run(graph(plan, layout).values()) if name.startswith("reference/")] == [
        "reference/press_pump/expert"
    ]
