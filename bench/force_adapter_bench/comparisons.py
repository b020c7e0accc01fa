"""Two policies' success compared: paired on the seeds both met, tested, and corrected for the number
of primary comparisons.

Every policy of a plan meets the same evaluation seeds, so where both cells keep their per-episode
outcomes the comparison is paired: McNemar's exact test on the episodes where only one succeeded,
and the conditional exact interval of the difference. Cells written before outcomes were kept are
compared unpaired (Fisher's exact test, Newcombe's interval) and marked so. The plan's ``primary``
pairs on each task's nominal cells are the family that Holm's adjustment covers; the other rows
(every policy against ``none`` on every condition, against the blind scripted expert on the same
seeds, and the tasks pooled) are exploratory.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

from .conditions import NOMINAL, Condition
from .plan import Plan
from .pooling import as_runs
from .stats import fisher_exact, holm, mcnemar_exact, paired_difference_interval, unpaired_difference_interval

POOLED = "all tasks"
BLIND_EXPERT = "blind_expert"  # the scripted expert ignoring its sensor, a reference of the report


@dataclass(frozen=True)
class Comparison:
    policy: str
    baseline: str
    task: str  # a task, or POOLED
    condition: str
    successes: tuple[int, int]  # (policy, baseline)
    episodes: tuple[int, int]
    discordant: tuple[int, int] | None  # episodes only the policy / only the baseline succeeded in; None: unpaired
    difference: float  # policy's rate minus the baseline's
    interval: tuple[float, float]  # 95% interval of the difference
    p_value: float
    primary: bool = False
    adjusted_p: float | None = None  # Holm, over the primary comparisons


def outcomes(cell: dict[str, Any]) -> dict[int, bool] | None:
    """seed -> success of a cell's episodes, or None if the cell does not keep them."""
    episodes = cell.get("per_episode")
    return {episode["seed"]: bool(episode["success"]) for episode in episodes} if episodes else None


def compare(policy: str, baseline: str, task: str, condition: str, a: list[dict], b: list[dict]) -> Comparison:
    """Compare the pooled cells ``a`` (the policy's) with ``b`` (the baseline's), one cell per task."""
    k = (sum(c["successes"] for c in a), sum(c["successes"] for c in b))
    n = (sum(c["episodes"] for c in a), sum(c["episodes"] for c in b))
    difference = k[0] / n[0] - k[1] / n[1]
    mine = [outcomes(cell) for cell in a]
    theirs = [outcomes(cell) for cell in b]
    paired = all(x is not None and y is not None and x.keys() == y.keys() for x, y in zip(mine, theirs, strict=True))
    if not paired:
        return Comparison(policy, baseline, task, condition, k, n, None, difference,
                          unpaired_difference_interval(k[0], n[0], k[1], n[1]), fisher_exact(k[0], n[0], k[1], n[1]))  # fmt: skip
    only_a = sum(x[s] and not y[s] for x, y in zip(mine, theirs, strict=True) for s in x)
    only_b = sum(y[s] and not x[s] for x, y in zip(mine, theirs, strict=True) for s in x)
    return Comparison(policy, baseline, task, condition, k, n, (only_a, only_b), difference,
                      paired_difference_interval(only_a, only_b, n[0]), mcnemar_exact(only_a, only_b))  # fmt: skip


def comparisons(
    plan: Plan, cells: dict[tuple[str, str, str], dict], references: dict | None = None
) -> list[Comparison]:
    """The primary comparisons (Holm-adjusted) first, then the exploratory ones, for the (pooled, `pooling`)
    cells there are: each policy against each policy that gets no force information (two such policies
    once), and against the blind scripted expert where ``references`` has it."""
    pairs = list(plan.primary)
    for baseline in (f for f in plan.fusions if not plan.reads_force(f)):
        for f in plan.fusions:  # two policies without force information meet once, not both ways
            if f != baseline and (f, baseline) not in pairs and (baseline, f) not in pairs:
                pairs.append((f, baseline))
    if any(expert == BLIND_EXPERT for (_, expert, _) in references or {}):
        pairs += [(f, BLIND_EXPERT) for f in plan.fusions]
        repeat = plan.train.seeds > 1  # pooled cells pair with the expert's episodes, once per training seed
        cells = {**cells, **{key: as_runs(plan, cell) if repeat else cell for key, cell in references.items()}}
    conditions = list(dict.fromkeys(c for (_, _, c) in sorted(cells) if Condition(c).spec.compared))
    conditions.sort(key=lambda c: c != NOMINAL)
    found: list[Comparison] = []
    for policy, baseline in pairs:
        for condition in conditions:
            for task in plan.tasks:
                a, b = cells.get((task, policy, condition)), cells.get((task, baseline, condition))
                if a is not None and b is not None:
                    primary = condition == NOMINAL and (policy, baseline) in plan.primary
                    found.append(replace(compare(policy, baseline, task, condition, [a], [b]), primary=primary))
        both = [(cells.get((t, policy, NOMINAL)), cells.get((t, baseline, NOMINAL))) for t in plan.tasks]
        if len(plan.tasks) > 1 and all(x is not None and y is not None for x, y in both):
            found.append(compare(policy, baseline, POOLED, NOMINAL, [x for x, _ in both], [y for _, y in both]))
    tested = [c.p_value for c in found if c.primary]
    # A partial plan adjusts over its whole family, the tests still to come counted as p = 1: Holm's adjusted
    # p rises with every p in the family, so these are upper bounds that can only fall as the tests land.
    adjusted = iter(holm(tested + [1.0] * (primary_family(plan) - len(tested)))[: len(tested)])
    found = [replace(c, adjusted_p=next(adjusted)) if c.primary else c for c in found]
    return sorted(found, key=lambda c: not c.primary)


