"""A DAgger round as a compared policy: its plan, its command lines, its stages and its report lines."""

import json

import pytest
from bench_argv import option
from bench_cells import cell
from bench_stages import needs
from force_adapter_bench import commands
from force_adapter_bench.layout import Layout
from force_adapter_bench.ownership import stage_definitions
from force_adapter_bench.plan_file import load_plan, parse_plan
from force_adapter_bench.report import render_markdown, stage_walls
from force_adapter_bench.stages import stage_graph

DAGGER = (
    'name = "d"\ntasks = ["press_pump"]\nfusions = ["none", "wide", "wide_dagger"]\n'
    '[variants.wide]\nfusion = "fvlmoe"\nforce_adapter = {num_experts = 2}\npolicy = {expert_mlp_dim = 96}\n'
    '[variants.wide_dagger]\ndagger_of = "wide"\n'
    "[record]\ndecode = true\n[train]\nseeds = 2\n[dagger]\nepisodes = 30\nseed = 300000\n"
)
LAYOUT = Layout(commands.Path("/o"), commands.Path("/r"))


def test_a_dagger_variant_takes_its_base_policys_settings_and_pairs_runs_by_training_seed():
    plan = parse_plan(DAGGER)
    assert plan.runs_of("wide_dagger") == ("wide_dagger", "wide_dagger_seed1001")
    assert [plan.dagger_base(r) for r in plan.runs] == [None, None, None, None, "wide", "wide_seed1001"]
    assert plan.adapter_options("wide_dagger_seed1001") == plan.adapter_options("wide")
    assert plan.policy_fields("wide_dagger") == plan.policy_fields("wide") and plan.reads_force("wide_dagger")
    assert plan.train_seed_of("wide_dagger_seed1001") == plan.train_seed_of("wide_seed1001") == 1001
    assert plan.conditions("press_pump", "wide_dagger") == plan.conditions("press_pump", "wide")
    assert plan.dagger.seeds == list(range(300_000, 300_030))


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (('dagger_of = "wide"', 'dagger_of = "wide"\nfusion = "fvlmoe"'),
         r"\[variants.wide_dagger\] is a DAgger round of 'wide' and takes all its settings; it must not set \['fusion'\]"),
        (('dagger_of = "wide"', 'dagger_of = "narrow"'), r"dagger_of names 'narrow', no fusion"),
        (('"wide", "wide_dagger"]', '"wide_dagger"]'),
         r"DAgger round of 'wide', which is not one of fusions \['none', 'wide_dagger'\]: its runs must be trained"),
        (('[variants.wide_dagger]', '[variants.again]\ndagger_of = "wide_dagger"\n[variants.wide_dagger]'),
         r"\[variants.again\] is a DAgger round of 'wide_dagger', itself a DAgger round; one round is supported"),
        (("num_experts = 2}", "num_experts = 2, force_history = 3}"),
         r"'wide' trains on force windows \(3, 0\), which labelled episodes do not carry"),
        (("seed = 300000", "seed = 100010"), r"the DAgger seeds 100010..100039 overlap the evaluation seeds 100000..100049"),
        (("seed = 300000", "seed = 50000"), r"the DAgger seeds 50000..50029 overlap the validation seeds"),
        (("seed = 300000", "seed = 20"), r"the DAgger seeds 20..49 overlap the recording seeds 0..149"),
        (("episodes = 30", "episodes = 0"), r"dagger.episodes must be > 0 and its seeds in 0..4294967295, got 0 and dagger.seed = 300000"),
        (("episodes = 30", "episodes = 'all'"), r"dagger.episodes must be a int, got 'all'"),
    ],
)  # fmt: skip
def test_bad_dagger_rounds_are_refused_naming_the_field(change, message):
    with pytest.raises(ValueError, match=message):
        parse_plan(DAGGER.replace(*change))


