"""Training seeds, the validation split, capacity controls and decoded recordings, from plan to command line."""

import pytest
from bench_argv import option
from bench_stages import do, needs
from force_adapter_bench import commands
from force_adapter_bench.conditions import NOMINAL
from force_adapter_bench.layout import Layout
from force_adapter_bench.ownership import stage_definitions
from force_adapter_bench.plan_file import load_plan, parse_plan
from force_adapter_bench.stages import stage_graph
from plan_policy import plan_policy_parameters
from plan_tokenizer import plan_tokenizer_bytes

BASE = 'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\n'
SEEDED = BASE + "[train]\nseed = 7\nseeds = 3\n"
CONTROLS = (
    'name = "c"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe", "fvlmoe_constant", "none_wide"]\n'
    '[variants.fvlmoe_constant]\nfusion = "fvlmoe"\nforce_adapter = {constant_force = true}\n'
    '[variants.none_wide]\nfusion = "none"\npolicy = {expert_mlp_dim = 96}\n'
    "[train.policy]\nexpert_width = 64\nexpert_mlp_dim = 64\n"
)
LAYOUT = Layout(commands.Path("/o"), commands.Path("/r"))


def test_each_policy_is_trained_once_per_training_seed_under_its_own_run_name():
    plan = parse_plan(SEEDED)
    assert plan.runs_of("fvlmoe") == ("fvlmoe", "fvlmoe_seed8", "fvlmoe_seed9")
    assert plan.runs == ("none", "none_seed8", "none_seed9", "fvlmoe", "fvlmoe_seed8", "fvlmoe_seed9")
    assert [plan.train_seed_of(run) for run in plan.runs_of("none")] == [7, 8, 9]
    assert plan.policy_of("fvlmoe_seed9") == "fvlmoe" and plan.reads_force("fvlmoe_seed8")
    assert plan.conditions("press_pump", "fvlmoe_seed8") == plan.conditions("press_pump", "fvlmoe")
    assert len(plan.cells()) == 3 * len(parse_plan(BASE).cells())  # every cell, once per seed
    with pytest.raises(KeyError, match="'fvlmoe_seed10' is no compared policy or run"):
        plan.policy_of("fvlmoe_seed10")
    argv = commands.train_argv(plan, LAYOUT, "press_pump", "fvlmoe_seed9", "cpu")
    assert option(argv, "seed") == "9" and option(argv, "output_dir") == "/o/train/press_pump/fvlmoe_seed9"
    assert option(argv, "policy.force_adapter.fusion") == "fvlmoe"
    first = commands.train_argv(plan, LAYOUT, "press_pump", "fvlmoe", "cpu")
    assert [a for a in first if not a.startswith(("--seed", "--output_dir"))] == [
        a for a in argv if not a.startswith(("--seed", "--output_dir"))
    ]  # the runs of a policy differ only in their seed and folder
    evaluation = commands.eval_argv(plan, LAYOUT, "press_pump", "fvlmoe_seed8", NOMINAL, "cpu")
    assert option(evaluation, "policy.path").startswith("/o/train/press_pump/fvlmoe_seed8/")


def test_every_run_has_its_training_and_cells_and_a_policys_runs_share_one_windows_stage(tmp_path):
    plan = parse_plan(
        SEEDED.replace('"fvlmoe"]', '"fvlmoe", "h"]')
        + '[variants.h]\nfusion = "fvlmoe"\nforce_adapter = {force_history = 2}\n'
    )
    stages = stage_graph(plan, Layout(tmp_path / "o", tmp_path / "r"), "cpu")
    names = [s.name for s in stages]
    assert [n for n in names if n.startswith("train/")] == [f"train/press_pump/{r}" for r in plan.runs]
    assert names.count("windows/press_pump/h") == 1
    for run in plan.runs_of("h"):
        (stage,) = [s for s in stages if s.name == f"train/press_pump/{run}"]
        assert "windows/press_pump/h" in needs(stage)
        argv = commands.train_argv(plan, Layout(tmp_path / "o", tmp_path / "r"), "press_pump", run, "cpu")
        assert option(argv, "dataset.root") == str(tmp_path / "o" / "data" / "press_pump__h")
    assert {f"eval/press_pump/{r}/nominal" for r in plan.runs} <= set(names)
    assert set(map(str, stage_definitions(plan, LAYOUT))) >= {f"train/press_pump/{r}" for r in plan.runs}


