"""Cell results from lerobot-eval's file and the simulator's metrics file; the report rendered on fixtures."""

import json
import re

import pytest
from bench_cells import cell
from force_adapter_bench.cells import summarize_eval
from force_adapter_bench.plan_file import parse_plan
from force_adapter_bench.report import load_cells, render_markdown, stage_walls, write_report
from force_adapter_bench.setup_section import software
from force_adapter_bench.stats import wilson_interval
from force_adapter_bench.tables import sensitivity_verdict

PLAN = parse_plan('name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\n[eval]\nepisodes = 4\n')


def write_eval(folder, successes, seeds, **changes):
    folder.mkdir(parents=True, exist_ok=True)
    info = {"per_task": [{"metrics": {"successes": successes}}]}
    (folder / "eval_info.json").write_text(json.dumps(info))
    lines = []
    for i, (seed, ok) in enumerate(zip(seeds, successes)):
        row = {"seed": seed, "is_success": ok, "unstable": False, "time_s": 2.0 + i, "peak_force": 10.0 + i,
               "mean_contact_force": 4.0, "max_stroke_fraction": 1.0 if ok else 0.5, **changes}  # fmt: skip
        lines.append(json.dumps(row))
    (folder / "metrics.jsonl").write_text("\n".join(reversed(lines)) + "\n")  # parallel envs: any order


def test_a_cell_joins_successes_and_metrics_on_seed(tmp_path):
    write_eval(tmp_path, [True, False, True, True], [5, 6, 7, 8])
    cell = summarize_eval(tmp_path / "eval_info.json", tmp_path / "metrics.jsonl", [5, 6, 7, 8])
    assert cell["successes"] == 3 and cell["success_rate"] == 0.75
    assert cell["wilson95"] == list(wilson_interval(3, 4))
    assert cell["time_to_success_s"] == pytest.approx((2 + 4 + 5) / 3)
    assert cell["mean_peak_force"] == 11.5 and cell["max_peak_force"] == 13.0
    assert cell["max_stroke_fraction"] == pytest.approx(3.5 / 4) and "wiped_fraction" not in cell
    assert cell["per_episode"] == [  # in seed order, whatever the metrics file's order
        {"seed": 5, "success": True, "peak_force": 10.0, "max_stroke_fraction": 1.0},
        {"seed": 6, "success": False, "peak_force": 11.0, "max_stroke_fraction": 0.5},
        {"seed": 7, "success": True, "peak_force": 12.0, "max_stroke_fraction": 1.0},
        {"seed": 8, "success": True, "peak_force": 13.0, "max_stroke_fraction": 1.0},
    ]


def test_the_report_names_the_software_of_its_cells_and_the_pin_of_cells_that_do_not():
    new = {"lerobot": "0.7.1", "transformers": "5.22.2", "torch": "2.11.0"}
    cells = {("t", "none", "nominal"): {"versions": new}, ("t", "fvlmoe", "nominal"): {"versions": new},
             ("t", "fvlmoe", "force_zero"): {}}  # fmt: skip
    assert software(cells) == (
        "lerobot 0.6.1 (not recorded in the cell; the pin of the commits that produced it): 1 cell; "
        "lerobot 0.7.1, transformers 5.22.2, torch 2.11.0: 2 cells"
    )


def test_missing_or_disagreeing_episodes_are_refused(tmp_path):
    write_eval(tmp_path, [True, False], [5, 6])
    with pytest.raises(ValueError, match=r"has no line for seeds \[7\]"):
        summarize_eval(tmp_path / "eval_info.json", tmp_path / "metrics.jsonl", [5, 7])
    with pytest.raises(ValueError, match="has 2 episodes, expected 3"):
        summarize_eval(tmp_path / "eval_info.json", tmp_path / "metrics.jsonl", [5, 6, 7])
    write_eval(tmp_path, [True, False], [5, 6], is_success=True)
    with pytest.raises(ValueError, match=r"disagree on the success of seeds \[6\]"):
        summarize_eval(tmp_path / "eval_info.json", tmp_path / "metrics.jsonl", [5, 6])


