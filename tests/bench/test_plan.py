"""Plans: the shipped ones load, and every bad key, task, variant, fusion or seed range is refused by name."""

from pathlib import Path

import pytest
from force_adapter_bench.conditions import FORCE_REPLAY, FORCE_ZERO, NOISY_SENSOR, NOMINAL
from force_adapter_bench.layout import Layout
from force_adapter_bench.ownership import stage_definitions
from force_adapter_bench.plan_file import load_plan, parse_plan, shipped_plans

from force_adapter.fusions import FUSIONS

MINIMAL = 'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\n'


def test_the_shipped_plans_load_and_keep_evaluation_seeds_apart_from_recorded_ones():
    demo, paper = load_plan("demo"), load_plan("paper")
    assert demo.tasks == ("press_pump",) and demo.fusions == ("shipped_none", "shipped_fvlmoe", "none", "fvlmoe")
    assert set(paper.tasks) == {"insert_plug", "press_pump", "wipe_board"}
    assert set(paper.fusions) == {"none", "state_concat", "fvlmoe"}
    assert paper.record.episodes >= 50 and paper.eval.episodes >= 50
    for plan in (demo, paper):
        assert plan.eval.seed >= plan.record.seed + 3 * plan.record.episodes


def test_the_host_plans_run_one_task_without_and_with_the_adapter_on_each_new_host():
    for name, policy_type in (("hosts_pi05", "pi05_force"), ("hosts_smolvla", "smolvla_force")):
        plan = load_plan(name)
        assert (plan.policy_type, plan.tasks, plan.fusions) == (policy_type, ("press_pump",), ("none", "fvlmoe"))
        assert plan.eval.episodes >= 50 and plan.eval.seed >= plan.record.seed + 3 * plan.record.episodes


def test_the_ablations_plan_compares_every_fusion_with_the_paper_plans_runs_as_its_baselines():
    ablations, paper = load_plan("ablations"), load_plan("paper")
    assert ablations.tasks == ("insert_plug", "press_pump") and set(FUSIONS) < set(ablations.fusions)
    assert ablations.adapter_options("fvlmoe_history") == {"fusion": "fvlmoe", "force_history": 4}
    assert ablations.force_windows("fvlmoe_future_force") == (1, ablations.train.policy["chunk_size"])
    # none, state_concat and fvlmoe on these tasks are the paper plan's runs: the same inputs everywhere
    same = ("policy_type", "image_size", "record", "train")
    assert [getattr(ablations, key) for key in same] == [getattr(paper, key) for key in same]
    assert set(ablations.vocabulary_tasks) == set(paper.vocabulary_tasks) and set(ablations.tasks) < set(paper.tasks)
    evaluation = ("episodes", "batch_size", "seed", "sensitivity")
    assert [getattr(ablations.eval, key) for key in evaluation] == [getattr(paper.eval, key) for key in evaluation]
    assert ablations.eval.episodes >= 50 and ablations.eval.sensitivity


def test_the_recheck_plan_is_the_paper_plans_press_pump_fvlmoe_run():
    """Same recording, tokenizer words, model, training and evaluation seeds: only the software differs."""
    recheck, paper = load_plan("paper_press_pump_fvlmoe"), load_plan("paper")
    assert (recheck.tasks, recheck.fusions, recheck.policy_type) == (("press_pump",), ("fvlmoe",), paper.policy_type)
    assert set(recheck.vocabulary_tasks) == set(paper.vocabulary_tasks) and recheck.image_size == paper.image_size
    assert (recheck.record, recheck.train) == (paper.record, paper.train)
    evaluation = ("seed", "episodes", "batch_size")
    assert [getattr(recheck.eval, key) for key in evaluation] == [getattr(paper.eval, key) for key in evaluation]
    assert recheck.cells() == [("press_pump", "fvlmoe", NOMINAL)]


def test_published_rates_are_read_and_change_no_stage():
    published = parse_plan(MINIMAL + '[published]\nsource = "a paper"\nsuccess = {press_pump = {fvlmoe = 0.8}}\n')
    assert published.published.success == {"press_pump": {"fvlmoe": 0.8}} and published.published.source == "a paper"
    layout = Layout(Path("/o"), Path("/r"))  # the same runs: a folder of results stays the plan's
    assert stage_definitions(published, layout) == stage_definitions(parse_plan(MINIMAL), layout)
    ablations = load_plan("ablations").published.success["insert_plug"]
    assert ablations == {"none": 0.45, "linear_before_vlm": 0.55, "moe_before_vlm": 0.0, "concat_after_vlm": 0.6,
                         "fvlmoe": 0.8}  # fmt: skip