def test_a_policy_named_like_another_policys_run_is_refused():
    text = SEEDED.replace('"fvlmoe"]', '"fvlmoe", "none_seed8"]') + '[variants.none_seed8]\nfusion = "fvlmoe"\n'
    with pytest.raises(ValueError, match=r"compared policies \['none_seed8'\] have the name of another policy's run"):
        parse_plan(text)
    with pytest.raises(ValueError, match="train.seeds must be > 0, got 0"):
        parse_plan(BASE + "[train]\nseeds = 0\n")


def test_a_validation_plan_meets_the_validation_seeds_and_its_references_too():
    plan = parse_plan(BASE + "[eval]\nsplit = 'validation'\nvalidation_seed = 60000\nepisodes = 5\n")
    assert plan.eval.seeds == [60000, 60001, 60002, 60003, 60004]
    assert option(commands.eval_argv(plan, LAYOUT, "press_pump", "none", NOMINAL, "cpu"), "seed") == "60000"
    reference = commands.reference_argv(plan, LAYOUT, "press_pump", "blind_expert")
    assert reference[reference.index("--seed") + 1] == "60000"
    evaluation = parse_plan(BASE + "[eval]\nepisodes = 5\n")
    assert evaluation.eval.split == "evaluation" and evaluation.eval.seeds[0] == 100_000


@pytest.mark.parametrize(
    ("eval_table", "message"),
    [
        ("split = 'test'", "eval.split must be 'validation' or 'evaluation', got 'test'"),
        ("split = 'validation'\nvalidation_seed = 99990", r"validation seeds 99990..100039 must end before the eval"),
        (
            "split = 'validation'\nvalidation_seed = 100",
            "validation seeds 100..149 overlap the seeds recording may use",
        ),
        ("split = 'validation'\nvalidation_seed = -1", r"eval.validation_seed must be in 0..4294967246 .*got -1"),
    ],
)
def test_validation_seeds_apart_from_recording_and_evaluation_seeds(eval_table, message):
    with pytest.raises(ValueError, match=message):
        parse_plan(BASE + f"[eval]\n{eval_table}\n")


def test_the_capacity_controls_get_no_force_information_and_their_own_fields():
    plan = parse_plan(CONTROLS)
    assert plan.reads_force("fvlmoe") and not plan.reads_force("fvlmoe_constant") and plan.has_fvlmoe("fvlmoe_constant")
    assert plan.conditions("press_pump", "fvlmoe_constant") == [NOMINAL]  # nothing to take away
    constant = commands.train_argv(plan, LAYOUT, "press_pump", "fvlmoe_constant", "cpu")
    assert option(constant, "policy.force_adapter.constant_force") == "true"
    wide = commands.train_argv(plan, LAYOUT, "press_pump", "none_wide", "cpu")
    assert option(wide, "policy.expert_mlp_dim") == "96" and option(wide, "policy.expert_width") == "64"
    assert option(commands.train_argv(plan, LAYOUT, "press_pump", "none", "cpu"), "policy.expert_mlp_dim") == "64"


@pytest.mark.parametrize(
    ("variant", "message"),
    [
        ("policy = {expert_mlp_dm = 96}", "for 'w' does not make a pi0_force config: .*expert_mlp_dm"),
        ("policy = {device = 'cuda'}", r"\[variants.w.policy\] must not set 'device'"),
        ("policy = 3", "variants.w.policy must be a dict, got 3"),
    ],
)
def test_a_variants_own_policy_fields_are_checked_when_the_plan_loads(variant, message):
    text = BASE.replace('"fvlmoe"]', '"fvlmoe", "w"]') + f'[variants.w]\nfusion = "none"\n{variant}\n'
    with pytest.raises(ValueError, match=message):
        parse_plan(text)