def test_a_round_labels_its_base_runs_episodes_and_merges_them_after_the_decoded_recording():
    plan = parse_plan(DAGGER)
    folder = "/o/dagger/press_pump/wide_seed1001"
    label = commands.label_argv(plan, LAYOUT, "press_pump", "wide_seed1001", "cpu")
    assert option(label, "policy.path") == "/o/train/press_pump/wide_seed1001/checkpoints/last/pretrained_model"
    assert option(label, "env.expert_labels") == f"{folder}/labels" and option(label, "seed") == "300000"
    assert option(label, "eval.n_episodes") == "30" and option(label, "env.metrics_path") == f"{folder}/metrics.jsonl"
    dataset = commands.labelled_dataset_argv(plan, LAYOUT, "press_pump", "wide_seed1001")
    assert dataset[1:] == ["--labels", f"{folder}/labels", "--root", f"{folder}/labelled",
                           "--repo-id", "local/forcesim_press_pump_labelled", "--images"]  # fmt: skip
    merge = commands.merge_argv(plan, LAYOUT, "press_pump", "wide_seed1001")
    assert option(merge, "operation.roots") == f"['/o/data/press_pump__images', '{folder}/labelled']"
    assert option(merge, "new_root") == f"{folder}/aggregated" and option(merge, "operation.type") == "merge"
    videos = parse_plan(DAGGER.replace("decode = true", "decode = false"))
    assert "--images" not in commands.labelled_dataset_argv(videos, LAYOUT, "press_pump", "wide")
    assert "/o/data/press_pump'" in option(commands.merge_argv(videos, LAYOUT, "press_pump", "wide"), "operation.roots")


def test_a_dagger_run_trains_as_its_base_run_does_but_on_the_aggregated_dataset():
    plan = parse_plan(DAGGER)
    base = commands.train_argv(plan, LAYOUT, "press_pump", "wide_seed1001", "cpu")
    dagger = commands.train_argv(plan, LAYOUT, "press_pump", "wide_dagger_seed1001", "cpu")
    assert option(dagger, "dataset.root") == "/o/dagger/press_pump/wide_seed1001/aggregated"
    assert option(dagger, "output_dir") == "/o/train/press_pump/wide_dagger_seed1001"
    differing = {arg.split("=")[0] for arg in set(base) ^ set(dagger)}
    assert differing == {"--dataset.root", "--output_dir"}


def mark(layout, stage, **details):
    path = layout.stage_record(stage)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"wall_s": 1.0, **details}))


def test_each_round_runs_after_its_base_training_and_before_its_own_training(tmp_path):
    plan = parse_plan(DAGGER)
    layout = Layout(tmp_path / "o", tmp_path / "r")
    stages = {s.name: s for s in stage_graph(plan, layout, "cpu")}
    names = list(stages)
    for run, base in (("wide_dagger", "wide"), ("wide_dagger_seed1001", "wide_seed1001")):
        assert needs(stages[f"dagger/press_pump/{base}"]) == (f"train/press_pump/{base}", "decode/press_pump")
        assert needs(stages[f"train/press_pump/{run}"]) == (f"dagger/press_pump/{base}", "tokenizer")
        assert names.index(f"eval/press_pump/{base}/nominal") < names.index(f"dagger/press_pump/{base}")
        assert stages[f"dagger/press_pump/{base}"].has_work


