"""Whose results a run's folders hold, and which edits of a plan keep them.

A run stores its plan's text in its output and results folders. Running a plan there again is
allowed when every stage already done there means the same under the plan given now: its
definition is the command lines it and the stages it needs run (the same builders the stages
use, so nothing here can drift from what runs). An edit that changes only stages not yet run
(a mistyped evaluation setting found after the trainings, say) keeps the finished ones; an edit
that would change a finished stage, or drop it, is refused naming it.
"""

from __future__ import annotations

import fcntl
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from .layout import STAGES_FOLDER, Layout
from .plan import Plan
from .plan_file import parse_plan
from .stages import StageId, definitions, finished, stage_graph

PLAN_FILE = "plan.toml"
LOCK_FILE = ".lock"
DEFINITION_DEVICE = "cpu"  # where a stage runs does not change what it computes
RESULT_FOLDERS = {LOCK_FILE, "cells", "references", "videos"}  # what a copy of a run's results holds


def stage_definitions(plan: Plan, layout: Layout) -> dict[StageId, tuple[str, ...]]:
    """Every stage of ``plan`` -> the command lines that make its output, those of what it needs included."""
    return definitions(stage_graph(plan, layout, DEFINITION_DEVICE))


def is_done(layout: Layout, stage: StageId) -> bool:
    """Whether ``stage`` left results in the folders: its cell, its marker, or (a training) a checkpoint,
    which a resume continues under the settings it started with."""
    return finished(layout, stage) or (stage.kind == "train" and (layout.train_dir(stage.task, stage.run) /
                                                                  "checkpoints").is_dir())  # fmt: skip


def check_folders(layout: Layout, plan: Plan) -> None:
    """Refuse the run's folders if they hold another plan's results, or finished stages that ``plan``
    defines differently or drops; writes nothing."""
    definitions = stage_definitions(plan, layout)
    for folder in (layout.output, layout.results):
        stored = folder / PLAN_FILE
        if not stored.is_file():
            continue
        try:
            before = parse_plan(stored.read_text())
        except ValueError as error:
            raise ValueError(
                f"the plan stored in {stored}, which made this folder's results, does not load: {error}"
            ) from None
        if before.name != plan.name:
            raise ValueError(
                f"{folder} holds the results of a different plan, {before.name!r} ({stored}); use another folder"
            )
        changed = [
            stage for stage, definition in stage_definitions(before, layout).items()
            if definitions.get(stage) != definition and is_done(layout, stage)
        ]  # fmt: skip
        if changed:
            raise ValueError(
                f"{folder} holds finished stages that this plan changes or drops ({len(changed)}: "
                f"{', '.join(map(str, changed[:4]))}{', ...' if len(changed) > 4 else ''}), made under the plan in {stored}: "
                "run that plan, change only stages not yet run, or use another folder"
            )


def check_foreign(layout: Layout) -> None:
    """Refuse an output or results folder that holds files but neither a plan this bench stored there nor its
    stage markers: a folder the user made (a dataset they recorded, a report they wrote), which a run would
    write into. A copy of a run's finished stages (with their markers) or of its results (``cells/``, ...)
    is taken. Writes nothing."""
    for folder in dict.fromkeys((layout.output, layout.results)):
        if folder.is_dir() and not (folder / PLAN_FILE).is_file() and not (folder / STAGES_FOLDER).is_dir():
            theirs = sorted(p.name for p in folder.iterdir() if p.name not in RESULT_FOLDERS and p != layout.results)
            if theirs:
                raise ValueError(
                    f"{folder} holds files that no force-adapter-bench run made ({', '.join(theirs[:3])}"
                    f"{', ...' if len(theirs) > 3 else ''}); use an empty or new folder, or pass --adopt to run there "
                    "(the bench then still deletes only what it wrote)"
                )


def claim_folders(layout: Layout, plan: Plan, adopt: bool = False) -> None:
    """Make the run's folders this plan's (`check_folders` first, and `check_foreign` unless ``adopt``); the
    plan's text is stored anew."""
    if not adopt:
        check_foreign(layout)
    check_folders(layout, plan)
    for folder in (layout.output, layout.results):
        folder.mkdir(parents=True, exist_ok=True)
        stored = folder / PLAN_FILE
        if not stored.is_file() or stored.read_text() != plan.source:
            stored.write_text(plan.source)


@contextmanager
def exclusive_use(folder: Path) -> Iterator[int]:
    """Hold ``folder`` for one run: a lock on ``folder/.lock``; yields its file descriptor, which the run
    passes to its subprocesses, so that a stage left running by a killed run (SIGKILL cannot be caught)
    still holds the folder and a rerun is refused rather than training beside it."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / LOCK_FILE, "a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ValueError(
                f"{folder} is in use by another force-adapter-bench run, or by a stage that a killed run left "
                f"running (see the processes naming {folder}); wait for it to end or stop it, then run again"
            ) from None
        yield lock.fileno()
