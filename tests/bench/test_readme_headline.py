"""The README's headline tables, one a task of the claims plan, say what its committed cells hold: each
run's successes, a run not yet evaluated marked so, the pooled rate with its Wilson interval once all
three have run, and FVLMoE's paired comparison with the policy as the report makes it."""

import re
from pathlib import Path

import pytest
from force_adapter_bench.comparisons import comparisons, primary_family
from force_adapter_bench.conditions import NOMINAL
from force_adapter_bench.plan_file import load_plan
from force_adapter_bench.pooling import pool_runs
from force_adapter_bench.report import load_cells
from force_adapter_bench.stats import wilson_interval

ROOT = Path(__file__).parents[2]
PLAN = load_plan("claims")
CELLS = load_cells(ROOT / "benchmarks" / "results" / "closed_loop" / "claims")
README = (ROOT / "README.md").read_text()
NOT_YET = ("training", "to train")
METHOD = PLAN.primary[0][0]
# "+33 pts [+23, +40]; 60 vs 11 episodes only one succeeded in, McNemar p = 3e-9 (Holm ...: 2e-8)"; a Holm p
# is "at most" while some of the plan's primary tests are still to come (they count as p = 1 until then).
AGAINST = re.compile(
    r"([+-]\d+) pts \[([+-]\d+), ([+-]\d+)\]; (\d+) vs (\d+)\b.*? p = ([\d.e-]+) \(Holm[^)]*: (at most )?([\d.e-]+)\)"
)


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


def rounded_as(value: float, written: str) -> float:
    """``value`` rounded to as many significant digits as ``written`` shows ("0.23": 2, "3e-9": 1)."""
    digits = len(written.split("e")[0].replace(".", "").lstrip("0")) or 1
    return float(f"{value:.{digits}g}")


@pytest.mark.parametrize("task", PLAN.tasks)
def test_a_headline_rows_last_column_gives_the_methods_primary_comparison_with_it(task):
    primary = [c for c in comparisons(PLAN, pool_runs(PLAN, CELLS)) if c.primary]
    found = {c.baseline: c for c in primary if c.task == task}
    for policy, columns in headline_rows(task).items():
        if policy == METHOD or policy not in found:
            assert columns[3] == "", f"{policy}: no comparison yet, but the README gives {columns[3]!r}"
            continue
        c = found[policy]
        written = AGAINST.fullmatch(columns[3])
        assert written, f"{policy}: {columns[3]!r} is not 'difference pts [low, high]; a vs b, ... p = x (Holm ...: y)'"
        difference, low, high, only_method, only_policy, p, bound, adjusted = written.groups()
        assert [int(difference), int(low), int(high)] == [round(100 * v) for v in (c.difference, *c.interval)], policy
        assert (int(only_method), int(only_policy)) == c.discordant, policy
        assert float(p) == rounded_as(c.p_value, p), f"{policy}: p = {c.p_value:.3g}, the README says {p}"
        assert float(adjusted) == rounded_as(c.adjusted_p, adjusted), (
            f"{policy}: Holm p = {c.adjusted_p:.3g}, the README says {adjusted}"
        )
        assert (bound is not None) == (len(primary) < primary_family(PLAN)), (
            f"{policy}: 'at most' only while tests are to come"
        )
