"""The committed benchmark results: the cells the ablations plan takes from the paper plan are the paper's,
and every committed report is what its cells and plan render to."""

import json
import shutil
from pathlib import Path

import pytest
from force_adapter_bench.plan_file import load_plan
from force_adapter_bench.report import write_report

RESULTS = Path(__file__).parents[2] / "benchmarks" / "results" / "closed_loop"


def test_the_ablations_cells_of_the_paper_plans_policies_are_the_paper_plans_cells():
    ablations, shared_fusions = load_plan("ablations"), load_plan("paper").fusions
    expected = {
        f"{task}__{fusion}__{condition}.json"
        for task, fusion, condition in ablations.cells()
        if fusion in shared_fusions
    }
    shared = sorted(
        p for p in (RESULTS / "ablations" / "cells").glob("*.json") if p.name.split("__")[1] in shared_fusions
    )
    assert {p.name for p in shared} == expected
    for cell in shared:
        assert cell.read_bytes() == (RESULTS / "paper" / "cells" / cell.name).read_bytes(), cell.name


@pytest.mark.parametrize(
    ("plan", "source", "tasks", "runs"),
    [
        ("recipe_dagger", "recipe_replan", ["press_pump"], ["none", "fvlmoe"]),
        ("recipe_flow", "recipe_replan", ["press_pump"], ["fvlmoe"]),
        ("recipe_combined", "robustness", ["press_pump"], ["fvlmoe", "fvlmoe_augmented"]),
        ("recipe_width", "recipe_combined", ["press_pump"], ["fvlmoe_flow4_augmented"]),
        ("claims", "recipe_evaluation", ["press_pump", "wipe_board"], ["none_flow4", "fvlmoe_flow4_augmented"]),
    ],
)
def test_the_cells_of_borrowed_runs_are_their_sources_cells(plan, source, tasks, runs):
    """These plans' base runs are another plan's (tests/bench/test_dagger.py, test_recipe_flow.py,
    test_recipe_combined.py, test_recipe_size.py, test_seeds_and_controls.py), so their nominal cells are taken from its
    results rather than trained and evaluated again."""
    for name in (f"{task}__{run}__nominal.json" for task in tasks for run in runs):
        committed = RESULTS / plan / "cells" / name
        assert committed.read_bytes() == (RESULTS / source / "cells" / name).read_bytes(), name


@pytest.mark.parametrize(
    "name",
    [
        "paper",
        "ablations",
        "claims",
        "hosts_pi05",
        "hosts_smolvla",
        "paper_press_pump_fvlmoe",
        "recipe_steps",
        "recipe_data",
        "recipe_replan",
        "recipe_camera",
        "recipe_dagger",
        "recipe_flow",
        "recipe_combined",
        "recipe_evaluation",
        "recipe_image",
        "recipe_width",
        "press_pump_v1",
        "robustness",
        "robustness_evaluation",
        "pi05_gap",
        "pi05_gap_evaluation",
        "demo",
        "demo_policies",
    ],
)
def test_the_committed_reports_render_again_from_their_cells_unchanged(tmp_path, name):
    committed = RESULTS / name
    copy = tmp_path / name
    shutil.copytree(committed, copy, ignore=shutil.ignore_patterns("videos"))
    write_report(load_plan(name), copy, tmp_path / "no-stages")
    assert (copy / "report.md").read_text() == (committed / "report.md").read_text()
    assert json.loads((copy / "results.json").read_text()) == json.loads((committed / "results.json").read_text())


def test_no_committed_result_names_a_machines_folders():
    """A committed router result held ``/work/main/outputs/...``: a path of the machine that made it."""
    import re

    absolute = re.compile(r'"(/(?:work|tmp|root|home|Users)/[^"]*)"')
    found = {
        str(path.relative_to(RESULTS.parent)): hits
        for path in sorted(RESULTS.parent.rglob("*.json"))
        if (hits := absolute.findall(path.read_text()))
    }
    assert not found
