"""The robustness sweep in the report: each force-reading policy under each sensor fault at rising
severity (``[eval.faults]``), against the policy without force, which meets every fault unchanged.

A policy that gets no force information ignores the sensor, so its nominal cell is its rate under
every fault: the flat reference. Each row tests the policy under the fault against that reference on
the same seeds (`comparisons.compare`: McNemar where both keep their outcomes).
"""

from __future__ import annotations

from pathlib import Path

from .cells import Cells
from .comparisons import compare
from .conditions import NOMINAL, Condition
from .plan import Plan
from .sections import Plots, ReportData, pyplot, saved


def reference_policy(plan: Plan) -> str | None:
    """The flat reference: the plan's first policy without force information."""
    return next((p for p in plan.fusions if not plan.reads_force(p)), None)


def severity_cells(plan: Plan, cells: Cells, task: str, policy: str, fault: str) -> list[dict | None]:
    """The policy's cells at severity 0 (nominal) to n of one fault."""
    names = [Condition.of("fault", f"{fault}_{k}") for k in range(1, len(plan.eval.faults[fault]) + 1)]
    return [cells.get((task, policy, NOMINAL)), *(cells.get((task, policy, c)) for c in names)]


def render(plan: Plan, cells: Cells) -> list[str]:
    """The sweep's table: success per fault and severity, and the test against the reference policy."""
    if not plan.eval.faults:
        return []
    reference = reference_policy(plan)
    head = "| task | policy | fault | severity | sensor | success | vs " + f"{reference} (nominal) | McNemar p |"
    lines = ["## Robustness: sensor faults at rising severity", "",
             (f"Policies that read the force, under one sensor fault at a time; `{reference}` gets no force "
              "information, so its nominal rate stands for every fault."), "", head, "|---|---|---|---|---|---|---|---|"]  # fmt: skip
    for task in plan.tasks:
        base = cells.get((task, reference, NOMINAL)) if reference else None
        for policy in (p for p in plan.fusions if plan.reads_force(p)):
            for fault, severities in plan.eval.faults.items():
                found = severity_cells(plan, cells, task, policy, fault)
                for k, cell in enumerate(found):
                    if cell is None:
                        continue
                    sensor = ", ".join(f"{n}={v}" for n, v in severities[k - 1].items()) if k else "nominal"
                    test = ["-", "-"]
                    if base is not None:
                        c = compare(policy, reference, task, cell["condition"], [cell], [base])
                        interval = f"[{round(100 * c.interval[0]):+d}, {round(100 * c.interval[1]):+d}]"
                        test = [f"{round(100 * c.difference):+d} pts {interval}", f"{c.p_value:.3g}"]
                    rate = f"{cell['successes']}/{cell['episodes']} {100 * cell['success_rate']:.0f}%"
                    lines.append(
                        f"| `{task}` | {policy} | {fault} | {k} | {sensor} | {rate} | " + " | ".join(test) + " |"
                    )
    return [*lines, ""]


def plot(data: ReportData, folder: Path) -> Plots:
    """robustness_<task>.png: per fault, success against severity, one line per force-reading policy, the
    reference policy's nominal rate as a dashed line."""
    plan, cells = data.plan, data.cells
    if not plan.eval.faults:
        return []
    reference, paths, plt = reference_policy(plan), [], pyplot()
    for task in plan.tasks:
        fig, axes = plt.subplots(1, len(plan.eval.faults), figsize=(3.2 * len(plan.eval.faults), 3.2), squeeze=False)
        for ax, fault in zip(axes[0], plan.eval.faults):
            for i, policy in enumerate(plan.fusions):
                if not plan.reads_force(policy):
                    continue
                points = [
                    (k, 100 * c["success_rate"])
                    for k, c in enumerate(severity_cells(plan, cells, task, policy, fault))
                    if c
                ]
                if points:
                    ax.plot(*zip(*points), marker="o", label=policy, color=f"C{i}")
            base = cells.get((task, reference, NOMINAL)) if reference else None
            if base is not None:
                ax.axhline(100 * base["success_rate"], linestyle="--", color="gray", label=f"{reference} (no force)")
            ax.set_title(fault, fontsize=9)
            ax.set_xlabel("severity (0: nominal)")
            ax.set_xticks(range(len(plan.eval.faults[fault]) + 1))
            ax.set_ylim(0, 100)
        axes[0][0].set_ylabel(f"success on `{task}` (%)")
        axes[0][0].legend(fontsize=7)
        paths.append((f"robustness {task}", saved(fig, folder / f"robustness_{task}.png")))
    return paths