def test_cells_cover_sensitivity_for_force_readers_and_every_variant_for_generalization():
    plan = parse_plan(MINIMAL + "[eval]\ngeneralization = true\nnoisy_sensor = {force_noise = 0.5}\n")
    assert plan.conditions("press_pump", "none") == [NOMINAL, "variant_high", "variant_occluded", NOISY_SENSOR]
    assert plan.conditions("press_pump", "fvlmoe")[:3] == [NOMINAL, FORCE_ZERO, FORCE_REPLAY]
    assert len(plan.cells()) == 4 + 6


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            'name = "t"\ntasks = ["peel_cucumber"]\nfusions = ["none"]\n',
            "tasks names unknown task 'peel_cucumber'; tasks: ",
        ),
        (MINIMAL + 'vocabulary = ["peel"]\n', "vocabulary names unknown task 'peel'; tasks: "),
        ('name = "t"\ntasks = ["press_pump"]\nfusions = ["film"]\n', "unknown fusion 'film'; fusions: "),
        (MINIMAL + "colour = 1\n", r"plan plan: unknown keys \['colour'\]"),
        (MINIMAL + "[train]\nstep = 3\n", r"plan \[train\]: unknown keys \['step'\]"),
        (MINIMAL + "[train]\nsteps = 'many'\n", "train.steps must be a int, got 'many'"),
        (MINIMAL + "[eval]\nepisodes = 0\n", "eval.episodes must be > 0, got 0"),
        (MINIMAL + "image_size = 16\n", r"image_size must be in 32..2048 \(the video encoder's minimum"),
        (MINIMAL + "image_size = 100000\n", r"image_size must be in 32..2048 .*offscreen maximum\), got 100000"),
        (MINIMAL + "[eval]\nseed = 10\n", "evaluation seeds 10..59 overlap the seeds recording may use"),
        (MINIMAL + "[train.policy]\ndevice = 'cuda'\n", "must not set 'device'"),
        ('name = "t"\ntasks = ["press_pump"]\n', "missing key 'fusions'"),
        (MINIMAL + "[eval]\nnoisy_sensor = {force_nois = 1.0}\n", "eval.noisy_sensor has unknown key 'force_nois'"),
        # values every stage checks only when it runs: refused before the first stage (issue 27, item 8)
        (MINIMAL + "[eval]\nnoisy_sensor = {force_noise = -0.5}\n", "SensorModel.force_noise must be >= 0, got -0.5"),
        (
            MINIMAL + "[record]\nseed = -1\n",
            r"record.seed must be in 0..4294967146 \(its 150 seeds below 2\*\*32\), got -1",
        ),
        (MINIMAL + "[train]\nseed = -3\n", r"train.seed must be in 0..4294967295 .*got -3"),
        (MINIMAL + "[eval]\nseed = -1000\n", r"eval.seed must be in 0..4294967246 .*got -1000"),
        # seeds numpy refuses: they failed after recording and training, and fixing them was refused then
        (MINIMAL + "[train]\nseed = 4294967296\n", r"train.seed must be in 0..4294967295 .*got 4294967296"),
        (MINIMAL + "[eval]\nseed = 4294967290\n", r"eval.seed must be in 0..4294967246 \(its 50 seeds"),
        (MINIMAL + "[train.policy]\noptimizer_lr = nan\n", r"learning rates that are not finite .*'optimizer_lr': nan"),
        (MINIMAL + "[train.policy]\noptimizer_lr = -1e-4\n", r"learning rates .*'optimizer_lr': -0.0001"),
        (MINIMAL + "[train.policy]\noptimizer_lr = 0.0\n", r"learning rates .*'optimizer_lr': 0.0"),
        (MINIMAL + "[train.policy]\nscheduler_decay_lr = inf\n", r"learning rates .*'scheduler_decay_lr': inf"),
        (MINIMAL + 'policy_type = "pi9_force"\n', "unknown policy_type 'pi9_force': no installed package"),
        (MINIMAL + "[train.policy]\nvlm_widht = 64\n", "for 'none' does not .* `vlm_widht` are not valid for PI0Force"),
        (MINIMAL + "[train.policy]\nvlm_width = 'wide'\n", "`vlm_width`: Couldn't parse 'wide' into an int"),
        (MINIMAL + "[train.policy]\nimage_resolution = [48, 48]\n", r"must be a multiple of vision_patch_size \(14\)"),
        (
            MINIMAL + 'policy_type = "pi05_force"\n[train.policy]\nuse_visual_memory = true\n',
            "does not make a pi05_force config: .*use_visual_memory",
        ),
        (MINIMAL + "[variants.h]\nforce_adapter = {force_history = 3}\n", r"\[variants.h\] must name its fusion"),
        (MINIMAL + '[variants.h]\nfusion = "fvlmoe"\nforce_adapter = {history = 3}\n', r"unknown keys \['history'\]"),
        (
            MINIMAL + '[variants.h]\nfusion = "none"\nforce_adapter = {force_history = 3}\n',
            "force_history is an option of FVLMoE",
        ),
        (MINIMAL + '[variants.fvlmoe]\nfusion = "fvlmoe"\n', "variant 'fvlmoe' has a fusion's name"),
        ('name = "t"\ntasks = ["press_pump"]\nfusions = ["h"]\n', r"unknown fusion 'h'; fusions: .*variants: \[\]"),
        (MINIMAL + '[published]\nsource = "p"\n', r"\[published\] must have 'success'"),
        (MINIMAL + '[published]\nsource = "p"\nsuccess = {insert_plug = {none = 0.4}}\n', "names task 'insert_plug'"),
        (MINIMAL + '[published]\nsource = "p"\nsuccess = {press_pump = {film = 0.4}}\n', r"names \['film'\]"),
        (MINIMAL + '[published]\nsource = "p"\nsuccess = {press_pump = {none = 45}}\n', "rate in \\[0, 1\\], got 45"),
        # names that become folders: a variant "" was another policy's training folder, "../.." outside the output
        (MINIMAL.replace('"t"', '"../../x"'), r"name '../../x' must be an identifier"),
        (MINIMAL + '[variants.""]\nfusion = "fvlmoe"\n', "variant '' must be an identifier"),
        (MINIMAL + '[variants."../../../x"]\nfusion = "fvlmoe"\n', r"variant '../../../x' must be an identifier"),
    ],
)
def test_bad_plans_are_refused_naming_the_field(text, message):
    with pytest.raises(ValueError, match=message):
        parse_plan(text)


