"""Where a run keeps everything: `Layout` names every path of a run.

Heavy outputs (datasets, checkpoints, lerobot-eval folders) go under ``output``, the small per-cell result
files (the ones to commit) under ``results``. Every name that makes a path is an identifier (`folder_name`),
so no plan's name leaves the run's folders.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .conditions import Condition
    from .stages import StageId

STAGES_FOLDER = "stages"  # the stage markers


def folder_name(name: str) -> str:
    """A task, policy or condition name as a path component: an identifier, so that no path it makes
    leaves the run's folders or names a parent (``""``, ``..``)."""
    if not name.isidentifier():
        raise ValueError(f"{name!r} cannot name a folder of the run: names must be identifiers (letters, digits, _)")
    return name


@dataclass(frozen=True)
class Layout:
    output: Path
    results: Path

    def dataset(self, task: str) -> Path:
        return self.output / "data" / folder_name(task)

    def decoded_dataset(self, task: str) -> Path:
        """The task's recording with its camera videos decoded into images (``[record] decode``)."""
        return self.output / "data" / f"{folder_name(task)}__images"

    def windowed_dataset(self, task: str, name: str) -> Path:
        """The task's dataset with the force windows the compared policy ``name`` trains on."""
        return self.output / "data" / f"{folder_name(task)}__{folder_name(name)}"

    def force_traces(self, task: str) -> Path:
        return self.output / "data" / f"{task}_force_traces.npy"

    @property
    def tokenizer(self) -> Path:
        return self.output / "tokenizer"

    def train_dir(self, task: str, run: str) -> Path:
        return self.output / "train" / folder_name(task) / folder_name(run)

    def checkpoint(self, task: str, run: str) -> Path:
        return self.train_dir(task, run) / "checkpoints" / "last" / "pretrained_model"

    def checkpoint_at(self, task: str, run: str, step: int, steps: int) -> Path:
        """The checkpoint a training of ``steps`` steps saved at ``step`` (LeRobot keeps every one)."""
        from lerobot.common.train_utils import get_step_identifier

        return self.train_dir(task, run) / "checkpoints" / get_step_identifier(step, steps) / "pretrained_model"

    def dagger_dir(self, task: str, run: str) -> Path:
        """A DAgger round's work on the episodes of trained run ``run``: its ``labels``, their dataset
        (``labelled``) and that dataset merged with the recording (``aggregated``), which its variant trains on."""
        return self.output / "dagger" / folder_name(task) / folder_name(run)

    def eval_dir(self, task: str, run: str, condition: Condition | str) -> Path:
        return self.output / "eval" / folder_name(task) / folder_name(run) / folder_name(str(condition))

    def cell_result(self, task: str, run: str, condition: Condition | str) -> Path:
        name = "__".join(map(folder_name, (task, run, str(condition))))
        return self.results / "cells" / f"{name}.json"

    def reference_result(self, task: str, expert: str) -> Path:
        """A scripted expert's result on the evaluation seeds (`REFERENCES`), beside the cells."""
        return self.results / "references" / f"{folder_name(task)}__{folder_name(expert)}.json"

    def reference_metrics(self, task: str, expert: str) -> Path:
        return self.output / "references" / f"{folder_name(task)}__{folder_name(expert)}.jsonl"

    def stage_record(self, stage: StageId | str) -> Path:
        """The marker a finished stage leaves (its wall time), under ``output``."""
        return self.output / STAGES_FOLDER / f"{_file_stem(stage)}.json"

    def stage_started(self, stage: StageId | str) -> Path:
        """The marker a stage leaves before it writes its folders: what it may delete when run again."""
        return self.output / STAGES_FOLDER / f"{_file_stem(stage)}.started"

    def log(self, stage: StageId | str) -> Path:
        return self.output / "logs" / f"{_file_stem(stage)}.log"


def _file_stem(stage: StageId | str) -> str:
    """A stage's marker and log file name: its name with ``__`` for ``/`` (``train__press_pump__fvlmoe``)."""
    return str(stage).replace("/", "__")
