"""The tasks, by name."""

from __future__ import annotations

from .base import Task
from .insert_plug import InsertPlug
from .press_pump import PressPump
from .press_pump_v1 import PressPumpV1
from .wipe_board import WipeBoard

TASKS: dict[str, type[Task]] = {cls.name: cls for cls in (InsertPlug, PressPump, PressPumpV1, WipeBoard)}


def make_task(name: str, variant: str = "default") -> Task:
    if name not in TASKS:
        raise ValueError(f"unknown task {name!r}; tasks: {sorted(TASKS)}")
    return TASKS[name](variant)