def test_the_verdict_says_when_a_policy_does_not_use_force():
    nominal = cell("p", "fvlmoe", "nominal", 20, 20)
    assert sensitivity_verdict(nominal, cell("p", "fvlmoe", "z", 20, 20), cell("p", "fvlmoe", "r", 20, 20)).startswith(
        "**not using force**"
    )
    assert sensitivity_verdict(nominal, cell("p", "fvlmoe", "z", 2, 20), None) == "uses force"
    assert sensitivity_verdict(nominal, cell("p", "fvlmoe", "z", 19, 20), None).startswith(
        "inconclusive: success drops by 5"
    )
    failing = cell("p", "fvlmoe", "nominal", 0, 20)  # nothing to lose: no verdict either way
    assert sensitivity_verdict(failing, cell("p", "fvlmoe", "z", 0, 20), None).startswith("not measurable")


def test_the_report_renders_the_tables_and_the_plots(tmp_path):
    zero = cell("press_pump", "fvlmoe", "force_zero", 0)
    zero["wilson95"][0] = 1e-17  # a bound a hair past the rate, as rounding left in early result files
    cells = [
        cell("press_pump", "none", "nominal", 1),
        cell("press_pump", "fvlmoe", "nominal", 4),
        zero,
        cell("press_pump", "fvlmoe", "force_replay", 1),
    ]
    for c in cells:
        (tmp_path / "cells").mkdir(exist_ok=True)
        (tmp_path / "cells" / f"{c['task']}__{c['fusion']}__{c['condition']}.json").write_text(json.dumps(c))
    text = render_markdown(PLAN, load_cells(tmp_path), {"train/press_pump/none": 60.0}, {"cpu": "x", "cores": 2,
                           "python": "3.12"})  # fmt: skip
    assert "| pi0 (no force) | 25% [5-70] | 25.0% [5-70] |" in text
    assert "| pi0 + FVLMoE (ForceVLA) | 100% [51-100] | 100.0% [51-100] |" in text
    assert "- `press_pump`: fvlmoe (100%) > none (25%); fvlmoe and none intervals overlap" in text
    assert "| `press_pump` | fvlmoe | 100% [51-100] | 0% [0-49] | 25% [5-70] | uses force |" in text
    assert "Partial" not in text and "none 1,010, fvlmoe 1,040" in text
    assert "the tokenizer knows the instructions of `press_pump`\n" in text
    report = write_report(PLAN, tmp_path, tmp_path / "no-stages")
    assert (tmp_path / "success_rate.png").stat().st_size > 1000 and (tmp_path / "peak_force.png").is_file()
    assert len(json.loads((tmp_path / "results.json").read_text())["cells"]) == 4
    assert "![success](success_rate.png)" in report.read_text()


def test_a_partial_report_says_so(tmp_path):
    (tmp_path / "cells").mkdir()
    c = cell("press_pump", "none", "nominal", 1)
    (tmp_path / "cells" / "press_pump__none__nominal.json").write_text(json.dumps(c))
    text = render_markdown(PLAN, load_cells(tmp_path), {}, {"cpu": "x", "cores": 2, "python": "3.12"})
    assert "**Partial**: 1 of 4 cells evaluated so far." in text and "| pi0 + FVLMoE (ForceVLA) | - | - |" in text


def test_the_rows_name_the_plans_base_policy(tmp_path):
    (tmp_path / "cells").mkdir()
    c = cell("press_pump", "none", "nominal", 1)
    (tmp_path / "cells" / "press_pump__none__nominal.json").write_text(json.dumps(c))
    pi05 = parse_plan('name = "t"\npolicy_type = "pi05_force"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\n')
    text = render_markdown(pi05, load_cells(tmp_path), {}, {"cpu": "x", "cores": 2, "python": "3.12"})
    assert "| pi05 (no force) | 25% [5-70] |" in text and "| pi05 + FVLMoE (ForceVLA) | - |" in text
    assert "pi0 " not in text


