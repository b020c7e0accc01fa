"""The press_pump_v1 plan: recipe_combined's recipe, unchanged but for the task, on validation seeds."""

from pathlib import Path

from force_adapter_bench import commands
from force_adapter_bench.conditions import NOMINAL
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import load_plan

LAYOUT = Layout(Path("/o"), Path("/r"))
V1, COMBINED = load_plan("press_pump_v1"), load_plan("recipe_combined")


def test_both_policies_train_and_evaluate_as_recipe_combineds_but_on_press_pump_v1():
    for run in ("none_flow4", "fvlmoe_flow4_augmented"):
        base = "fvlmoe_flow4_augmented" if run.startswith("fvlmoe") else "fvlmoe_flow4"
        train = commands.train_argv(V1, LAYOUT, "press_pump_v1", run, "cpu")
        expected = commands.train_argv(COMBINED, LAYOUT, "press_pump", base, "cpu")
        if run == "none_flow4":  # recipe_combined's 4-draw FVLMoE without the adapter: pi0 with the same draws
            expected = [a.replace("fusion=fvlmoe", "fusion=none") for a in expected]
        assert [a.replace("press_pump_v1", "press_pump") for a in train] == [
            a.replace(f"/{base}", f"/{run}") for a in expected
        ]
        evaluate = commands.eval_argv(V1, LAYOUT, "press_pump_v1", run, NOMINAL, "cpu")
        assert "--env.task=press_pump_v1" in evaluate
    assert V1.eval.split == "validation" and V1.eval.seeds == COMBINED.eval.seeds
    assert V1.conditions("press_pump_v1", "fvlmoe_flow4_augmented") == [NOMINAL, "force_zero", "force_replay"]
    record = commands.record_argv(V1, LAYOUT, "press_pump_v1")
    assert [a.replace("press_pump_v1", "press_pump") for a in record] == commands.record_argv(
        COMBINED, LAYOUT, "press_pump"
    )


def test_the_offset_free_rows_differ_from_the_recipes_fvlmoe_only_in_the_offset_and_the_history():
    def train(run: str) -> list[str]:
        return commands.train_argv(V1, LAYOUT, "press_pump_v1", run, "cpu")

    recipe = [a.replace("/fvlmoe_flow4_augmented", "/RUN") for a in train("fvlmoe_flow4_augmented")]
    no_offset = [a for a in recipe if "augmentation." not in a or "_offset=" not in a]
    assert len(no_offset) == len(recipe) - 2
    assert [a.replace("/fvlmoe_flow4_noise", "/RUN") for a in train("fvlmoe_flow4_noise")] == no_offset
    history = [a.replace("fvlmoe_flow4_noise_history8", "RUN") for a in train("fvlmoe_flow4_noise_history8")]
    # its own dataset copy carries the windows of 8 readings
    windowed = [a.replace("__images", "__RUN") for a in no_offset]
    flow = windowed.index("--policy.force_adapter.flow_samples=4")
    assert history == windowed[: flow + 1] + ["--policy.force_adapter.force_history=8"] + windowed[flow + 1 :]
    for run in ("fvlmoe_flow4_noise", "fvlmoe_flow4_noise_history8"):
        assert V1.conditions("press_pump_v1", run) == [NOMINAL, "force_zero", "force_replay"]
    assert V1.primary == (("fvlmoe_flow4_augmented", "none_flow4"),)
