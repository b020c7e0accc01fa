"""The recipe's evaluation: its press_pump FVLMoE is recipe_combined's run, and its `none` is trained the same way."""

from pathlib import Path

from force_adapter_bench import commands
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import load_plan
from plan_tokenizer import plan_tokenizer_bytes

LAYOUT = Layout(Path("/o"), Path("/r"))
EVALUATION, COMBINED = load_plan("recipe_evaluation"), load_plan("recipe_combined")
RECIPE = "fvlmoe_flow4_augmented"


def test_press_pumps_fvlmoe_is_recipe_combineds_run_so_it_is_not_trained_again(tmp_path):
    for build, args in ((commands.record_argv, ()), (commands.decode_argv, ()), (commands.train_argv, (RECIPE, "cpu"))):
        assert build(EVALUATION, LAYOUT, "press_pump", *args) == build(COMBINED, LAYOUT, "press_pump", *args)
    # The tokenizer: the same three instructions, recorded here and named as vocabulary there (words sorted).
    assert set(EVALUATION.vocabulary_tasks) == set(COMBINED.vocabulary_tasks)
    assert plan_tokenizer_bytes(EVALUATION, tmp_path) == plan_tokenizer_bytes(COMBINED, tmp_path)


def test_none_trains_with_the_same_draws_and_differs_only_in_the_force():
    recipe = commands.train_argv(EVALUATION, LAYOUT, "wipe_board", RECIPE, "cpu")
    none = commands.train_argv(EVALUATION, LAYOUT, "wipe_board", "none_flow4", "cpu")
    assert "--policy.force_adapter.flow_samples=4" in none and "--policy.force_adapter.flow_samples=4" in recipe
    assert [a for a in none if a not in recipe] == [
        "--policy.force_adapter.fusion=none", "--output_dir=/o/train/wipe_board/none_flow4"]  # fmt: skip
    assert [a for a in recipe if a not in none] == [
        "--policy.force_adapter.fusion=fvlmoe",
        "--policy.force_adapter.augmentation.force_noise=0.3",
        "--policy.force_adapter.augmentation.torque_noise=0.015",
        "--policy.force_adapter.augmentation.force_offset=1.5",
        "--policy.force_adapter.augmentation.torque_offset=0.075",
        "--policy.force_adapter.augmentation.scale_error=0.05",
        f"--output_dir=/o/train/wipe_board/{RECIPE}",
    ]


def test_the_final_numbers_are_on_the_evaluation_seeds_not_the_ones_the_recipe_was_chosen_on():
    chosen_on = set(COMBINED.eval.seeds)
    assert EVALUATION.eval.split == "evaluation" and EVALUATION.eval.seeds == load_plan("claims").eval.seeds
    assert not chosen_on & set(EVALUATION.eval.seeds)
    assert EVALUATION.tasks == ("press_pump", "wipe_board", "insert_plug")
    assert EVALUATION.primary == ((RECIPE, "none_flow4"),)
