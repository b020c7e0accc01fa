"""The report's bar plots: success and peak force per task and condition, one colour per policy."""

from __future__ import annotations

from pathlib import Path

from .conditions import Condition
from .sections import Plots, ReportData, pyplot, saved


def plot(data: ReportData, folder: Path) -> Plots:
    """success_rate.png (nominal and other conditions, with interval bars) and peak_force.png."""
    plan, cells, plt = data.plan, data.cells, pyplot()
    conditions = list(dict.fromkeys(c for (_, _, c) in sorted(cells) if Condition(c).spec.compared))
    groups = [(t, c) for t in plan.tasks for c in conditions if any((t, f, c) in cells for f in plan.fusions)]
    if not groups:
        return []
    paths = []
    for alt, name, value, ylabel in (
        ("success", "success_rate.png", lambda c: 100 * c["success_rate"], "success (%)"),
        ("peak force", "peak_force.png", lambda c: c["mean_peak_force"], "mean peak force (N)"),
    ):
        fig, ax = plt.subplots(figsize=(max(6, 1.2 * len(groups)), 3.5))
        width = 0.8 / len(plan.fusions)
        for i, fusion in enumerate(plan.fusions):
            xs, ys, errors = [], [], [[], []]
            for x, (task, condition) in enumerate(groups):
                cell = cells.get((task, fusion, condition))
                if cell is None:
                    continue
                xs.append(x + (i - (len(plan.fusions) - 1) / 2) * width)
                ys.append(value(cell))
                interval = (100 * cell["wilson95"][0], 100 * cell["wilson95"][1])
                low, high = interval if name == "success_rate.png" else (ys[-1], ys[-1])
                errors[0].append(max(0.0, ys[-1] - low))  # rounding can put a bound a hair past the rate
                errors[1].append(max(0.0, high - ys[-1]))
            if xs:  # one colour per fusion in every plot; unfinished fusions are left out of the legend
                ax.bar(xs, ys, width, yerr=errors if name == "success_rate.png" else None, capsize=2, label=fusion,
                       color=f"C{i}")  # fmt: skip
        labels = [f"{t}\n{c}" for t, c in groups]
        ax.set_xticks(range(len(groups)), labels, fontsize=7, rotation=30 if len(groups) > 6 else 0)
        ax.set_ylabel(ylabel)
        ax.legend(fontsize=8)
        paths.append((alt, saved(fig, folder / name)))
    return paths
