"""The work of each kind of stage: what it runs, what it checks, the marker or result file it leaves.

Every stage is resumable. A stage cut off leaves no marker: a recording or an evaluation starts again
from nothing, a training continues from its last intact checkpoint. A stage deletes only a folder of
its own that a run of this bench began (`remove_stage_folder`).
"""

from __future__ import annotations

import json
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from . import commands, training_log
from .cells import summarize_eval, summarize_metrics
from .checkpoints import file_sha256, intact_checkpoint, parameter_count, pretrained_record, trained_steps
from .conditions import NOMINAL
from .layout import Layout
from .machine import describe, stack_versions
from .plan import Plan
from .processes import ProcessRunner, StageFailed
from .stages import Stage, StageId


@dataclass(frozen=True)
class StageContext:
    """What every stage's work reads: the plan, where the run keeps its files, and what runs its commands."""

    plan: Plan
    layout: Layout
    runner: ProcessRunner


def run_stage(context: StageContext, stage: Stage) -> None:
    """Do ``stage``'s work (its kind's function of `WORK`)."""
    WORK[stage.kind](context, stage)


def _mark(layout: Layout, stage: StageId, **details: Any) -> None:
    path = layout.stage_record(stage)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(details, indent=2))


def begin_stage(layout: Layout, stage: StageId) -> None:
    """Leave the proof that this bench is about to write ``stage``'s folders: the only folders
    `remove_stage_folder` will delete are those of a stage begun so (a dataset a user recorded
    into ``<output>/data/<task>`` is theirs, and is never taken for an interrupted recording)."""
    path = layout.stage_started(stage)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"started": time.time()}))


def remove_stage_folder(folder: Path, layout: Layout, stage: StageId) -> None:
    """Delete ``stage``'s own folder, left by an interrupted run of it. The folder must lie at least two
    levels inside the output folder (``data/<task>``, ``train/<task>/<run>``, ...) and the stage must have
    been begun by this bench (`begin_stage`); anything else is refused before anything is deleted
    (`folder_name` refuses an empty or parent name before a path is made)."""
    output, target = layout.output.resolve(), folder.resolve()
    if not target.is_relative_to(output) or len(target.relative_to(output).parts) < 2 or ".." in folder.parts:
        raise StageFailed(f"refusing to delete {folder}: it is not a stage's folder inside {layout.output}")
    marker = layout.stage_record(stage)
    proofs = (layout.stage_started(stage), marker, marker.with_suffix(".partial.json"))  # the last two: older runs'
    if not any(proof.is_file() for proof in proofs):
        raise StageFailed(
            f"refusing to delete {folder}: stage {stage} would write there, but no run of this bench began it "
            f"(no {layout.stage_started(stage)}), so it may be your own data; move it out of {layout.output} "
            "or use another --output"
        )
    shutil.rmtree(target)


def _record(context: StageContext, stage: Stage) -> None:
    plan, layout, task = context.plan, context.layout, stage.id.task
    root = layout.dataset(task)
    if root.exists():  # an interrupted recording: recording is reproducible, so start it again
        remove_stage_folder(root, layout, stage.id)
    decode = StageId("decode", task)
    if layout.decoded_dataset(task).exists():  # a decoded copy of an earlier recording: decoded again after
        remove_stage_folder(layout.decoded_dataset(task), layout, decode)
        layout.stage_record(decode).unlink(missing_ok=True)
    begin_stage(layout, stage.id)
    start = time.perf_counter()
    _run_commands(context, stage)
    episodes = write_force_traces(root, layout.force_traces(task))
    if episodes != plan.record.episodes:  # never train on fewer episodes than the report says
        raise StageFailed(
            f"{stage.id} holds {episodes} episodes, not the plan's {plan.record.episodes}; see {layout.log(stage.id)}"
        )
    _mark(layout, stage.id, wall_s=time.perf_counter() - start, episodes=episodes)