def test_equal_successes_are_ranked_as_a_tie():
    plan = parse_plan(
        'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "state_concat", "fvlmoe"]\n[eval]\nepisodes = 4\n'
    )
    cells = {(c["task"], c["fusion"], c["condition"]): c for c in
             (cell("press_pump", "none", "nominal", 0), cell("press_pump", "state_concat", "nominal", 1),
              cell("press_pump", "fvlmoe", "nominal", 1))}  # fmt: skip
    text = render_markdown(plan, cells, {}, {"cpu": "x", "cores": 2, "python": "3.12"})
    assert "- `press_pump`: state_concat (25%) = fvlmoe (25%) > none (0%); fvlmoe and none intervals overlap" in text


def test_published_rates_stand_beside_the_plans_own_with_their_source():
    plan = parse_plan(
        PLAN.source + '[published]\nsource = "A paper, Table 2"\nsuccess = {press_pump = {fvlmoe = 0.8}}\n'
    )
    cells = {("press_pump", "fvlmoe", "nominal"): cell("press_pump", "fvlmoe", "nominal", 4)}
    text = render_markdown(plan, cells, {}, {"cpu": "x", "cores": 2, "python": "3.12"})
    assert "| policy | `press_pump` | average | published: `press_pump` |" in text
    assert "| pi0 + FVLMoE (ForceVLA) | 100% [51-100] | 100.0% [51-100] | 80% |" in text
    assert "| pi0 (no force) | - | - | - |" in text and "Published: A paper, Table 2." in text


def test_a_variant_of_a_force_reading_fusion_has_its_sensitivity_row():
    plan = parse_plan(
        'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "history"]\n[eval]\nepisodes = 4\n'
        'sensitivity = true\n[variants.history]\nfusion = "fvlmoe"\nforce_adapter = { force_history = 4 }\n'
    )
    cells = {(c["task"], c["fusion"], c["condition"]): c for c in
             (cell("press_pump", "none", "nominal", 0), cell("press_pump", "history", "nominal", 4),
              cell("press_pump", "history", "force_zero", 0), cell("press_pump", "history", "force_replay", 1))}  # fmt: skip
    text = render_markdown(plan, cells, {}, {"cpu": "x", "cores": 2, "python": "3.12"})
    sensitivity = text.split("## Force sensitivity")[1].split("\n## ")[0]
    assert "| `press_pump` | history | 100% [51-100] | 0% [0-49] | 25% [5-70] | uses force |" in sensitivity
    assert "| `press_pump` | none |" not in sensitivity  # pi0 without force has nothing to zero


def test_sensitivity_cells_of_another_training_are_marked_as_retrained():
    plan = parse_plan('name = "t"\ntasks = ["press_pump"]\nfusions = ["fvlmoe"]\n[eval]\nepisodes = 4\n')
    nominal = cell("press_pump", "fvlmoe", "nominal", 4)  # written before digests were kept
    zero = cell("press_pump", "fvlmoe", "force_zero", 0)
    cells = {("press_pump", "fvlmoe", "nominal"): nominal, ("press_pump", "fvlmoe", "force_zero"): zero}
    info = {"cpu": "x", "cores": 2, "python": "3.12"}
    assert "(retrained*)" not in render_markdown(plan, cells, {}, info)  # one marker's wall time
    zero.update(train_wall_s=75.0, checkpoint_sha256="b" * 64)
    text = render_markdown(plan, cells, {}, info)
    assert "| uses force (retrained*) |" in text and "*Retrained: the zeroed or replayed cells" in text
    nominal["checkpoint_sha256"] = "b" * 64  # the retraining reproduced the weights: the same model
    assert "(retrained*)" not in render_markdown(plan, cells, {}, info)