def test_unknown_plan_names_list_the_shipped_ones(tmp_path):
    with pytest.raises(
        ValueError,
        match=r"unknown plan 'nope'; shipped plans: \['ablations', 'claims', 'demo', 'demo_policies', 'hosts_pi05', 'hosts_smolvla', 'paper', 'paper_press_pump_fvlmoe', 'pi05_gap', 'pi05_gap_evaluation', 'press_pump_v1', 'recipe_camera', 'recipe_combined', 'recipe_dagger', 'recipe_data', 'recipe_evaluation', 'recipe_flow', 'recipe_image', 'recipe_replan', 'recipe_steps', 'recipe_width', 'robustness', 'robustness_evaluation'\]",
    ):
        load_plan("nope")
    with pytest.raises(FileNotFoundError, match="does not exist"):
        load_plan(tmp_path / "missing.toml")


@pytest.mark.parametrize("name", shipped_plans())
def test_each_shipped_plans_policy_fields_build_its_policy_type(name):
    import lerobot_policy_pi0_force  # noqa: F401
    import lerobot_policy_pi05_force  # noqa: F401  (registers the types, as LeRobot's plugin discovery does)
    import lerobot_policy_smolvla_force  # noqa: F401
    from lerobot.configs import PreTrainedConfig

    plan = load_plan(name)
    fields = {k: tuple(v) if isinstance(v, list) else v for k, v in plan.train.policy.items()}
    config = PreTrainedConfig.get_choice_class(plan.policy_type)(device="cpu", **fields)
    assert config.type == plan.policy_type and config.chunk_size == plan.train.policy["chunk_size"]


def test_a_shipped_plans_name_is_the_plan_even_beside_a_folder_of_that_name(tmp_path, monkeypatch):
    """``force-adapter-bench run demo`` in a folder holding ``demo/`` said the plan file demo did not exist."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "demo").mkdir()
    assert load_plan("demo").name == "demo"
    with pytest.raises(FileNotFoundError, match="plan file missing.toml does not exist"):
        load_plan("missing.toml")