def test_a_decoded_recording_is_a_stage_the_trainings_and_windows_read(tmp_path):
    plan = parse_plan(
        BASE.replace('"fvlmoe"]', '"fvlmoe", "h"]')
        + '[variants.h]\nfusion = "fvlmoe"\nforce_adapter = {force_history = 2}\n[record]\ndecode = true\n'
    )
    layout = Layout(tmp_path / "o", tmp_path / "r")
    stages = {s.name: s for s in stage_graph(plan, layout, "cpu")}
    assert needs(stages["decode/press_pump"]) == ("record/press_pump",) and stages["decode/press_pump"].has_work
    assert "decode/press_pump" in needs(stages["train/press_pump/none"])
    assert needs(stages["windows/press_pump/h"]) == ("decode/press_pump",)
    decoded = str(layout.decoded_dataset("press_pump"))
    assert option(commands.train_argv(plan, layout, "press_pump", "none", "cpu"), "dataset.root") == decoded
    windows = commands.windows_argv(plan, layout, "press_pump", "h")
    assert windows[windows.index("--input-root") + 1] == decoded
    decode = commands.decode_argv(plan, layout, "press_pump")
    assert decode[decode.index("--input-root") + 1] == str(layout.dataset("press_pump"))
    plain = parse_plan(BASE)
    assert "decode/press_pump" not in {s.name for s in stage_graph(plain, layout, "cpu")}
    assert option(commands.train_argv(plain, layout, "press_pump", "none", "cpu"), "dataset.root") == str(
        layout.dataset("press_pump")
    )


def test_the_claims_plan_trains_every_policy_with_three_seeds_beside_capacity_controls_of_fvlmoes_size():
    plan = load_plan("claims")
    assert plan.train.seeds >= 3 and plan.eval.split == "evaluation" and plan.eval.episodes >= 50
    assert [plan.fusion_of(name) for name in plan.fusions] == ["none", "state_concat", "fvlmoe", "fvlmoe", "none"]
    assert "press_pump" in plan.tasks
    fvlmoe = "fvlmoe_flow4_augmented"
    assert {baseline for policy, baseline in plan.primary if policy == fvlmoe} == set(plan.fusions) - {fvlmoe}
    assert not plan.reads_force("fvlmoe_flow4_constant_force") and not plan.reads_force("none_flow4_wide")
    counts = {name: plan_policy_parameters(plan, name) for name in plan.fusions}
    assert counts["fvlmoe_flow4_constant_force"] == counts[fvlmoe] > counts["none_flow4"]
    assert abs(counts["none_flow4_wide"] - counts[fvlmoe]) <= 0.02 * counts[fvlmoe]
    assert counts == {
        "none_flow4": 841_352,
        "state_concat_flow4_augmented": 841_352,
        fvlmoe: 1_082_952,
        "fvlmoe_flow4_constant_force": 1_082_952,
        "none_flow4_wide": 1_083_272,
    }  # the figures the plan's comments give


def test_every_claims_policy_takes_the_recipe_and_the_controls_differ_from_fvlmoe_only_in_what_they_control():
    plan, chosen = load_plan("claims"), load_plan("recipe_combined")
    recipe = chosen.adapter_options("fvlmoe_flow4_augmented")
    assert all(plan.adapter_options(name)["flow_samples"] == 4 for name in plan.fusions)
    for name in ("state_concat_flow4_augmented", "fvlmoe_flow4_augmented", "fvlmoe_flow4_constant_force"):
        assert plan.adapter_options(name)["augmentation"] == recipe["augmentation"]
    assert plan.adapter_options("fvlmoe_flow4_augmented") == recipe
    assert plan.adapter_options("fvlmoe_flow4_constant_force") == {**recipe, "constant_force": True}
    assert plan.adapter_options("none_flow4_wide") == plan.adapter_options("none_flow4")
    assert plan.policy_fields("none_flow4_wide") == {**plan.policy_fields("none_flow4"), "expert_mlp_dim": 443}


def test_a_learning_curve_evaluates_earlier_checkpoints_of_every_run():
    plan = parse_plan(
        SEEDED.replace("seeds = 3", "seeds = 2\nsteps = 3000\nsave_freq = 500") + "[eval]\ncurve = [1000, 2000]\n"
    )
    assert plan.conditions("press_pump", "none_seed8") == ["nominal", "step_1000", "step_2000"]
    argv = commands.eval_argv(plan, LAYOUT, "press_pump", "none_seed8", "step_1000", "cpu")
    assert option(argv, "policy.path") == "/o/train/press_pump/none_seed8/checkpoints/001000/pretrained_model"
    nominal = commands.eval_argv(plan, LAYOUT, "press_pump", "none_seed8", NOMINAL, "cpu")
    assert option(nominal, "policy.path") == "/o/train/press_pump/none_seed8/checkpoints/last/pretrained_model"


