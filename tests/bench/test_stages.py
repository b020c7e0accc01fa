"""The stage graph: only the stages unfinished cells need, in dependency order, in the order a run prefers."""

import json

import pytest
from bench_stages import graph, needs, to_run
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import parse_plan
from force_adapter_bench.stages import StageId, stage_graph

PLAN = parse_plan('name = "t"\ntasks = ["press_pump", "wipe_board"]\nfusions = ["none", "fvlmoe"]\n')


def test_a_fresh_run_has_every_stage_and_finished_cells_drop_out(tmp_path):
    layout = Layout(tmp_path / "o", tmp_path / "r")
    stages = stage_graph(PLAN, layout, "cpu")
    assert len(to_run(stages)) == 2 + 1 + 4 + len(PLAN.cells()) + 2 * 2  # two scripted experts a task
    names = [s.name for s in stages]
    assert names[:4] == [f"reference/{t}/{e}" for t in PLAN.tasks for e in ("expert", "blind_expert")]  # first
    for stage in stages:  # dependency order
        assert all(names.index(n) < names.index(stage.name) for n in needs(stage))
    # a policy's cells, nominal first, are preferred to the task's next training
    assert names.index("eval/press_pump/none/nominal") < names.index("train/press_pump/fvlmoe")
    assert names.index("eval/press_pump/fvlmoe/nominal") < names.index("eval/press_pump/fvlmoe/force_zero")
    assert names.index("eval/press_pump/fvlmoe/force_replay") < names.index("train/wipe_board/none")
    for condition in ("nominal", "force_zero", "force_replay"):
        path = layout.cell_result("wipe_board", "fvlmoe", condition)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("{}")
    left = to_run(stage_graph(PLAN, layout, "cpu"))
    assert "train/wipe_board/fvlmoe" not in left and "eval/wipe_board/fvlmoe/nominal" not in left
    assert {"record/wipe_board", "tokenizer", "train/wipe_board/none"} <= set(left)


def test_a_policys_cells_land_before_the_next_training_and_missing_nominal_cells_train_first(tmp_path):
    plan = parse_plan('name = "t"\ntasks = ["press_pump"]\nfusions = ["state_concat", "fvlmoe"]\n')
    layout = Layout(tmp_path / "o", tmp_path / "r")
    path = layout.cell_result("press_pump", "state_concat", "nominal")  # kept from an earlier machine
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("{}")
    names = [s.name for s in stage_graph(plan, layout, "cpu") if s.has_work]
    assert "eval/press_pump/state_concat/nominal" not in names and "train/press_pump/state_concat" in names
    # fvlmoe's training and all its cells go first: state_concat is retrained only for its other conditions
    assert names.index("eval/press_pump/fvlmoe/force_replay") < names.index("train/press_pump/state_concat")
    assert names.index("train/press_pump/state_concat") < names.index("eval/press_pump/state_concat/force_zero")


def test_when_every_training_is_finished_only_evaluations_and_replay_recordings_run(tmp_path):
    layout = Layout(tmp_path / "o", tmp_path / "r")
    for task, fusion in [(t, f) for t in PLAN.tasks for f in PLAN.fusions]:
        marker = layout.stage_record(f"train/{task}/{fusion}")
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.write_text(json.dumps({"wall_s": 1.0, "steps": 4000, "parameters": 5}))
    left = to_run(stage_graph(PLAN, layout, "cpu"))
    assert not any(n.startswith(("train/", "tokenizer")) for n in left)
    assert {"record/press_pump", "record/wipe_board"} <= set(left)  # the replayed force traces


def test_a_variant_with_force_windows_trains_after_its_windows_stage(tmp_path):
    plan = parse_plan(
        'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "history"]\n'
        '[variants.history]\nfusion = "fvlmoe"\nforce_adapter = {force_history = 3}\n'
    )
    stages = graph(plan, Layout(tmp_path / "o", tmp_path / "r"))
    assert needs(stages["windows/press_pump/history"]) == ("record/press_pump",)
    assert stages["windows/press_pump/history"].has_work
    assert "windows/press_pump/history" in needs(stages["train/press_pump/history"])
    assert "windows/press_pump/none" not in stages and "windows/press_pump/none" not in needs(
        stages["train/press_pump/none"]
    )


def test_stage_names_print_and_parse_themselves_and_wrong_names_are_refused():
    for name in ("tokenizer", "record/press_pump", "train/press_pump/fvlmoe_seed1001", "eval/wipe_board/none/step_500"):
        assert str(StageId.parse(name)) == name
    stage = StageId.parse("eval/press_pump/fvlmoe/fault_drift_2")
    assert (stage.kind, stage.task, stage.run, stage.condition) == ("eval", "press_pump", "fvlmoe", "fault_drift_2")
    assert (stage.cell.kind, stage.cell.arg) == ("fault", "drift_2")
    with pytest.raises(ValueError, match="'evaluate' is no kind of stage; kinds: reference, record"):
        StageId.parse("evaluate/press_pump")
    with pytest.raises(ValueError, match="a eval stage has 3 parts after its kind"):
        StageId.parse("eval/press_pump/none")
    with pytest.raises(ValueError, match=r"a train stage is named by train/<task>/<run>; got train/press_pump"):
        StageId("train", "press_pump")


def test_a_cells_stage_needs_the_recording_only_where_its_condition_replays_it(tmp_path):
    stages = graph(PLAN, Layout(tmp_path / "o", tmp_path / "r"))
    assert needs(stages["eval/press_pump/fvlmoe/force_replay"]) == ("train/press_pump/fvlmoe", "record/press_pump")
    assert needs(stages["eval/press_pump/fvlmoe/nominal"]) == ("train/press_pump/fvlmoe",)