def _run_commands(context: StageContext, stage: Stage) -> None:
    for argv in stage.commands:
        context.runner.run(list(argv), context.layout.log(stage.id))


def write_force_traces(dataset_root: Path, path: Path) -> int:
    """Save each recorded episode's force readings as [episodes, steps, 6] (shorter ones repeat their last)."""
    import pandas as pd

    frames = pd.concat(pd.read_parquet(p, columns=["episode_index", "observation.force"])
                       for p in sorted((dataset_root / "data").rglob("*.parquet")))  # fmt: skip
    traces = [np.stack(group["observation.force"].to_numpy()) for _, group in frames.groupby("episode_index")]
    length = max(len(trace) for trace in traces)
    padded = np.stack([np.concatenate([t, np.repeat(t[-1:], length - len(t), axis=0)]) for t in traces])
    np.save(path, padded.astype(np.float32))
    return len(traces)


def _decode(context: StageContext, stage: Stage) -> None:
    start = time.perf_counter()
    if not context.layout.decoded_dataset(stage.id.task).exists():  # else written whole before its marker was
        begin_stage(context.layout, stage.id)
        _run_commands(context, stage)
    _mark(context.layout, stage.id, wall_s=time.perf_counter() - start)


def _windows(context: StageContext, stage: Stage) -> None:
    start, (task, policy) = time.perf_counter(), (stage.id.task, stage.id.run)
    if not context.layout.windowed_dataset(task, policy).exists():  # else written whole before its marker was
        _run_commands(context, stage)
    _mark(context.layout, stage.id, wall_s=time.perf_counter() - start,
          windows=list(context.plan.force_windows(policy)))  # fmt: skip


def _dagger(context: StageContext, stage: Stage) -> None:
    """Label trained run ``run``'s episodes on the DAgger seeds and merge them after the training dataset."""
    plan, layout, (task, run) = context.plan, context.layout, (stage.id.task, stage.id.run)
    folder = layout.dagger_dir(task, run)
    if folder.exists():  # cut off: its labels may hold a part of the episodes, and a seed is labelled once
        remove_stage_folder(folder, layout, stage.id)
    begin_stage(layout, stage.id)
    (folder / "labels").mkdir(parents=True)
    start = time.perf_counter()
    label, *build = stage.commands  # lerobot-eval labelling, then the labels' dataset and the merge
    context.runner.run(list(label), layout.log(stage.id))
    labelled = {path.name for path in (folder / "labels").glob("seed_*.npz")}
    if labelled != {f"seed_{seed}.npz" for seed in plan.dagger.seeds}:
        raise StageFailed(
            f"{stage.id} labelled {len(labelled)} episodes, not the plan's {plan.dagger.episodes} (seeds "
            f"{plan.dagger.seed}..{plan.dagger.seeds[-1]}); see {layout.log(stage.id)}"
        )
    for argv in build:
        context.runner.run(list(argv), layout.log(stage.id))
    policy = summarize_metrics(folder / "metrics.jsonl", plan.dagger.seeds)  # how the labelled policy did
    trained = json.loads(layout.stage_record(StageId("train", task, run)).read_text())  # the checkpoint that drove
    _mark(layout, stage.id, wall_s=time.perf_counter() - start, episodes=len(labelled),
          policy_successes=policy["successes"], frames=_frames(folder / "labelled"),
          labelled_sha256=trained.get("checkpoint_sha256"))  # fmt: skip


def _frames(dataset_root: Path) -> int:
    return json.loads((dataset_root / "meta" / "info.json").read_text())["total_frames"]


def _tokenizer(context: StageContext, stage: Stage) -> None:
    start = time.perf_counter()
    if not context.layout.tokenizer.exists():  # else written whole before its marker was (the tool renames it)
        _run_commands(context, stage)
    _mark(context.layout, stage.id, wall_s=time.perf_counter() - start)


