"""The committed benchmark results: the cells the ablations plan takes from the paper plan are the paper's."""

from pathlib import Path

from force_adapter_bench.plan import load_plan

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
