"""The model-width and image-size lever studies: recipe_combined's chosen recipe with one change each."""

from pathlib import Path

from force_adapter_bench import commands
from force_adapter_bench.conditions import NOMINAL
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import load_plan
from plan_policy import plan_policy_parameters
from plan_tokenizer import plan_tokenizer_bytes

LAYOUT = Layout(Path("/o"), Path("/r"))
CHOSEN = "fvlmoe_flow4_augmented"  # recipe_combined's best recipe, on validation seeds
COMBINED, WIDTH, IMAGE = load_plan("recipe_combined"), load_plan("recipe_width"), load_plan("recipe_image")


def argvs(plan, run: str) -> list[list[str]]:
    """The commands that make ``run``'s nominal cell on press_pump, from recording to evaluation."""
    return [commands.record_argv(plan, LAYOUT, "press_pump"), commands.decode_argv(plan, LAYOUT, "press_pump"),
            commands.train_argv(plan, LAYOUT, "press_pump", run, "cpu"),
            commands.eval_argv(plan, LAYOUT, "press_pump", run, NOMINAL, "cpu")]  # fmt: skip


def changes(argv: list[str], base: list[str]) -> list[str]:
    return [a for a in argv if a not in base]


def test_both_studies_meet_recipe_combineds_validation_seeds_with_its_tokenizer(tmp_path):
    for plan in (WIDTH, IMAGE):
        assert plan.eval.split == "validation" and plan.eval.seeds == COMBINED.eval.seeds
        assert plan_tokenizer_bytes(plan, tmp_path) == plan_tokenizer_bytes(COMBINED, tmp_path)
    assert WIDTH.conditions("press_pump", CHOSEN) == IMAGE.conditions("press_pump", CHOSEN) == [NOMINAL]


def test_the_width_studys_base_run_is_recipe_combineds_and_the_wide_one_differs_only_in_its_widths():
    assert argvs(WIDTH, CHOSEN) == argvs(COMBINED, CHOSEN)  # so its nominal cell is recipe_combined's
    wide = f"{CHOSEN}_wide"
    assert WIDTH.primary == ((wide, CHOSEN),)
    train, base = argvs(WIDTH, wide)[2], argvs(WIDTH, CHOSEN)[2]
    assert changes(train, base) == [
        "--policy.vlm_width=256", "--policy.vlm_mlp_dim=512", "--policy.expert_width=128",
        "--policy.expert_mlp_dim=256", "--policy.vision_width=128", "--policy.vision_mlp_dim=256",
        f"--output_dir=/o/train/press_pump/{wide}",
    ]  # fmt: skip
    assert [plan_policy_parameters(WIDTH, run) for run in (CHOSEN, wide)] == [1_082_952, 3_796_104]


def test_the_image_study_changes_the_image_size_from_recording_to_evaluation_and_trains_a_quarter_of_the_steps():
    record, decode, train, evaluate = argvs(IMAGE, CHOSEN)
    base_record, base_decode, base_train, base_eval = argvs(COMBINED, CHOSEN)
    assert record[record.index("--image-size") + 1] == "96" and base_record[record.index("--image-size") + 1] == "64"
    assert changes(record, base_record) == ["96"] and decode == base_decode
    # a 96 px step costs about 4 of the 64 px ones: a quarter of the steps, its schedule decaying over them
    assert (IMAGE.train.steps, COMBINED.train.steps) == (1500, 6000)
    assert changes(train, base_train) == [
        "--policy.image_resolution=[96,96]", "--policy.scheduler_decay_steps=1500", "--steps=1500",
    ]  # fmt: skip
    assert changes(evaluate, base_eval) == ["--env.image_size=96"]
    assert plan_policy_parameters(IMAGE, CHOSEN) == 1_088_072  # 80 more patches' position embeddings of 64
