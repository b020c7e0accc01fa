"""The pi05_gap_evaluation plan: pi05_gap's runs, trained the same, evaluated on the evaluation seeds."""

from pathlib import Path

from force_adapter_bench import commands
from force_adapter_bench.conditions import NOMINAL
from force_adapter_bench.layout import Layout
from force_adapter_bench.plan_file import load_plan

LAYOUT = Layout(Path("/o"), Path("/r"))
FINAL, GAP = load_plan("pi05_gap_evaluation"), load_plan("pi05_gap")


def test_its_runs_are_pi05_gaps_trainings_so_nothing_trains_again():
    assert set(FINAL.runs) <= set(GAP.runs) and {"none", "fvlmoe"} <= set(FINAL.runs)
    for run in FINAL.runs:
        assert commands.train_argv(FINAL, LAYOUT, "press_pump", run, "cpu") == commands.train_argv(
            GAP, LAYOUT, "press_pump", run, "cpu"
        )
    assert commands.record_argv(FINAL, LAYOUT, "press_pump") == commands.record_argv(GAP, LAYOUT, "press_pump")
    assert commands.tokenizer_argv(FINAL, LAYOUT) == commands.tokenizer_argv(GAP, LAYOUT)


def test_it_evaluates_on_the_seeds_the_gap_was_seen_on_not_the_ones_the_choice_was_made_on():
    assert FINAL.eval.split == "evaluation" and GAP.eval.split == "validation"
    assert FINAL.eval.seeds == load_plan("hosts_pi05").eval.seeds
    assert set(FINAL.eval.seeds).isdisjoint(GAP.eval.seeds)
    for run in FINAL.runs:
        assert FINAL.conditions("press_pump", run) == [NOMINAL]
        evaluate = commands.eval_argv(FINAL, LAYOUT, "press_pump", run, NOMINAL, "cpu")
        on_validation = commands.eval_argv(GAP, LAYOUT, "press_pump", run, NOMINAL, "cpu")
        assert evaluate == [a.replace("--seed=50000", "--seed=100000") for a in on_validation]
