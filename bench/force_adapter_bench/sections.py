"""A report section: the markdown lines it renders and the plots it writes, from one `ReportData`.

The report is `report.SECTIONS` in order: a new table or plot is one more `Section`, and its plots are
embedded under the report from the paths its ``plots`` returns.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .cells import Cells
from .plan import Plan


@dataclass(frozen=True)
class ReportData:
    """Everything a section reads: the plan, the cells pooled over each policy's runs, each run's own cells,
    the scripted experts' reference cells, the stages' wall times and the machine."""

    plan: Plan
    cells: Cells
    runs: Cells
    references: Cells = field(default_factory=dict)
    walls: dict[str, float] = field(default_factory=dict)
    machine: dict[str, Any] = field(default_factory=dict)


Plots = list[tuple[str, Path]]  # (alt text, file) of each plot written


@dataclass(frozen=True)
class Section:
    render: Callable[[ReportData], list[str]]
    plots: Callable[[ReportData, Path], Plots] = lambda data, folder: []


def pyplot() -> Any:
    """matplotlib's pyplot, drawing to files only."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def saved(figure: Any, path: Path) -> Path:
    """Lay ``figure`` out, write it to ``path`` (the reports' resolution) and close it."""
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    pyplot().close(figure)
    return path
