"""A policy's training seeds pooled: counts summed, pairs kept per run, the spread across seeds reported."""

import statistics

import pytest
from bench_cells import cell, write_cells
from force_adapter_bench.comparisons import comparisons
from force_adapter_bench.plan_file import parse_plan
from force_adapter_bench.pooling import as_runs, pool, pool_runs, render_seeds
from force_adapter_bench.report import write_report

PLAN = parse_plan(
    'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\nprimary = [["fvlmoe", "none"]]\n'
    "[train]\nseed = 1\nseeds = 2\n[eval]\nsensitivity = false\nepisodes = 4\n"
)
SEEDS = range(100, 104)


def run_cell(run, won, **extra):
    episodes = [{"seed": s, "success": s in won, "peak_force": float(s - 99)} for s in SEEDS]
    return cell("press_pump", run, "nominal", len(won), len(SEEDS), per_episode=episodes, **extra)


def table(*cells):
    return {(c["task"], c["fusion"], c["condition"]): c for c in cells}


def test_a_pooled_cell_sums_the_runs_and_averages_over_all_their_episodes():
    a = run_cell("fvlmoe", {100, 101, 102}, mean_peak_force=10.0, time_to_success_s=2.0, max_peak_force=15.0)
    b = run_cell("fvlmoe_seed2", {103}, mean_peak_force=20.0, time_to_success_s=6.0, max_peak_force=30.0)
    pooled = pool("fvlmoe", [a, b])
    assert (pooled["successes"], pooled["episodes"], pooled["success_rate"], pooled["runs"]) == (4, 8, 0.5, 2)
    assert pooled["mean_peak_force"] == 15.0 and pooled["max_peak_force"] == 30.0
    assert pooled["time_to_success_s"] == pytest.approx((3 * 2.0 + 1 * 6.0) / 4)  # over the successful episodes
    assert [e["seed"] for e in pooled["per_episode"]] == [(r, s) for r in (0, 1) for s in SEEDS]
    assert pooled["wilson95"] == pytest.approx([0.2152, 0.7848], abs=1e-4)


def test_only_a_policy_with_every_runs_cell_is_pooled_and_one_seed_pools_nothing():
    cells = table(run_cell("fvlmoe", {100}), run_cell("fvlmoe_seed2", {101}), run_cell("none", {100}))
    pooled = pool_runs(PLAN, cells)
    assert set(pooled) == {("press_pump", "fvlmoe", "nominal")}  # none's second seed is missing
    single = parse_plan('name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\n')
    one = table(run_cell("none", {100}))
    assert pool_runs(single, one) == one


def test_pooled_policies_are_paired_run_by_run_and_the_expert_once_per_run():
    cells = table(
        run_cell("fvlmoe", {100, 101, 102}), run_cell("fvlmoe_seed2", {100, 101}),
        run_cell("none", {100}), run_cell("none_seed2", {103}),
    )  # fmt: skip
    blind = {k: v for k, v in run_cell("x", {101}).items() if k not in ("fusion", "parameters", "train_wall_s")}
    blind |= {"expert": "blind_expert"}  # a reference's result: no policy, parameters or training
    rows = comparisons(PLAN, pool_runs(PLAN, cells), {("press_pump", "blind_expert", "nominal"): blind})
    (primary,) = [c for c in rows if c.primary]
    # run 0: only fvlmoe 101, 102; run 1: only fvlmoe 100, 101, only none 103
    assert (primary.successes, primary.episodes, primary.discordant) == ((5, 2), (8, 8), (4, 1))
    (expert,) = [c for c in rows if c.baseline == "blind_expert" and c.policy == "fvlmoe"]
    assert (expert.successes, expert.episodes, expert.discordant) == ((5, 2), (8, 8), (3, 0))
    assert as_runs(PLAN, blind)["expert"] == "blind_expert"


def test_the_seeds_table_gives_each_seeds_rate_the_pooled_rate_and_the_spread(tmp_path):
    cells = table(
        run_cell("fvlmoe", {100, 101, 102}), run_cell("fvlmoe_seed2", {100}),
        run_cell("none", {100}), run_cell("none_seed2", {103}),
    )  # fmt: skip
    lines = render_seeds(PLAN, cells)
    sd = statistics.stdev([75.0, 25.0])
    assert f"| `press_pump` | fvlmoe | 3/4 | 1/4 | 4/8 50% [22-78] | 50 | {sd:.1f} |" in lines
    assert "| `press_pump` | none | 1/4 | 1/4 | 2/8 25% [7-59] | 0 | 0.0 |" in lines
    write_cells(tmp_path, cells.values())
    report = write_report(PLAN, tmp_path, tmp_path / "no-stages").read_text()
    assert "(4 episodes for each of 2 training seeds, pooled, Wilson 95% interval)" in report
    assert "| pi0 + FVLMoE (ForceVLA) | 50% [22-78] |" in report
    assert "| primary | fvlmoe vs none | press_pump | nominal | 4/8 vs 2/8 |" in report
    assert "## Training seeds: each policy trained 2 times" in report
    assert "evaluation seeds 100000-100003; each policy trained with seeds 1-2" in report
    assert render_seeds(parse_plan('name = "t"\ntasks = ["press_pump"]\nfusions = ["none"]\n'), cells) == []


def test_learning_curves_are_a_table_and_a_plot_of_success_against_training_time(tmp_path):
    plan = parse_plan(
        'name = "t"\ntasks = ["press_pump"]\nfusions = ["none", "fvlmoe"]\n[train]\nsteps = 2000\nsave_freq = 1000\n'
        "[eval]\nepisodes = 4\nsensitivity = false\nsplit = 'validation'\ncurve = [1000]\n"
    )
    curve = (("none", {100}, "nominal"), ("none", set(), "step_1000"), ("fvlmoe", {100, 101}, "nominal"),
             ("fvlmoe", {100}, "step_1000"))  # fmt: skip
    digest = {"training_sha256": "the training's last checkpoint"}  # each curve cell's own checkpoint differs
    write_cells(tmp_path, [run_cell(r, won, train_wall_s=1200.0, checkpoint_sha256=c) | digest | {"condition": c}
                           for r, won, c in curve])  # fmt: skip
    report = write_report(plan, tmp_path, tmp_path / "no-stages").read_text()
    assert "## Learning curves: success of earlier checkpoints (validation seeds)" in report
    assert "| `press_pump` | fvlmoe | 25% [5-70] (10 min) | 50% [15-85] (20 min) |" in report
    assert "(4 validation episodes a cell, Wilson 95% interval)" in report
    assert "step_1000" not in report.split("## Learning curves")[0]  # no comparison or generalization column
    assert (tmp_path / "learning_curve.png").stat().st_size > 0 and "![learning curves](learning_curve.png)" in report
    assert "train 40.0 min" in report  # each training counted once, not once per evaluated checkpoint
