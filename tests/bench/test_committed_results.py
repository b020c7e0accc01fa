"""The committed benchmark results: the cells the ablations plan takes from the paper plan are the paper's."""

from pathlib import Path

from force_adapter_bench.plan import load_plan

RESULTS = Path(__file__).parents[2] / "benchmarks" / "results" / "closed_loop"
SHARED_FUSIONS = ("none", "state_concat", "fvlmoe")


def test_the_ablations_cells_of_the_paper_plans_policies_are_the_paper_plans_cells():
    ablations = load_plan("ablations")
    expected = {
        f"{task}__{fusion}__{condition}.json"
        for task, fusion, condition in ablations.cells()
        if fusion in SHARED_FUSIONS
    }
    shared = sorted(
        p for p in (RESULTS / "ablations" / "cells").glob("*.json") if p.name.split("__")[1] in SHARED_FUSIONS
    )
    assert {p.name for p in shared} == expected
    for cell in shared:
        assert cell.read_bytes() == (RESULTS / "paper" / "cells" / cell.name).read_bytes(), cell.name
