"""Learning curves: the success of each run's earlier checkpoints (``eval.curve``) against training steps
and wall time (a table and ``learning_curve.png``), and each run's training loss (a table and
``training_loss.png``)."""

from __future__ import annotations

from pathlib import Path

from .cells import Cells, rate
from .conditions import NOMINAL, Condition
from .plan import Plan
from .sections import Plots, ReportData, pyplot, saved


def points(plan: Plan, cells: Cells, task: str, policy: str) -> list[tuple[int, float, dict]]:
    """A policy's learning curve on a task: (step, training wall minutes then, cell) for each evaluated
    checkpoint, the last included; the wall time at a step is the training's, pro rata (a run's steps
    cost alike), per run for pooled cells."""
    steps = [*plan.eval.curve, plan.train.steps]
    conditions = [Condition.of("step", str(step)) for step in plan.eval.curve] + [NOMINAL]
    found = [(step, cells.get((task, policy, c))) for step, c in zip(steps, conditions)]
    return [(step, c["train_wall_s"] / c.get("runs", 1) * step / plan.train.steps / 60, c) for step, c in found if c]


def render(plan: Plan, cells: Cells) -> list[str]:
    """The report's table: success at every evaluated step, with the training minutes to it."""
    if not plan.eval.curve:
        return []
    steps = [*plan.eval.curve, plan.train.steps]
    lines = [f"## Learning curves: success of earlier checkpoints ({plan.eval.split} seeds)", "",
             "| task | policy | " + " | ".join(f"step {s}" for s in steps) + " |", "|---|---|" + "---|" * len(steps)]  # fmt: skip
    for task in plan.tasks:
        for policy in plan.fusions:
            found = {step: (minutes, c) for step, minutes, c in points(plan, cells, task, policy)}
            row = [f"{rate(found[s][1])} ({found[s][0]:.0f} min)" if s in found else "-" for s in steps]
            lines.append(f"| `{task}` | {policy} | " + " | ".join(row) + " |")
    return [*lines, "", "Minutes: the training's wall time up to the step (its whole time, pro rata by step).", ""]


def plot(data: ReportData, folder: Path) -> Plots:
    """learning_curve.png: per task, success against training wall time, one line per policy."""
    plan, cells = data.plan, data.cells
    if not plan.eval.curve:
        return []
    plt = pyplot()
    fig, axes = plt.subplots(1, len(plan.tasks), figsize=(4.5 * len(plan.tasks), 3.5), squeeze=False)
    for ax, task in zip(axes[0], plan.tasks):
        for i, policy in enumerate(plan.fusions):
            curve = points(plan, cells, task, policy)
            if not curve:
                continue
            xs = [minutes for _, minutes, _ in curve]
            ys = [100 * c["success_rate"] for _, _, c in curve]
            low = [max(0.0, y - 100 * c["wilson95"][0]) for y, (_, _, c) in zip(ys, curve)]
            high = [max(0.0, 100 * c["wilson95"][1] - y) for y, (_, _, c) in zip(ys, curve)]
            ax.errorbar(xs, ys, yerr=[low, high], marker="o", capsize=2, label=policy, color=f"C{i}")
        ax.set_title(task, fontsize=9)
        ax.set_xlabel("training wall time (min)")
        ax.set_ylabel(f"{plan.eval.split} success (%)")
        ax.set_ylim(0, 100)
        ax.legend(fontsize=8)
    return [("learning curves", saved(fig, folder / "learning_curve.png"))]


def losses(cells: Cells) -> dict[tuple[str, str], list[tuple[int, float]]]:
    """(task, run) -> the training loss at each logged step, from the run's nominal cell (cells written
    before trainings kept their loss carry none)."""
    return {(task, run): [tuple(point) for point in cell["train_losses"]]
            for (task, run, condition), cell in sorted(cells.items())
            if condition == NOMINAL and cell.get("train_losses")}  # fmt: skip


def render_losses(data: ReportData) -> list[str]:
    """The report's table of training loss: first, middle and last logged step of each run."""
    found = losses(data.runs)
    if not found:
        return []
    lines = ["## Training loss (lerobot-train's log)", "", "| task | run | loss at logged steps |", "|---|---|---|"]
    for (task, run), curve in found.items():
        shown = dict.fromkeys([curve[0], curve[len(curve) // 2], curve[-1]])
        lines.append(f"| `{task}` | {run} | " + ", ".join(f"{loss:.3f} at step {step}" for step, loss in shown) + " |")
    return [*lines, ""]


def plot_losses(data: ReportData, folder: Path) -> Plots:
    """training_loss.png: each run's training loss against its steps, on a log scale."""
    found = losses(data.runs)
    if not found:
        return []
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    for (task, run), curve in found.items():
        label = run if len(data.plan.tasks) == 1 else f"{task}/{run}"
        ax.plot([step for step, _ in curve], [loss for _, loss in curve], label=label)
    ax.set_xlabel("training step")
    ax.set_ylabel("training loss")
    ax.set_yscale("log")
    ax.legend(fontsize=8)
    return [("training loss", saved(fig, folder / "training_loss.png"))]