def test_a_fresh_machine_trains_a_base_run_again_only_while_its_round_is_unfinished(tmp_path):
    plan = parse_plan(DAGGER)
    layout = Layout(tmp_path / "o", tmp_path / "r")
    (layout.results / "cells").mkdir(parents=True)
    for task, run, condition in plan.cells():  # every cell but the DAgger runs' kept from another machine
        if not run.startswith("wide_dagger"):
            layout.cell_result(task, run, condition).write_text("{}")
    to_run = [s.name for s in stage_graph(plan, layout, "cpu") if s.has_work]
    assert {"train/press_pump/wide", "train/press_pump/wide_seed1001", "dagger/press_pump/wide"} <= set(to_run)
    assert not any(name.startswith(("train/press_pump/none", "eval/press_pump/wide/")) for name in to_run)
    mark(layout, "dagger/press_pump/wide", episodes=30)  # this round is done: its base is not needed again
    stages = stage_graph(plan, layout, "cpu")
    to_run = [s.name for s in stages if s.has_work]
    assert "train/press_pump/wide" not in to_run and "dagger/press_pump/wide" not in to_run
    assert {"train/press_pump/wide_seed1001", "train/press_pump/wide_dagger", "decode/press_pump"} <= set(to_run)
    assert {str(need) for s in stages for need in s.needs} <= {s.name for s in stages}  # what the scheduler asks
    # the finished round still names its base training, which has no work
    assert needs({s.name: s for s in stages}["dagger/press_pump/wide"]) == (
        "train/press_pump/wide",
        "decode/press_pump",
    )


def test_a_round_is_defined_by_its_commands_and_its_base_training():
    plan, layout = parse_plan(DAGGER), Layout(commands.Path("/o"), commands.Path("/r"))
    before = {str(stage): lines for stage, lines in stage_definitions(plan, layout).items()}
    after = stage_definitions(parse_plan(DAGGER.replace("episodes = 30", "episodes = 40")), layout)
    changed = {str(stage) for stage, definition in after.items() if definition != before[str(stage)]}
    assert {s.split("/")[1] if s.startswith("dagger") else s.split("/")[2] for s in changed} == {
        "press_pump", "wide_dagger", "wide_dagger_seed1001"
    }  # fmt: skip
    assert "dagger/press_pump/wide" in changed and "train/press_pump/wide" not in changed
    assert (
        before["train/press_pump/wide_dagger"][: len(before["train/press_pump/wide"])]
        == before["train/press_pump/wide"]
    )


def test_the_report_says_what_a_dagger_variant_trained_on_and_counts_its_round(tmp_path):
    plan = parse_plan(DAGGER.replace("seeds = 2", "seeds = 1"))
    round_ = {"labelled_run": "wide", "seeds": [300_000, 300_029], "wall_s": 120.0, "episodes": 30,
              "policy_successes": 9, "frames": 4000}  # fmt: skip
    cells = {("press_pump", f, "nominal"): cell("press_pump", f, "nominal", k, n=4, **extra)
             for f, k, extra in (("none", 1, {}), ("wide", 2, {}), ("wide_dagger", 3, {"dagger": round_}))}  # fmt: skip
    walls = stage_walls(tmp_path / "stages", cells, {})
    assert walls["dagger/press_pump/wide"] == 120.0
    text = render_markdown(plan, cells, walls, {"cpu": "c", "cores": 2, "python": "3.12"}, {})
    assert (
        "- wide_dagger: wide trained again (same settings and training seeds) on the recording plus 30 episodes of "
        "wide's own run of the same seed (seeds 300000-300029), every step labelled with the force-guided expert's "
        "action (DAgger); the labelled runs succeeded in 9 of 30" in text
    )
    assert "wide_dagger's own policy fields" not in text and "wide's own policy fields: `expert_mlp_dim=96`" in text
    assert "dagger 2.0 min" in text


def test_the_shipped_dagger_plans_base_runs_are_recipe_replans_runs():
    dagger, replan = load_plan("recipe_dagger"), load_plan("recipe_replan")
    for run in ("none", "fvlmoe"):
        assert commands.train_argv(dagger, LAYOUT, "press_pump", run, "cpu") == commands.train_argv(
            replan, LAYOUT, "press_pump", run, "cpu"
        )
        assert commands.eval_argv(dagger, LAYOUT, "press_pump", run, "nominal", "cpu") == commands.eval_argv(
            replan, LAYOUT, "press_pump", run, "nominal", "cpu"
        )
    assert [dagger.dagger_base(run) for run in dagger.runs] == [None, None, "none", "fvlmoe"]
