"""The flow-samples recipe study: its fvlmoe is recipe_replan's run, and its other run differs only in the draws."""

from pathlib import Path

from force_adapter_bench import commands
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import load_plan

LAYOUT = Layout(Path("/o"), Path("/r"))


def test_recipe_flows_fvlmoe_is_recipe_replans_run_and_its_draws_are_the_only_change():
    flow, replan = load_plan("recipe_flow"), load_plan("recipe_replan")
    base = commands.train_argv(flow, LAYOUT, "press_pump", "fvlmoe", "cpu")
    assert base == commands.train_argv(replan, LAYOUT, "press_pump", "fvlmoe", "cpu")
    assert commands.eval_argv(flow, LAYOUT, "press_pump", "fvlmoe", "nominal", "cpu") == commands.eval_argv(
        replan, LAYOUT, "press_pump", "fvlmoe", "nominal", "cpu"
    )
    drawn = commands.train_argv(flow, LAYOUT, "press_pump", "fvlmoe_flow4", "cpu")
    assert [a for a in drawn if a not in base] == [
        "--policy.force_adapter.flow_samples=4", "--output_dir=/o/train/press_pump/fvlmoe_flow4"]  # fmt: skip
    assert [a for a in base if a not in drawn] == ["--output_dir=/o/train/press_pump/fvlmoe"]
    assert flow.eval.split == "validation" and flow.eval.curve == [1500, 3000, 4500]
    assert flow.conditions("press_pump", "fvlmoe") == flow.conditions("press_pump", "fvlmoe_flow4") == [
        "nominal", "step_1500", "step_3000", "step_4500"]  # fmt: skip
