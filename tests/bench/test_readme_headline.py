"""The README's headline tables, one a task of the claims plan, say what its committed cells hold: each
run's successes, a run not yet evaluated marked so, and the pooled rate with its Wilson interval once all
three have run."""

import re
from pathlib import Path

import pytest
from force_adapter_bench.plan import NOMINAL
from force_adapter_bench.plan_file import load_plan
from force_adapter_bench.report import load_cells
from force_adapter_bench.stats import wilson_interval

ROOT = Path(__file__).parents[2]
PLAN = load_plan("claims")
CELLS = load_cells(ROOT / "benchmarks" / "results" / "closed_loop" / "claims")
README = (ROOT / "README.md").read_text()
NOT_YET = ("training", "to train")


def headline_rows(task: str) -> dict[str, list[str]]:
    """Policy (the run named in the row's label) -> the row's columns, in `task`'s table."""
    head = f"| `{task}`, evaluation seeds 100000-100049 |"
    assert head in README, f"the README has no headline table starting {head!r}"
    table = README.split(head, 1)[1].split("\n\n", 1)[0]
    rows = {}
    for line in table.splitlines()[2:]:
        columns = [c.strip() for c in line.strip().strip("|").split("|")]
        named = re.search(r"\(`(\w+)`", columns[0])
        if named:
            rows[named.group(1)] = columns
    return rows


@pytest.mark.parametrize("task", PLAN.tasks)
def test_each_task_has_a_headline_naming_every_policy_of_the_claim(task):
    assert set(headline_rows(task)) == set(PLAN.fusions)


@pytest.mark.parametrize(("task", "policy"), [(task, policy) for task in PLAN.tasks for policy in PLAN.fusions])
def test_a_headline_row_gives_its_runs_cells(task, policy):
    columns = headline_rows(task)[policy]
    entries = columns[1].split(" / ")
    runs = PLAN.runs_of(policy)
    assert len(entries) == len(runs) == 3
    cells = [CELLS.get((task, run, NOMINAL)) for run in runs]
    for run, entry, cell in zip(runs, entries, cells, strict=True):
        if cell is None:
            assert entry in NOT_YET, f"{run}: no cell, but the README says {entry!r}"
        else:
            assert entry == str(cell["successes"]), f"{run}: the cell has {cell['successes']}"
    if any(cell is None for cell in cells):
        assert columns[2] == ""
        return
    k, n = sum(c["successes"] for c in cells), sum(c["episodes"] for c in cells)
    low, high = wilson_interval(k, n)
    assert columns[2].strip("*") == f"{100 * k / n:.0f}% [{100 * low:.0f}-{100 * high:.0f}]"
