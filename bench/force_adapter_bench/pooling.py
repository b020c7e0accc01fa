"""A compared policy's runs (one per training seed) pooled into one cell, and the table of its seeds.

A claim about a method rests on all its training seeds: the report's tables and tests read the pooled
cell of each (task, policy, condition), made once every run's cell is there. Pairing stays exact: run
r of one policy met the same episode seeds as run r of another, so a pooled cell's episodes are keyed
by (run, seed). A plan with one training seed pools nothing: its cells are its policies' cells.
"""

from __future__ import annotations

import math
import statistics
from typing import Any

from .cells import TASK_MEASURES, Cells
from .plan import Plan
from .stats import wilson_interval


def pool_runs(plan: Plan, cells: Cells) -> Cells:
    """(task, policy, condition) -> the pooled cell of the policy's runs, where every run has its cell;
    cells of no run of ``plan`` are kept as they are."""
    runs = set(plan.runs)
    pooled = {key: cell for key, cell in cells.items() if key[1] not in runs}
    for task in plan.tasks:
        for policy in plan.fusions:
            for condition in plan.conditions(task, policy):
                found = [cells.get((task, run, condition)) for run in plan.runs_of(policy)]
                if all(cell is not None for cell in found):
                    pooled[task, policy, condition] = found[0] if len(found) == 1 else pool(policy, found)
    return pooled


def pool(policy: str, runs: list[dict[str, Any]]) -> dict[str, Any]:
    """One cell of several runs' cells of one (task, condition): counts summed, means over all episodes."""
    n, k = sum(c["episodes"] for c in runs), sum(c["successes"] for c in runs)
    low, high = wilson_interval(k, n)
    won = [(c["time_to_success_s"], c["successes"]) for c in runs if c["successes"]]
    cell = {
        "task": runs[0]["task"], "fusion": policy, "condition": runs[0]["condition"], "runs": len(runs),
        "episodes": n, "successes": k, "success_rate": k / n, "wilson95": [low, high],
        "mean_contact_force": _weighted(runs, "mean_contact_force"), "mean_peak_force": _weighted(runs, "mean_peak_force"),
        "max_peak_force": max(c["max_peak_force"] for c in runs),
        "time_to_success_s": math.fsum(t * w for t, w in won) / k if won else None,
        "unstable": sum(c.get("unstable", 0) for c in runs), "parameters": runs[0].get("parameters"),
        "checkpoint_sha256": " ".join(str(c.get("checkpoint_sha256")) for c in runs),  # a scripted expert has none
        "train_wall_s": math.fsum(c.get("train_wall_s", 0.0) for c in runs),
        "eval_wall_s": math.fsum(c["eval_wall_s"] for c in runs),
        "video": runs[0].get("video"),
    }  # fmt: skip
    cell |= {name: _weighted(runs, name) for name in TASK_MEASURES if all(name in c for c in runs)}
    if all(c.get("per_episode") for c in runs):
        cell["per_episode"] = [{**e, "seed": (r, e["seed"])} for r, c in enumerate(runs) for e in c["per_episode"]]
    return cell


def as_runs(plan: Plan, reference: dict[str, Any]) -> dict[str, Any]:
    """A scripted expert's cell repeated once per training seed, so that it pairs with pooled cells: the
    expert met each seed once, and every run of a policy met that seed too."""
    return pool(reference["expert"], [reference] * plan.train.seeds) | {"expert": reference["expert"]}


def _weighted(runs: list[dict[str, Any]], name: str) -> float:
    return math.fsum(c[name] * c["episodes"] for c in runs) / sum(c["episodes"] for c in runs)


def render_seeds(plan: Plan, cells: Cells) -> list[str]:
    """Each policy's success per training seed on each task's nominal cells, pooled, and the spread across
    seeds (range and standard deviation of the rates); nothing for a plan of one training seed."""
    if plan.train.seeds == 1:
        return []
    seeds = [plan.train.seed + r for r in range(plan.train.seeds)]
    head = ["task", "policy", *(f"seed {s}" for s in seeds), "pooled [Wilson 95%]", "range (pts)", "sd (pts)"]
    lines = [
        f"## Training seeds: each policy trained {plan.train.seeds} times, nominal condition", "",
        ("A policy's rate in the tables above and its tests pool all its seeds; the spread is training's variance "
         "as far as these seeds show it."), "",
        "| " + " | ".join(head) + " |", "|" + "---|" * len(head),
    ]  # fmt: skip
    for task in plan.tasks:
        for policy in plan.fusions:
            found = [cells.get((task, run, "nominal")) for run in plan.runs_of(policy)]
            rates = [100 * c["success_rate"] for c in found if c is not None]
            each = [f"{c['successes']}/{c['episodes']}" if c is not None else "-" for c in found]
            if len(rates) == len(found):
                p = pool(policy, found)
                pooled = f"{p['successes']}/{p['episodes']} {100 * p['success_rate']:.0f}% [{100 * p['wilson95'][0]:.0f}-{100 * p['wilson95'][1]:.0f}]"
            else:
                pooled = "-"
            spread = f"{max(rates) - min(rates):.0f}" if len(rates) > 1 else "-"
            sd = f"{statistics.stdev(rates):.1f}" if len(rates) > 1 else "-"
            lines.append(f"| `{task}` | {policy} | " + " | ".join([*each, pooled, spread, sd]) + " |")
    return [*lines, ""]
