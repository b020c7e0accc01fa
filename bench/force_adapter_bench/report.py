"""The report of a results folder: ``report.md`` (`SECTIONS` in order, their plots under them) and
``results.json`` (every cell), from the cell and reference files, each checked against its file's name."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from . import curves, robustness, tables
from .comparisons import render as render_comparisons
from .machine import describe
from .plan import Plan
from .plots import plot
from .pooling import pool_runs, render_seeds
from .sections import ReportData, Section
from .setup_section import setup
from .stages import StageId
from .tables import training_of


def load_cells(results: Path) -> dict[tuple[str, str, str], dict[str, Any]]:
    """(task, fusion, condition) -> the cell's result file (``cells/<task>__<run>__<condition>.json``)."""
    return _load_results(results / "cells", ("task", "fusion", "condition"))


def load_references(results: Path) -> dict[tuple[str, str, str], dict[str, Any]]:
    """(task, expert, "nominal") -> the scripted expert's result on the evaluation seeds."""
    found = _load_results(results / "references", ("task", "expert"))
    return {(*key, "nominal"): result for key, result in found.items()}


def _load_results(folder: Path, fields: tuple[str, ...]) -> dict[tuple[str, ...], dict[str, Any]]:
    """The result files of ``folder`` by the identity their names give (``<field>__<field>....json``, as the
    pipeline writes them), each checked against the identity it holds: a copy or a renamed file would
    otherwise replace a real result without a word. Anything else there is refused, naming the file."""
    found = {}
    for path in sorted(folder.glob("*.json")):
        key = tuple(path.stem.split("__"))
        if len(key) != len(fields) or not all(part.isidentifier() for part in key):
            raise ValueError(f"{path} is not a result file of the bench: its name must be "
                             f"{'__'.join(f'<{f}>' for f in fields)}.json; move it out of {folder}")  # fmt: skip
        try:
            result = json.loads(path.read_text())
            held = tuple(result[field] for field in fields)
        except (ValueError, KeyError, TypeError) as error:  # JSONDecodeError is a ValueError
            raise ValueError(f"{path} is not a result file of the bench ({type(error).__name__}: {error})") from None
        if "condition" not in fields and result.get("condition") != "nominal":
            raise ValueError(f"{path} holds condition {result.get('condition')!r}; a reference is nominal")
        if held != key:
            raise ValueError(f"{path} holds the result of {'/'.join(map(str, held))}, not the {'/'.join(key)} its "
                             "name says: a copy or a renamed file; move it out of the folder")  # fmt: skip
        found[key] = result
    return found


def render_markdown(
    plan: Plan, cells: dict, walls: dict[str, float], machine: dict[str, Any], references: dict | None = None
) -> str:
    """The report's text: its title, then every section of `SECTIONS` in order."""
    data = ReportData(plan, pool_runs(plan, cells), cells, references or {}, walls, machine)
    lines = [f"# force-adapter-bench: plan `{plan.name}`", ""]
    finished, total = sum(cell in cells for cell in plan.cells()), len(plan.cells())
    if finished < total:
        lines += [f"**Partial**: {finished} of {total} cells evaluated so far.", ""]
    for section in SECTIONS:
        lines += section.render(data)
    return "\n".join(lines) + "\n"


RECORDING_KINDS = ("record", "decode", "tokenizer")  # stages whose time only their markers (or a report) keep


def stage_walls(stages: Path, cells: dict, earlier: dict[str, float]) -> dict[str, float]:
    """Wall seconds per stage: recordings, their decoding and the tokenizer from their markers under ``stages`` if this
    machine ran them, else as an earlier report of these results gave them (``earlier``); trainings and
    evaluations from the cells' result files (which are kept). A policy trained again for some of its
    cells counts both trainings."""
    walls = {name: wall for name, wall in earlier.items() if StageId.parse(name).kind in RECORDING_KINDS}
    for marker in sorted(stages.glob("*.json")) if stages.is_dir() else []:
        stage = StageId.parse(marker.stem.replace("__", "/"))
        if stage.kind in RECORDING_KINDS:
            walls[str(stage)] = json.loads(marker.read_text())["wall_s"]
    trainings: dict[str, dict[str | float, float]] = {}
    evals = {}
    for (task, fusion, condition), cell in sorted(cells.items()):
        if "train_wall_s" in cell:  # not for a checkpoint trained elsewhere
            trainings.setdefault(str(StageId("train", task, fusion)), {})[training_of(cell)] = cell["train_wall_s"]
        if "wall_s" in cell.get("dagger", {}):
            walls[str(StageId("dagger", task, cell["dagger"]["labelled_run"]))] = cell["dagger"]["wall_s"]
        evals[str(StageId("eval", task, fusion, condition))] = cell["eval_wall_s"]
    return dict(sorted(walls.items())) | {name: sum(runs.values()) for name, runs in trainings.items()} | evals


def write_report(plan: Plan, results: Path, stages: Path) -> Path:
    """Write report.md, results.json and the sections' plots into ``results``; returns the report's path. What
    only an earlier results.json knows (recording and tokenizer times run on another machine, the machine of
    cells that do not name theirs) is kept, so re-rendering committed results changes nothing it knew."""
    cells, references = load_cells(results), load_references(results)
    earlier = json.loads((results / "results.json").read_text()) if (results / "results.json").is_file() else {}
    walls = stage_walls(stages, cells, earlier.get("stage_wall_s", {}))
    unrecorded = earlier.get("machine") or describe(threads=1)  # first written by the machine that ran the cells
    results.mkdir(parents=True, exist_ok=True)
    data = ReportData(plan, pool_runs(plan, cells), cells, references, walls, unrecorded)
    figures = [figure for section in SECTIONS for figure in section.plots(data, results)] if cells else []
    (results / "results.json").write_text(json.dumps({
        "plan": plan.name, "machine": unrecorded, "stage_wall_s": walls,
        "cells": [cells[key] for key in sorted(cells)],
        **({"references": [references[key] for key in sorted(references)]} if references else {}),
    }, indent=2))  # fmt: skip
    path = results / "report.md"
    text = render_markdown(plan, cells, walls, unrecorded, references)
    text += "".join(f"\n![{alt}]({file.relative_to(results)})\n" for alt, file in figures)
    path.write_text(text)
    return path


# The report, in order: each section renders from the same data, and the plots it writes are shown under it all.
SECTIONS = (
    Section(lambda d: tables.main_table(d.plan, d.cells, d.references), plots=plot),
    Section(lambda d: tables.ordering(d.plan, d.cells)),
    Section(lambda d: render_seeds(d.plan, d.runs)),
    Section(lambda d: render_comparisons(d.plan, d.cells, d.references)),
    Section(lambda d: tables.sensitivity(d.plan, d.cells)),
    Section(lambda d: tables.measures(d.plan, d.cells)),
    Section(lambda d: tables.generalization(d.plan, d.cells)),
    Section(lambda d: robustness.render(d.plan, d.cells), plots=robustness.plot),
    Section(lambda d: curves.render(d.plan, d.cells), plots=curves.plot),
    Section(curves.render_losses, plots=curves.plot_losses),
    Section(lambda d: tables.action_steps(d.plan, d.cells)),
    Section(lambda d: setup(d.plan, d.runs, d.walls, d.machine)),
)