def test_a_policy_trained_twice_counts_both_trainings_wall_time(tmp_path):
    first = cell("press_pump", "fvlmoe", "nominal", 4, train_wall_s=60.0)
    again = cell("press_pump", "fvlmoe", "force_zero", 0, train_wall_s=75.0, checkpoint_sha256="b" * 64)
    replay = cell("press_pump", "fvlmoe", "force_replay", 0, train_wall_s=75.0, checkpoint_sha256="b" * 64)
    cells = {(c["task"], c["fusion"], c["condition"]): c for c in (first, again, replay)}
    walls = stage_walls(tmp_path / "no-stages", cells, {})
    assert walls["train/press_pump/fvlmoe"] == 135.0 and walls["eval/press_pump/fvlmoe/force_zero"] == 6.0


def test_a_report_rendered_again_elsewhere_keeps_what_only_its_earlier_report_knew(tmp_path):
    """Re-rendering committed results dropped the recording and tokenizer times and named the rendering
    machine as the one that ran the cells."""
    ran = {"cpu": "the machine that ran them", "cores": 2, "threads": 1, "python": "3.12.1"}
    for c in (cell("press_pump", "none", "nominal", 1), cell("press_pump", "fvlmoe", "nominal", 3)):
        (tmp_path / "cells").mkdir(exist_ok=True)
        (tmp_path / "cells" / f"{c['task']}__{c['fusion']}__{c['condition']}.json").write_text(json.dumps(c))
    earlier = {"plan": "t", "machine": ran, "stage_wall_s": {"record/press_pump": 231.0, "tokenizer": 8.0}}
    (tmp_path / "results.json").write_text(json.dumps(earlier))
    report = write_report(PLAN, tmp_path, tmp_path / "no-stages").read_text()
    again = json.loads((tmp_path / "results.json").read_text())
    assert again["machine"] == ran and again["stage_wall_s"]["record/press_pump"] == 231.0
    assert "- Machine: the machine that ran them, 2 cores" in report and "record 3.9 min, tokenizer 0.1 min" in report
    assert write_report(PLAN, tmp_path, tmp_path / "no-stages").read_text() == report  # and again: unchanged
    (tmp_path / "cells" / "press_pump__none__nominal.json").write_text(json.dumps(
        cell("press_pump", "none", "nominal", 1) | {"machine": {**ran, "cpu": "another machine"}}))  # fmt: skip
    mixed = write_report(PLAN, tmp_path, tmp_path / "no-stages").read_text()
    assert "- Machine: another machine, 2 cores, one thread a process; Python 3.12.1 (1 cell); the machine" in mixed


def test_the_scripted_experts_are_reference_rows_and_a_baseline_on_the_same_seeds(tmp_path):
    seeds = range(100, 104)
    per_episode = lambda won: [{"seed": s, "success": s in won, "peak_force": 1.0} for s in seeds]
    cells = [cell("press_pump", "none", "nominal", 1, per_episode=per_episode({100})),
             cell("press_pump", "fvlmoe", "nominal", 3, per_episode=per_episode({100, 101, 102}))]  # fmt: skip
    for c in cells:
        (tmp_path / "cells").mkdir(exist_ok=True)
        (tmp_path / "cells" / f"{c['task']}__{c['fusion']}__nominal.json").write_text(json.dumps(c))
    (tmp_path / "references").mkdir()
    for expert, won in (("expert", {100, 101, 102, 103}), ("blind_expert", {101})):
        reference = cell("press_pump", "x", "nominal", len(won), per_episode=per_episode(won)) | {"expert": expert}
        (tmp_path / "references" / f"press_pump__{expert}.json").write_text(json.dumps(reference))
    report = write_report(PLAN, tmp_path, tmp_path / "no-stages").read_text()
    assert "| the scripted expert (reference) | 100% [51-100] | 100.0% [51-100] |" in report
    assert "| the same expert ignoring its sensor | 25% [5-70] | 25.0% [5-70] |" in report
    assert "| exploratory | fvlmoe vs blind_expert | press_pump | nominal | 3/4 vs 1/4 | 2 vs 0 |" in report
    assert len(json.loads((tmp_path / "results.json").read_text())["references"]) == 2


