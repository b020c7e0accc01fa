"""The README's demo table says what the committed demo cells hold: each row's successes, Wilson interval
and zeroed-force cell, and the primary comparison's discordant episodes and p."""

import re
from pathlib import Path

from force_adapter_bench.cells import rate
from force_adapter_bench.comparisons import comparisons
from force_adapter_bench.conditions import FORCE_ZERO, NOMINAL
from force_adapter_bench.plan_file import load_plan
from force_adapter_bench.report import load_cells, load_references

ROOT = Path(__file__).parents[2]
RESULTS = ROOT / "benchmarks" / "results" / "closed_loop" / "demo"
README = (ROOT / "README.md").read_text()
HEAD = "| `press_pump`, 50 scenes of the demo's own (seeds 400000-400049) |"


def shown(cell: dict) -> str:
    """A cell as the table shows it: rate [interval] (k of n)."""
    return f"{rate(cell)} ({cell['successes']} of {cell['episodes']})"


def test_the_readme_demo_table_is_the_committed_cells():
    plan, cells = load_plan("demo"), load_cells(RESULTS)
    assert plan.eval.seeds[0] == 400_000 and HEAD in README
    table = README.split(HEAD, 1)[1].split("\n\n", 1)[0].splitlines()[2:]
    rows = {re.search(r"\(`(\w+)`", line).group(1): line for line in table if re.search(r"\(`(\w+)`", line)}
    assert set(rows) == set(plan.fusions)
    for run, line in rows.items():
        columns = [c.strip() for c in line.strip().strip("|").split("|")]
        assert columns[1] == shown(cells[("press_pump", run, NOMINAL)])
        zeroed = cells.get(("press_pump", run, FORCE_ZERO))
        assert columns[2] == (shown(zeroed) if zeroed else "")
    references = load_references(RESULTS)
    experts = " / ".join(rate(references[("press_pump", e, NOMINAL)]) for e in ("expert", "blind_expert"))
    assert f"| the scripted expert / the same expert ignoring its sensor | {experts} | |" in README


def test_the_readme_states_the_demos_primary_test_as_the_report_computes_it():
    plan = load_plan("demo")
    (primary,) = [c for c in comparisons(plan, load_cells(RESULTS), load_references(RESULTS)) if c.primary]
    only_policy, only_baseline = primary.discordant
    low, high = (round(100 * x) for x in primary.interval)
    p_value = f"{primary.p_value:.2g}".replace("e-0", "e-")  # 2.2e-7, as prose writes it
    expected = (f"{round(100 * primary.difference)} points ahead of pi0 [{low:+d}, {high:+d}]: it succeeded alone on\n"
                f"{only_policy} scenes and pi0 alone on {only_baseline} (McNemar p = {p_value}")  # fmt: skip
    assert expected in README
