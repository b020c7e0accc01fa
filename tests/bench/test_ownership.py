"""Whose results a run's folders hold: another plan is refused, an edit of unrun stages keeps finished ones."""

import json
import sys
import threading
import time
from pathlib import Path

import pytest
from force_adapter_bench.layout import Layout
from force_adapter_bench.ownership import check_folders, claim_folders, exclusive_use, stage_definitions
from force_adapter_bench.plan_file import parse_plan
from force_adapter_bench.processes import ProcessRunner

PLAN = parse_plan(
    'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\n'
    "[train]\nsteps = 40\n[eval]\nepisodes = 4\nnoisy_sensor = {force_noise = 0.5}\n"
)


def edited(old: str, new: str):
    return parse_plan(PLAN.source.replace(old, new))


def finish(layout: Layout, *stages: str) -> None:
    """What a finished stage leaves: its marker, or for an evaluation its cell."""
    for stage in stages:
        kind, *parts = stage.split("/")
        path = layout.cell_result(*parts) if kind == "eval" else layout.stage_record(stage)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps({"wall_s": 1.0}))


@pytest.fixture
def layout(tmp_path):
    layout = Layout(tmp_path / "out", tmp_path / "out" / "results")
    claim_folders(layout, PLAN)
    claim_folders(layout, PLAN)  # the same plan again: fine
    return layout


def test_a_folder_with_files_no_run_made_is_refused_unless_adopted(tmp_path):
    layout = Layout(tmp_path / "out", tmp_path / "out" / "results")
    (layout.output / "data" / "press_pump").mkdir(parents=True)  # the user's own recording
    with pytest.raises(ValueError, match=r"out holds files that no force-adapter-bench run made \(data\); .* --adopt"):
        claim_folders(layout, PLAN)
    assert not (layout.output / "plan.toml").exists() and not layout.results.exists()
    claim_folders(layout, PLAN, adopt=True)
    assert (layout.output / "plan.toml").read_text() == PLAN.source
    claim_folders(layout, PLAN)  # now the bench's: no --adopt needed again
    report = Layout(tmp_path / "new", tmp_path / "mine")  # a results folder holding a report of the user's
    report.results.mkdir()
    (report.results / "report.md").write_text("my notes")
    with pytest.raises(ValueError, match=r"mine holds files .*\(report.md\)"):
        claim_folders(report, PLAN)
    assert (report.results / "report.md").read_text() == "my notes"


def test_a_folder_of_a_plan_with_another_name_is_refused_and_nothing_is_written(layout):
    other = parse_plan(PLAN.source.replace('name = "t"', 'name = "u"'))
    for call in (check_folders, claim_folders):
        with pytest.raises(ValueError, match=r"holds the results of a different plan, 't' \(.*plan.toml\)"):
            call(layout, other)
    assert (layout.output / "plan.toml").read_text() == PLAN.source


def test_an_edit_of_stages_not_yet_run_keeps_the_finished_ones_and_is_stored(layout):
    finish(layout, "record/press_pump", "tokenizer", "train/press_pump/none", "train/press_pump/fvlmoe",
           "eval/press_pump/none/nominal", "eval/press_pump/fvlmoe/nominal")  # fmt: skip
    fixed = edited("force_noise = 0.5", "force_noise = 0.2")  # only the unrun noisy-sensor cells change
    annotated = parse_plan("# the same runs, told more\n" + fixed.source)
    for plan in (fixed, annotated):
        claim_folders(layout, plan)
        assert (layout.output / "plan.toml").read_text() == plan.source == (layout.results / "plan.toml").read_text()


@pytest.mark.parametrize(
    ("done", "old", "new", "changed"),
    [
        ("train/press_pump/none", "steps = 40", "steps = 80", "train/press_pump/none"),
        ("eval/press_pump/none/nominal", "episodes = 4", "episodes = 5", "eval/press_pump/none/nominal"),
        ("record/press_pump", "[train]", "[record]\nepisodes = 9\n[train]", "record/press_pump"),
        ("eval/press_pump/fvlmoe/noisy_sensor", "force_noise = 0.5", "force_noise = 0.2", "noisy_sensor"),
        ("train/press_pump/none", '"none", ', "", "train/press_pump/none"),  # a finished policy left out
        ("tokenizer", '"press_pump"]', '"press_pump"]\nvocabulary = ["insert_plug"]', "tokenizer"),
    ],
)
def test_an_edit_that_changes_or_drops_a_finished_stage_is_refused_naming_it(layout, done, old, new, changed):
    finish(layout, done)
    with pytest.raises(ValueError, match=f"finished stages that this plan changes or drops .*{changed}"):
        check_folders(layout, edited(old, new))
    assert (layout.output / "plan.toml").read_text() == PLAN.source


def test_a_started_training_counts_as_done_since_its_resume_keeps_its_first_settings(layout):
    (layout.train_dir("press_pump", "none") / "checkpoints" / "000020").mkdir(parents=True)
    with pytest.raises(ValueError, match="train/press_pump/none"):
        check_folders(layout, edited("steps = 40", "steps = 80"))


def test_a_stage_is_defined_by_its_own_commands_and_those_of_what_it_needs():
    layout = Layout(Path("/o"), Path("/r"))
    before, after = stage_definitions(PLAN, layout), stage_definitions(edited("steps = 40", "steps = 80"), layout)
    changed = {str(stage) for stage in before if before[stage] != after[stage]}
    assert changed == {f"train/press_pump/{f}" for f in PLAN.fusions} | {
        f"eval/{t}/{f}/{c}" for t, f, c in PLAN.cells()
    }


def test_a_folder_in_use_by_a_run_or_by_a_stage_it_left_running_is_refused(tmp_path):
    """The lock travels to the stages' subprocesses: one that outlives its killed run still holds the folder."""
    folder = tmp_path / "out"
    with exclusive_use(folder) as lock:
        with pytest.raises(ValueError, match="is in use by another force-adapter-bench run"), exclusive_use(folder):
            pass
        runner = ProcessRunner({}, keep_fds=(lock,))
        stage = threading.Thread(target=runner.run, args=([sys.executable, "-c", "import time; time.sleep(4)"],
                                                          tmp_path / "stage.log"))  # fmt: skip
        stage.start()
        time.sleep(0.5)
    with pytest.raises(ValueError, match="or by a stage that a killed run left running"), exclusive_use(folder):
        pass  # the run has ended; its stage has not
    stage.join()
    with exclusive_use(folder):  # free again
        pass


def test_a_stored_plan_that_no_longer_loads_is_named(layout):
    (layout.output / "plan.toml").write_text(PLAN.source + "colour = 1\n")  # a key [eval] does not have
    with pytest.raises(ValueError, match=r"the plan stored in .*plan.toml, which made this folder's results, does not"):
        check_folders(layout, PLAN)
