"""The combined recipe study: its fvlmoe and fvlmoe_augmented are robustness's runs; the draws are its only change."""

from pathlib import Path

import pytest
from force_adapter_bench import commands
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import load_plan

LAYOUT = Layout(Path("/o"), Path("/r"))
COMBINED, ROBUSTNESS = load_plan("recipe_combined"), load_plan("robustness")


def argv_of(plan, run: str) -> tuple[list[str], list[str]]:
    return (commands.train_argv(plan, LAYOUT, "press_pump", run, "cpu"),
            commands.eval_argv(plan, LAYOUT, "press_pump", run, "nominal", "cpu"))  # fmt: skip


@pytest.mark.parametrize("run", ["fvlmoe", "fvlmoe_augmented"])
def test_the_borrowed_runs_train_and_evaluate_as_robustness_s(run):
    assert argv_of(COMBINED, run) == argv_of(ROBUSTNESS, run)
    assert COMBINED.conditions("press_pump", run) == ["nominal"]


@pytest.mark.parametrize(
    ("drawn", "base"), [("fvlmoe_flow4", "fvlmoe"), ("fvlmoe_flow4_augmented", "fvlmoe_augmented")]
)
def test_four_draws_are_the_only_change_from_the_one_draw_run(drawn, base):
    drawn_train, drawn_eval = argv_of(COMBINED, drawn)
    base_train, base_eval = argv_of(COMBINED, base)
    assert [a for a in drawn_train if a not in base_train] == [
        "--policy.force_adapter.flow_samples=4", f"--output_dir=/o/train/press_pump/{drawn}"]  # fmt: skip
    assert [a for a in base_train if a not in drawn_train] == [f"--output_dir=/o/train/press_pump/{base}"]
    differs = {a for a in drawn_eval if a not in base_eval} | {a for a in base_eval if a not in drawn_eval}
    assert all(drawn in a or base in a for a in differs)  # only the paths that name the run


def test_the_study_is_on_validation_seeds_and_asks_two_primary_questions():
    assert COMBINED.eval.split == "validation" and COMBINED.eval.seeds == ROBUSTNESS.eval.seeds
    assert COMBINED.primary == (("fvlmoe_flow4_augmented", "fvlmoe_augmented"), ("fvlmoe_flow4", "fvlmoe"))