def primary_family(plan: Plan) -> int:
    """How many primary tests the finished plan makes: each ``primary`` pair on each task's nominal cells."""
    return len(plan.primary) * len(plan.tasks)


def compare_cells(cell: dict[str, Any], baseline: dict[str, Any], names: tuple[str, str]) -> Comparison:
    """Two cells of any plans (one recipe against another on the same validation seeds, say), of one task:
    paired when both keep their outcomes and met exactly the same seeds, else unpaired (never on a part)."""
    for name, c in zip(names, (cell, baseline), strict=True):
        check_cell(name, c)
    if cell["task"] != baseline["task"]:
        raise ValueError(f"the cells are of different tasks: {cell['task']!r} ({names[0]}) and "
                         f"{baseline['task']!r} ({names[1]})")  # fmt: skip
    conditions = dict.fromkeys((cell["condition"], baseline["condition"]))
    return compare(*names, cell["task"], " vs ".join(conditions), [cell], [baseline])


def check_cell(name: str, cell: Any) -> None:
    """Refuse what is no consistent cell: counts that are not whole, more successes than episodes, or
    per-episode outcomes that disagree with the counts or repeat a seed (a comparison would pair them)."""
    if not isinstance(cell, dict):
        raise ValueError(f"{name} is not a benchmark cell: it holds a JSON {type(cell).__name__}, not an object")
    missing = sorted({"task", "condition", "successes", "episodes"} - set(cell))
    if missing:
        raise ValueError(f"{name} is not a benchmark cell: it has no {missing}")
    k, n = cell["successes"], cell["episodes"]
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in (k, n)) or not 0 <= k <= n or n == 0:
        raise ValueError(f"{name}: successes and episodes must be whole counts with 0 <= successes <= episodes "
                         f"and episodes > 0, got {k!r} of {n!r}")  # fmt: skip
    episodes = cell.get("per_episode")
    if episodes is None:
        return
    if not isinstance(episodes, list) or not all(
        isinstance(e, dict) and {"seed", "success"} <= set(e) for e in episodes
    ):
        raise ValueError(f"{name}: per_episode must be a list of {{seed, success, ...}} objects")
    seeds = [e["seed"] for e in episodes]
    won = sum(bool(e["success"]) for e in episodes)
    if len(episodes) != n or won != k or len(set(map(str, seeds))) != len(seeds):
        raise ValueError(f"{name}: per_episode holds {len(episodes)} episodes ({len(set(map(str, seeds)))} distinct "
                         f"seeds, {won} successes), the counts say {k} of {n}")  # fmt: skip


def describe(c: Comparison) -> str:
    """One comparison as a line: counts, the discordant split, the difference with its interval, the test."""
    counts = f"{c.successes[0]}/{c.episodes[0]} vs {c.successes[1]}/{c.episodes[1]}"
    difference = f"{_points(c.difference)} pts [{_points(c.interval[0])}, {_points(c.interval[1])}]"
    if c.discordant is None:
        return f"{c.policy} vs {c.baseline} ({c.task}, {c.condition}): {counts}, unpaired; {difference}; Fisher p = {c.p_value:.3g}"
    return (
        f"{c.policy} vs {c.baseline} ({c.task}, {c.condition}): {counts} on the same {c.episodes[0]} seeds, "
        f"only one succeeded: {c.discordant[0]} vs {c.discordant[1]}; {difference}; McNemar p = {c.p_value:.3g}"
    )


def render(plan: Plan, cells: dict, references: dict | None = None) -> list[str]:
    """The report's comparisons table; nothing if no two policies share a condition."""
    rows = comparisons(plan, cells, references)
    if not rows:
        return []
    tested, family = len([c for c in rows if c.primary]), primary_family(plan)
    count = f"{family} test{'s' * (family != 1)}, Holm-adjusted p"
    if tested < family:
        count = (f"{tested} of {family} tests so far, Holm-adjusted over all {family} with those still to come "
                 "counted as p = 1: upper bounds, which can only fall as they land")  # fmt: skip
    legend = (
        f"Primary: the plan's `primary` pairs on each task's nominal cells ({count}). "
        "Every other row is exploratory (unadjusted p). Paired rows meet the same seeds: McNemar's exact test "
        "on the episodes only one policy succeeded in, and the exact interval of the difference given them; "
        "unpaired rows (cells without per-episode outcomes): Fisher's exact test, Newcombe's interval."
    )
    head = ["", "policy vs baseline", "task", "condition", "successes", "only one succeeded", "difference [95%]",
            "test", "p", "Holm p"]  # fmt: skip
    lines = ["## Comparisons", "", legend, "", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in rows:
        only = f"{c.discordant[0]} vs {c.discordant[1]}" if c.discordant else "-"
        test = "McNemar" if c.discordant else "Fisher (unpaired)"
        adjusted = f"{c.adjusted_p:.3g}" if c.adjusted_p is not None else ""
        lines.append(
            f"| {'primary' if c.primary else 'exploratory'} | {c.policy} vs {c.baseline} | {c.task} | {c.condition} | "
            f"{c.successes[0]}/{c.episodes[0]} vs {c.successes[1]}/{c.episodes[1]} | {only} | "
            f"{_points(c.difference)} pts [{_points(c.interval[0])}, {_points(c.interval[1])}] | {test} | "
            f"{c.p_value:.3g} | {adjusted} |"
        )
    return [*lines, ""]


def _points(difference: float) -> str:
    """A difference of rates in percentage points, signed, with no "-0"."""
    return f"{round(100 * difference):+d}"