@pytest.mark.parametrize(
    ("curve", "message"),
    [
        ("[250]", r"eval.curve steps must be checkpoints before the last \(multiples of train.save_freq = 500"),
        ("[4000]", "below train.steps = 4000\\), got 4000"),
        ("[500, 500]", r"eval.curve must not repeat a step, got \[500, 500\]"),
        ("500", "eval.curve must be a list, got 500"),
    ],
)
def test_a_learning_curve_needs_checkpoints_the_training_saves(curve, message):
    with pytest.raises(ValueError, match=message):
        parse_plan(BASE + f"[eval]\ncurve = {curve}\n")


def test_actions_per_chunk_are_conditions_of_the_same_checkpoint_replanning_after_k_actions():
    plan = parse_plan(BASE + "[train.policy]\nchunk_size = 20\nn_action_steps = 2\n[eval]\naction_steps = [1, 10]\n")
    assert plan.conditions("press_pump", "none") == ["nominal", "actions_1", "actions_10"]
    argv = commands.eval_argv(plan, LAYOUT, "press_pump", "fvlmoe", "actions_10", "cpu")
    assert option(argv, "policy.n_action_steps") == "10"
    assert option(argv, "policy.path") == "/o/train/press_pump/fvlmoe/checkpoints/last/pretrained_model"
    assert not [a for a in commands.eval_argv(plan, LAYOUT, "press_pump", "fvlmoe", NOMINAL, "cpu") if "n_action" in a]


@pytest.mark.parametrize(
    ("steps", "message"),
    [
        ("[2]", r"eval.action_steps holds 2, 'none''s own n_action_steps \(its cells are the nominal ones\)"),
        ("[0]", "eval.action_steps must be counts of actions > 0, got 0"),
        ("[5, 5]", r"eval.action_steps must not repeat a count, got \[5, 5\]"),
        ("[21]", r"eval.action_steps \[21\] exceed 'none''s chunk_size = 20: a chunk holds no more actions"),
    ],
)
def test_actions_per_chunk_must_fit_a_chunk_and_differ_from_the_trained_count(steps, message):
    with pytest.raises(ValueError, match=message):
        parse_plan(BASE + f"[train.policy]\nchunk_size = 20\nn_action_steps = 2\n[eval]\naction_steps = {steps}\n")


def test_a_variants_own_trained_count_of_actions_is_its_nominal_one():
    text = BASE.replace('"fvlmoe"]', '"fvlmoe", "long"]') + (
        '[variants.long]\nfusion = "none"\npolicy = {n_action_steps = 10}\n'
        "[train.policy]\nchunk_size = 20\nn_action_steps = 2\n[eval]\naction_steps = STEPS\n"
    )
    assert parse_plan(text.replace("STEPS", "[5]")).conditions("press_pump", "long") == ["nominal", "actions_5"]
    with pytest.raises(ValueError, match=r"holds 10, 'long''s own n_action_steps"):
        parse_plan(text.replace("STEPS", "[5, 10]"))


def test_the_recipe_study_is_the_paper_plans_recipe_on_validation_seeds():
    recipe, paper = load_plan("recipe_steps"), load_plan("paper")
    assert recipe.train == paper.train and recipe.image_size == paper.image_size
    assert (recipe.record.episodes, recipe.record.seed) == (paper.record.episodes, paper.record.seed)
    assert set(recipe.vocabulary_tasks) == set(paper.vocabulary_tasks)
    assert recipe.eval.split == "validation" and recipe.eval.seeds[-1] < paper.eval.seeds[0]
    assert recipe.eval.curve and max(recipe.eval.curve) < recipe.train.steps


