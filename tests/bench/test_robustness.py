"""The robustness sweep: each force-reading policy under each sensor fault and severity, against the
policy without force, in the plan, the command lines and the report."""

from pathlib import Path

import pytest
from bench_cells import cell, write_cells
from force_adapter_bench import commands
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import load_plan, parse_plan
from force_adapter_bench.report import write_report

PLAN = parse_plan(
    'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\n[eval]\nepisodes = 4\nsensitivity = false\n'
    "[eval.faults]\noffset = [{force_offset = 1.0, torque_offset = 0.05}, {force_offset = 3.0}]\n"
    "delay = [{delay_steps = 2}]\n"
)


def test_each_fault_and_severity_is_a_condition_of_the_force_reading_policies_only():
    assert PLAN.conditions("press_pump", "none") == ["nominal"]
    assert PLAN.conditions("press_pump", "fvlmoe") == ["nominal", "fault_offset_1", "fault_offset_2", "fault_delay_1"]
    argv = commands.eval_argv(PLAN, Layout(commands.Path("/o"), commands.Path("/r")), "press_pump", "fvlmoe",
                              "fault_offset_1", "cpu")  # fmt: skip
    assert "--env.sensor.force_offset=1.0" in argv and "--env.sensor.torque_offset=0.05" in argv
    assert not [a for a in argv if a.startswith("--env.sensor.delay")]


@pytest.mark.parametrize(
    ("faults", "message"),
    [
        ("offset = [{force_ofset = 1.0}]", r"eval.faults.offset\[1\] has unknown key 'force_ofset'"),
        ("delay = [{delay_steps = 1.5}]", r"eval.faults.delay\[1\]: SensorModel.delay_steps must be an int >= 0"),
        ("scale = [{scale_error = 2.0}]", r"SensorModel.scale_error must be in \[0, 1\), got 2.0"),
        ("offset = []", "eval.faults.offset must be an identifier naming a list of severities"),
        ("offset = [1.0]", r"eval.faults.offset\[1\] must be a dict, got 1.0"),
    ],
)
def test_a_bad_fault_is_refused_when_the_plan_loads(faults, message):
    with pytest.raises(ValueError, match=message):
        parse_plan(f'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\n[eval.faults]\n{faults}\n')


def test_the_report_tests_each_severity_against_the_policy_without_force_and_plots_each_task(tmp_path):
    seeds = range(100_000, 100_004)
    cells = {("none", "nominal"): {100_000}, ("fvlmoe", "nominal"): {100_000, 100_001, 100_002, 100_003},
             ("fvlmoe", "fault_offset_1"): {100_000, 100_001}, ("fvlmoe", "fault_offset_2"): set(),
             ("fvlmoe", "fault_delay_1"): {100_001}}  # fmt: skip
    episodes = lambda won: [{"seed": s, "success": s in won, "peak_force": 1.0} for s in seeds]
    write_cells(
        tmp_path, [cell("press_pump", r, c, len(won), 4, per_episode=episodes(won)) for (r, c), won in cells.items()]
    )
    report = write_report(PLAN, tmp_path, tmp_path / "no-stages").read_text()
    assert "## Robustness: sensor faults at rising severity" in report
    assert "| `press_pump` | fvlmoe | offset | 1 | force_offset=1.0, torque_offset=0.05 | 2/4 50% | +25 pts" in report
    assert "| `press_pump` | fvlmoe | offset | 2 | force_offset=3.0 | 0/4 0% | -25 pts" in report
    assert "| `press_pump` | fvlmoe | delay | 0 | nominal | 4/4 100% | +75 pts" in report
    assert "fault_offset" not in report.split("## Robustness")[0]  # in no other table
    assert (tmp_path / "robustness_press_pump.png").stat().st_size > 0


def test_the_robustness_plan_sweeps_five_faults_at_three_severities_on_validation_seeds():
    plan = load_plan("robustness")
    assert plan.eval.split == "validation" and set(plan.eval.faults) == {"noise", "offset", "scale", "delay", "dropout"}
    assert all(len(severities) == 3 for severities in plan.eval.faults.values())
    augmented = plan.adapter_options("fvlmoe_augmented")["augmentation"]
    middle = {**plan.eval.faults["noise"][1], **plan.eval.faults["offset"][1], **plan.eval.faults["scale"][1]}
    assert augmented == middle  # trained on the middle severities of the faults it can draw
    assert plan.adapter_options("fvlmoe_floored") == {**plan.adapter_options("fvlmoe"), "force_std_floor": 1.0}
    assert plan.conditions("press_pump", "none") == ["nominal"] and len(plan.conditions("press_pump", "fvlmoe")) == 16


def test_the_robustness_evaluation_plans_runs_are_the_robustness_plans_on_the_evaluation_seeds():
    final, sweep, layout = load_plan("robustness_evaluation"), load_plan("robustness"), Layout(Path("/o"), Path("/r"))
    assert final.runs == ("none", "fvlmoe", "fvlmoe_augmented")
    for run in final.runs:  # the checkpoints chosen on validation seeds, not trained again
        assert commands.train_argv(final, layout, "press_pump", run, "cpu") == commands.train_argv(
            sweep, layout, "press_pump", run, "cpu"
        )
    assert commands.record_argv(final, layout, "press_pump") == commands.record_argv(sweep, layout, "press_pump")
    assert final.eval.faults == sweep.eval.faults and final.eval.split == "evaluation"
    assert set(final.eval.seeds).isdisjoint(sweep.eval.seeds) and final.eval.seeds == load_plan("paper").eval.seeds
    faults = [f"fault_{arg}" for arg in sweep.eval.fault_severities()]
    assert final.conditions("press_pump", "fvlmoe_augmented") == ["nominal", "noisy_sensor", *faults]