def test_actions_per_chunk_are_a_table_of_the_same_checkpoints_beside_the_trained_count():
    plan = parse_plan(
        'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\n[train.policy]\nn_action_steps = 2\n'
        "[eval]\nepisodes = 4\nsensitivity = false\naction_steps = [1, 5]\n"
    )
    cells = {("press_pump", f, c): cell("press_pump", f, c, k) for f, c, k in (
        ("none", "nominal", 1), ("none", "actions_1", 2), ("none", "actions_5", 0), ("fvlmoe", "nominal", 3),
        ("fvlmoe", "actions_5", 4))}  # fmt: skip
    report = render_markdown(plan, cells, {}, {"cpu": "c", "cores": 2, "python": "3.12"})
    table = report.split("## Actions executed per chunk")[1]
    assert "(trained with 2)" in table and "| task | policy | k = 1 | k = 2 | k = 5 |" in table
    assert "| `press_pump` | none | 50% [15-85] | 25% [5-70] | 0% [0-49] |" in table
    assert "| `press_pump` | fvlmoe | - | 75% [30-95] | 100% [51-100] |" in table  # actions_1 not evaluated yet
    assert "Generalization" not in report  # no variant column for them


def test_a_variant_trained_with_its_own_count_of_actions_has_its_nominal_cells_under_that_count():
    plan = parse_plan(
        'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "long"]\n[train.policy]\nn_action_steps = 2\n'
        '[variants.long]\nfusion = "none"\npolicy = {n_action_steps = 10}\n'
        "[eval]\nepisodes = 4\nsensitivity = false\naction_steps = [5]\n"
    )
    cells = {("press_pump", f, c): cell("press_pump", f, c, k) for f, c, k in (
        ("none", "nominal", 1), ("none", "actions_5", 2), ("long", "nominal", 3), ("long", "actions_5", 4))}  # fmt: skip
    table = render_markdown(plan, cells, {}, {"cpu": "c", "cores": 2, "python": "3.12"}).split("## Actions executed")[1]
    assert "(trained with 2, 10)" in table and "| task | policy | k = 2 | k = 5 | k = 10 |" in table
    assert "| `press_pump` | none | 25% [5-70] | 50% [15-85] | - |" in table
    assert "| `press_pump` | long | - | 100% [51-100] | 75% [30-95] |" in table


def test_cells_are_identified_by_their_file_and_a_stray_or_unrelated_file_is_refused(tmp_path):
    """A stray copy of a cell (another run's name, the same content) silently replaced the real cell of
    that name, moving a pooled rate; an unrelated JSON in ``cells/`` crashed the report with a KeyError."""
    from bench_cells import write_cells

    write_cells(tmp_path, [cell("press_pump", "none", "nominal", 1), cell("press_pump", "fvlmoe", "nominal", 4)])
    assert set(load_cells(tmp_path)) == {("press_pump", "none", "nominal"), ("press_pump", "fvlmoe", "nominal")}
    folder = tmp_path / "cells"
    real = (folder / "press_pump__fvlmoe__nominal.json").read_text()
    (folder / "press_pump__none_seed1001__nominal.json").write_text(real)  # a copy under another run's name
    with pytest.raises(ValueError, match=r"holds the result of press_pump/fvlmoe/nominal, not the "
                                         r"press_pump/none_seed1001/nominal its name says"):  # fmt: skip
        load_cells(tmp_path)
    (folder / "press_pump__none_seed1001__nominal.json").unlink()
    for name, text in (("notes.json", '{"a": 1}'), ("press_pump__none__nominal (copy).json", real),
                       ("press_pump__x__nominal.json", '{"task": "press_pump"}'),
                       ("press_pump__y__nominal.json", "")):  # fmt: skip
        (folder / name).write_text(text)
        with pytest.raises(ValueError, match=rf"{re.escape(name)} is not a result file of the bench"):
            load_cells(tmp_path)
        (folder / name).unlink()