def test_the_claims_plans_first_seed_runs_are_recipe_evaluations_on_both_tasks(tmp_path):
    """So a machine that ran recipe_evaluation lends claims those trainings, and their nominal cells."""
    claims, lender = load_plan("claims"), load_plan("recipe_evaluation")
    assert claims.train.seed == lender.train.seed
    for task in claims.tasks:
        assert commands.record_argv(claims, LAYOUT, task) == commands.record_argv(lender, LAYOUT, task)
        assert commands.decode_argv(claims, LAYOUT, task) == commands.decode_argv(lender, LAYOUT, task)
        for run in lender.fusions:
            trains = [commands.train_argv(plan, LAYOUT, task, run, "cpu") for plan in (claims, lender)]
            evals = [commands.eval_argv(plan, LAYOUT, task, run, NOMINAL, "cpu") for plan in (claims, lender)]
            assert trains[0] == trains[1] and evals[0] == evals[1]
    assert plan_tokenizer_bytes(claims, tmp_path) == plan_tokenizer_bytes(lender, tmp_path)


@pytest.mark.parametrize("name", ["claims", "robustness"])
def test_the_plans_still_to_run_take_the_recipe_chosen_on_validation_seeds(name):
    plan, chosen = load_plan(name), load_plan("recipe_replan")
    assert (plan.record.episodes, plan.record.seed, plan.record.decode) == (400, 0, True) == (
        chosen.record.episodes, chosen.record.seed, chosen.record.decode)  # fmt: skip
    fields = ("n_action_steps", "chunk_size", "vlm_width", "expert_width", "depth", "image_resolution", "optimizer_lr")
    assert {f: plan.train.policy[f] for f in fields} == {f: chosen.train.policy[f] for f in fields}
    assert plan.train.policy["n_action_steps"] == 10 and plan.train.steps == chosen.train.steps


def test_a_variant_with_force_augmentation_trains_with_its_dotted_flags_and_is_checked():
    text = BASE.replace('"fvlmoe"]', '"fvlmoe", "aug"]') + (
        '[variants.aug]\nfusion = "fvlmoe"\nforce_adapter = {augmentation = {force_noise = 0.5, scale_error = 0.1}}\n'
    )
    argv = commands.train_argv(parse_plan(text), LAYOUT, "press_pump", "aug", "cpu")
    assert option(argv, "policy.force_adapter.augmentation.force_noise") == "0.5"
    assert option(argv, "policy.force_adapter.augmentation.scale_error") == "0.1"
    with pytest.raises(ValueError, match=r"unknown augmentation keys \['noise'\]"):
        parse_plan(text.replace("force_noise", "noise"))


def test_a_decode_stage_runs_once_and_a_copy_left_whole_by_a_cut_off_run_is_kept(tmp_path):
    plan = parse_plan(BASE + "[record]\ndecode = true\n")
    layout = Layout(tmp_path / "o", tmp_path / "r")

    class Runner:
        def __init__(self):
            self.calls = []

        def run(self, argv, log):
            self.calls.append(argv)
            layout.decoded_dataset("press_pump").mkdir(parents=True)

    runner = Runner()
    do(plan, layout, runner, "decode/press_pump")
    assert runner.calls == [commands.decode_argv(plan, layout, "press_pump")]
    assert layout.stage_record("decode/press_pump").is_file()
    stages = {s.name: s for s in stage_graph(plan, layout, "cpu")}
    assert not stages["decode/press_pump"].has_work  # finished: its marker
    layout.stage_record("decode/press_pump").unlink()  # cut off after the copy was moved into place
    do(plan, layout, runner, "decode/press_pump")
    assert len(runner.calls) == 1 and layout.stage_record("decode/press_pump").is_file()


def test_a_new_recording_drops_the_decoded_copy_of_the_one_before(tmp_path):
    import numpy as np
    import pandas as pd

    plan = parse_plan(BASE + "[record]\nepisodes = 1\ndecode = true\n")
    layout = Layout(tmp_path / "o", tmp_path / "r")
    stale = layout.decoded_dataset("press_pump")
    stale.mkdir(parents=True)
    layout.stage_record("decode/press_pump").parent.mkdir(parents=True)
    layout.stage_record("decode/press_pump").write_text("{}")

    class OneEpisode:
        def run(self, argv, log):
            (layout.dataset("press_pump") / "data" / "chunk-000").mkdir(parents=True)
            frames = pd.DataFrame({"episode_index": [0], "observation.force": [np.zeros(6, np.float32)]})
            frames.to_parquet(layout.dataset("press_pump") / "data" / "chunk-000" / "file-000.parquet")

    do(plan, layout, OneEpisode(), "record/press_pump")
    assert not stale.exists() and not layout.stage_record("decode/press_pump").exists()