def _train(context: StageContext, stage: Stage) -> None:
    plan, layout, (task, run) = context.plan, context.layout, (stage.id.task, stage.id.run)
    folder, checkpoint = layout.train_dir(task, run), layout.checkpoint(task, run)
    partial = layout.stage_record(stage.id).with_suffix(".partial.json")
    intact = intact_checkpoint(folder)
    # earlier segments count only through a checkpoint they left: one that never checkpointed left nothing
    spent = _time_spent(partial, layout.log(stage.id)) if intact is not None else 0.0
    if intact is not None and trained_steps(intact) == plan.train.steps:  # finished, cut off before its marker
        argv = None
    elif intact is not None:  # a later checkpoint cut off mid-save is written again
        argv = commands.resume_argv(plan, layout, task, run, intact)
    else:
        if folder.exists():  # started but never checkpointed whole: lerobot-train refuses an existing folder
            remove_stage_folder(folder, layout, stage.id)
        argv = list(stage.commands[0])
        begin_stage(layout, stage.id)
    start = time.perf_counter()
    partial.parent.mkdir(parents=True, exist_ok=True)
    partial.write_text(json.dumps({"wall_s": spent, "running_since": time.time()}))
    try:
        if argv is not None:
            context.runner.run(argv, layout.log(stage.id))
    finally:
        partial.write_text(json.dumps({"wall_s": spent + time.perf_counter() - start}))
    step = trained_steps(checkpoint)
    if step != plan.train.steps:
        raise StageFailed(f"{stage.id} ended at step {step}, not {plan.train.steps}; see {layout.log(stage.id)}")
    _mark(layout, stage.id, wall_s=spent + time.perf_counter() - start, steps=step,
          parameters=parameter_count(checkpoint), checkpoint_sha256=file_sha256(checkpoint / "model.safetensors"),
          versions=stack_versions(), machine=describe(threads=1),
          losses=training_log.losses(layout.log(stage.id), plan.train.log_freq))  # fmt: skip
    partial.unlink()


def _time_spent(partial: Path, log: Path) -> float:
    """Wall time of a training's earlier segments. A segment killed outright (its session ended)
    never wrote its time: it counts from its start until its log was last written."""
    if not partial.is_file():
        return 0.0
    record = json.loads(partial.read_text())
    if "running_since" not in record or not log.is_file():
        return record["wall_s"]
    return record["wall_s"] + max(0.0, log.stat().st_mtime - record["running_since"])


def _evaluate(context: StageContext, stage: Stage) -> None:
    plan, layout = context.plan, context.layout
    task, run, condition = stage.id.task, stage.id.run, stage.id.cell
    folder = layout.eval_dir(task, run, condition)
    if plan.pretrained(run) is not None:  # a checkpoint trained elsewhere is checked before it is evaluated
        training_record(plan, layout, task, run)
    if folder.exists():  # an interrupted evaluation: its metrics file may hold a part of the episodes
        remove_stage_folder(folder, layout, stage.id)
    begin_stage(layout, stage.id)
    folder.mkdir(parents=True)
    start = time.perf_counter()
    _run_commands(context, stage)
    summary = summarize_eval(folder / "lerobot" / "eval_info.json", folder / "metrics.jsonl", plan.eval.seeds)
    train = training_record(plan, layout, task, run)  # after the evaluation too: the weights it read
    checkpoint = commands.evaluated_checkpoint(plan, layout, task, run, condition)
    earlier = condition.step is not None  # a learning curve's checkpoint, not the training's last
    result = {
        "task": task, "fusion": run, "condition": str(condition), "policy": plan.policy_of(run),
        "train_seed": train.get("seed", plan.train_seed_of(run)), "split": plan.eval.split, **summary,
        "train_step": train["steps"] if "pretrained" in train else trained_steps(checkpoint),
        "parameters": train["parameters"],
        "checkpoint_sha256": file_sha256(checkpoint / "model.safetensors") if earlier else train.get("checkpoint_sha256"),
        "training_sha256": train.get("checkpoint_sha256"),  # which training: its last checkpoint's digest
        **({"train_wall_s": train["wall_s"]} if "wall_s" in train else {"pretrained": train["pretrained"]}),
        "eval_wall_s": time.perf_counter() - start,
        "versions": stack_versions(), "train_versions": train.get("versions"),
        "machine": describe(threads=1), "train_machine": train.get("machine"),
        "video": _keep_video(folder, layout, stage.id),
        **({"train_losses": train["losses"]} if train.get("losses") and condition == NOMINAL else {}),
    }  # fmt: skip
    base = plan.dagger_base(run)
    if base is not None:  # the round its training data came from, kept where a fresh machine keeps it
        round_ = layout.stage_record(StageId("dagger", task, base))
        result["dagger"] = {"labelled_run": base, "seeds": [plan.dagger.seeds[0], plan.dagger.seeds[-1]],
                            **(json.loads(round_.read_text()) if round_.is_file() else {})}  # fmt: skip
    _write_whole(layout.cell_result(task, run, condition), result)


def training_record(plan: Plan, layout: Layout, task: str, run: str) -> dict[str, Any]:
    """What a run's cells say of its training: the training stage's marker, or for a checkpoint trained already
    its folder (``pretrained``) with what its files say, once its digest, type and fusion are the plan's."""
    folder = plan.pretrained(run)
    if folder is None:
        return json.loads(layout.stage_record(StageId("train", task, run)).read_text())
    try:
        record = pretrained_record(folder, plan.variants[run].sha256)
    except ValueError as error:
        raise StageFailed(f"{run}: {error}") from None
    for key, planned in (("type", plan.policy_type), ("fusion", plan.fusion_of(run))):
        if record[key] != planned:
            raise StageFailed(
                f"{run}: checkpoint {folder} is a {key} {record[key]!r} policy, the plan says {planned!r}"
            )
    return {**record, "pretrained": str(folder)}


def check_pretrained(plan: Plan, layout: Layout) -> None:
    """Every checkpoint trained already is the one the plan names: checked before any stage starts."""
    for run in plan.runs:
        if plan.pretrained(run) is not None:
            training_record(plan, layout, plan.tasks[0], run)


def _reference(context: StageContext, stage: Stage) -> None:
    """A scripted expert on the evaluation seeds: the report's reference row for the task."""
    plan, layout, (task, expert) = context.plan, context.layout, (stage.id.task, stage.id.run)
    metrics = layout.reference_metrics(task, expert)
    metrics.unlink(missing_ok=True)  # an interrupted run's lines: it starts again
    start = time.perf_counter()
    _run_commands(context, stage)
    result = {
        "task": task, "expert": expert, "condition": NOMINAL, "split": plan.eval.split,
        **summarize_metrics(metrics, plan.eval.seeds),
        "eval_wall_s": time.perf_counter() - start, "machine": describe(threads=1),
    }  # fmt: skip
    _write_whole(layout.reference_result(task, expert), result)


def _write_whole(path: Path, result: dict[str, Any]) -> None:
    """Write a result file that is whole or absent (a scratch file renamed into place)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    scratch = path.with_suffix(".tmp")
    scratch.write_text(json.dumps(result, indent=2))
    scratch.replace(path)


def _keep_video(folder: Path, layout: Layout, stage: StageId) -> str | None:
    """Copy the cell's first rollout video next to the results; its path relative to them."""
    videos = sorted((folder / "lerobot" / "videos").rglob("*.mp4"))
    if not videos:
        return None
    target = layout.results / "videos" / f"{stage.task}__{stage.run}__{stage.condition}.mp4"
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(videos[0], target)
    return str(target.relative_to(layout.results))


WORK: dict[str, Callable[[StageContext, Stage], None]] = {
    "reference": _reference, "record": _record, "decode": _decode, "tokenizer": _tokenizer, "windows": _windows,
    "dagger": _dagger, "train": _train, "eval": _evaluate,
}  # fmt: skip
