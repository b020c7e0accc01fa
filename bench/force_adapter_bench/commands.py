"""The command lines the benchmark runs, as a user would type them, writing where `Layout` says."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from lerobot_env_forcesim.tasks import TASKS

from .conditions import Condition
from .layout import Layout
from .plan import Plan

BIN = Path(sys.executable).parent  # the console scripts of this environment


def record_argv(plan: Plan, layout: Layout, task: str) -> list[str]:
    return [
        str(BIN / "forcesim-record"), "--task", task, "--episodes", str(plan.record.episodes),
        "--root", str(layout.dataset(task)), "--seed", str(plan.record.seed), "--image-size", str(plan.image_size),
        "--repo-id", f"local/forcesim_{task}",
        *(["--wrist-camera", plan.wrist_camera] if plan.wrist_camera != "legacy" else []),
    ]  # fmt: skip


def decode_argv(plan: Plan, layout: Layout, task: str) -> list[str]:
    """``force-adapter-decode-videos``: the recording with its videos as images, which trains alike, faster."""
    return [
        str(BIN / "force-adapter-decode-videos"), "--input-root", str(layout.dataset(task)),
        "--input-repo-id", f"local/forcesim_{task}", "--output-root", str(layout.decoded_dataset(task)),
        "--output-repo-id", f"local/forcesim_{task}",
    ]  # fmt: skip


def training_dataset(plan: Plan, layout: Layout, task: str) -> Path:
    """The dataset a task's trainings (and force windows) read: the recording, or its decoded copy."""
    return layout.decoded_dataset(task) if plan.record.decode else layout.dataset(task)


def tokenizer_argv(plan: Plan, layout: Layout) -> list[str]:
    """The plan's recorded tasks, its ``vocabulary`` tasks' instructions and its policy type's prompt words
    (``--policy-type``: pi05's state bins)."""
    datasets = [arg for task in plan.tasks for arg in ("--dataset-root", str(layout.dataset(task)))]
    texts = [TASKS[task].instruction for task in plan.vocabulary_tasks[len(plan.tasks) :]]
    extra = [arg for text in texts for arg in ("--extra-text", text)]
    vocab = plan.train.policy.get("vocab_size")
    limit = ["--max-vocab", str(vocab)] if vocab is not None else []  # refused here, not at lerobot-train's step 1
    return [str(BIN / "force-adapter-build-tokenizer"), *datasets, *extra, "--policy-type", plan.policy_type, *limit,
            "--output", str(layout.tokenizer)]  # fmt: skip


def windows_argv(plan: Plan, layout: Layout, task: str, name: str) -> list[str]:
    """``force-adapter-force-windows``: the recorded dataset with the windows policy ``name`` trains on."""
    history, future = plan.force_windows(name)
    return [
        str(BIN / "force-adapter-force-windows"), "--input-root", str(training_dataset(plan, layout, task)),
        "--input-repo-id", f"local/forcesim_{task}", "--output-root", str(layout.windowed_dataset(task, name)),
        "--history", str(history), "--future", str(future),
    ]  # fmt: skip


# The simulator's scripted experts, run on the evaluation seeds as the report's reference rows: the
# force-guided one the demonstrations come from, and the same expert ignoring its sensor.
REFERENCES = {"expert": [], "blind_expert": ["--blind"]}


def reference_argv(plan: Plan, layout: Layout, task: str, expert: str) -> list[str]:
    """``forcesim-expert`` on the seeds the plan's cells meet (the default variant, the nominal sensor)."""
    return [
        str(BIN / "forcesim-expert"), "--task", task, "--seed", str(plan.eval.first_seed),
        "--episodes", str(plan.eval.episodes), "--metrics-path", str(layout.reference_metrics(task, expert)),
        *REFERENCES[expert],
    ]  # fmt: skip


def _run_paths(plan: Plan, layout: Layout, task: str, run: str) -> dict[str, Path]:
    """The ``lerobot-train`` options that name this run's folders, as they are now (a policy's runs share
    its dataset with force windows; a DAgger run reads its round's aggregated dataset)."""
    base = plan.dagger_base(run)
    if base is not None:
        dataset = layout.dagger_dir(task, base) / "aggregated"
    elif plan.force_windows(run) != (1, 0):
        dataset = layout.windowed_dataset(task, plan.policy_of(run))
    else:
        dataset = training_dataset(plan, layout, task)
    return {
        "dataset.root": dataset,
        "policy.tokenizer": layout.tokenizer,
        "output_dir": layout.train_dir(task, run),
    }


def _trainer(plan: Plan) -> list[str]:
    """``lerobot-train``, or, for a plan whose trainings ask for several GPUs (``[resources.train] gpus``),
    LeRobot's multi-GPU launch of it through ``accelerate`` (one process a GPU, each with the plan's batch)."""
    gpus = plan.resources["train"].gpus if "train" in plan.resources else 0
    if gpus <= 1:
        return [str(BIN / "lerobot-train")]
    return [str(BIN / "accelerate"), "launch", "--multi_gpu", f"--num_processes={int(gpus)}", "-m",
            "lerobot.scripts.lerobot_train"]  # fmt: skip


def train_argv(plan: Plan, layout: Layout, task: str, run: str, device: str) -> list[str]:
    """A fresh ``lerobot-train`` of one run (a compared policy and training seed) on one task's recorded
    dataset (with its windows)."""
    adapter = {f"force_adapter.{key}": value for key, value in _flat(plan.adapter_options(run)).items()}
    policy = {"type": plan.policy_type, **adapter, "device": device, "push_to_hub": "false", **plan.policy_fields(run)}
    return [
        *_trainer(plan),
        *(f"--policy.{key}={_cli_value(value)}" for key, value in policy.items()),
        *(f"--{key}={path}" for key, path in _run_paths(plan, layout, task, run).items()),
        f"--dataset.repo_id=local/forcesim_{task}",
        "--dataset.video_backend=pyav", f"--batch_size={plan.train.batch_size}", f"--steps={plan.train.steps}",
        f"--save_freq={plan.train.save_freq}", f"--log_freq={plan.train.log_freq}", f"--seed={plan.train_seed_of(run)}",
        "--num_workers=0", "--trackio.enable=false",
    ]  # fmt: skip


def resume_argv(plan: Plan, layout: Layout, task: str, run: str, checkpoint: Path) -> list[str]:
    """``lerobot-train --resume=true`` from ``checkpoint`` (a run's ``checkpoints/<step>/pretrained_model``).

    The checkpoint's ``train_config.json`` names the folders the run had when it started; a copied or
    moved output folder resumes where it is now, so its folders are given again."""
    paths = _run_paths(plan, layout, task, run)
    saved = json.loads((checkpoint / "train_config.json").read_text())["policy"]
    if "text_tokenizer_name" in saved:  # pi0's and pi05's mirror of the tokenizer (ForceConfigMixin)
        paths["policy.text_tokenizer_name"] = paths["policy.tokenizer"]
    return [
        *_trainer(plan), f"--config_path={checkpoint / 'train_config.json'}", "--resume=true",
        *(f"--{key}={path}" for key, path in paths.items()),
    ]  # fmt: skip


def evaluated_checkpoint(plan: Plan, layout: Layout, task: str, run: str, condition: Condition | str) -> Path:
    """The checkpoint a cell evaluates: the training's last, or an earlier step's for a learning curve, or the
    folder of a checkpoint trained already."""
    step, pretrained = Condition(condition).step, plan.pretrained(run)
    if pretrained is not None:
        return pretrained.resolve()
    return layout.checkpoint(task, run) if step is None else layout.checkpoint_at(task, run, step, plan.train.steps)


def _env(plan: Plan, task: str, metrics: Path) -> dict[str, object]:
    """The ``--env.*`` options of the plan's simulator scene, with the env's metrics file."""
    env: dict[str, object] = {"type": "forcesim", "task": task, "image_size": plan.image_size, "metrics_path": metrics}
    if plan.wrist_camera != "legacy":  # as for the recording: the committed plans' commands stay as they were
        env["wrist_camera"] = plan.wrist_camera
    return env


def eval_argv(plan: Plan, layout: Layout, task: str, run: str, condition: Condition | str, device: str) -> list[str]:
    """``lerobot-eval`` of one trained policy under one condition, with the env's metrics file."""
    condition = Condition(condition)
    folder = layout.eval_dir(task, run, condition)
    env = _env(plan, task, folder / "metrics.jsonl") | condition.env_options(plan, layout, task)
    policy = {"path": evaluated_checkpoint(plan, layout, task, run, condition), "device": device,
              **condition.policy_options()}  # fmt: skip
    return [
        str(BIN / "lerobot-eval"), *(f"--policy.{key}={value}" for key, value in policy.items()),
        *(f"--env.{key}={value}" for key, value in env.items()),
        f"--eval.n_episodes={plan.eval.episodes}", f"--eval.batch_size={plan.eval.batch_size}",
        "--eval.use_async_envs=false", f"--seed={plan.eval.first_seed}", f"--output_dir={folder / 'lerobot'}",
    ]  # fmt: skip


def label_argv(plan: Plan, layout: Layout, task: str, run: str, device: str) -> list[str]:
    """``lerobot-eval`` of trained run ``run`` on the DAgger seeds, the expert labelling every step it takes
    (``--env.expert_labels``)."""
    folder = layout.dagger_dir(task, run)
    env = {**_env(plan, task, folder / "metrics.jsonl"), "expert_labels": folder / "labels"}
    return [
        str(BIN / "lerobot-eval"), f"--policy.path={layout.checkpoint(task, run)}", f"--policy.device={device}",
        *(f"--env.{key}={value}" for key, value in env.items()),
        f"--eval.n_episodes={plan.dagger.episodes}", f"--eval.batch_size={plan.eval.batch_size}",
        "--eval.use_async_envs=false", f"--seed={plan.dagger.seed}", f"--output_dir={folder / 'lerobot'}",
    ]  # fmt: skip


def labelled_dataset_argv(plan: Plan, layout: Layout, task: str, run: str) -> list[str]:
    """``forcesim-labelled-dataset``: the labelled episodes as a dataset with the training dataset's features
    (images where the trainings read the decoded copy)."""
    folder = layout.dagger_dir(task, run)
    return [
        str(BIN / "forcesim-labelled-dataset"), "--labels", str(folder / "labels"), "--root", str(folder / "labelled"),
        "--repo-id", f"local/forcesim_{task}_labelled", *(["--images"] if plan.record.decode else []),
    ]  # fmt: skip


def merge_argv(plan: Plan, layout: Layout, task: str, run: str) -> list[str]:
    """LeRobot's ``lerobot-edit-dataset`` merge: the training dataset's episodes, then the labelled ones."""
    folder = layout.dagger_dir(task, run)
    roots = [training_dataset(plan, layout, task), folder / "labelled"]
    return [
        str(BIN / "lerobot-edit-dataset"), f"--new_repo_id=local/forcesim_{task}", f"--new_root={folder / 'aggregated'}",
        "--operation.type=merge", f"--operation.repo_ids=['local/forcesim_{task}', 'local/forcesim_{task}_labelled']",
        f"--operation.roots=[{', '.join(repr(str(root)) for root in roots)}]",
    ]  # fmt: skip


def _flat(options: dict[str, object]) -> dict[str, object]:
    """Nested option tables as dotted flags: ``{"augmentation": {"force_noise": 0.5}}`` -> ``augmentation.force_noise``."""
    flat: dict[str, object] = {}
    for key, value in options.items():
        flat |= {f"{key}.{k}": v for k, v in _flat(value).items()} if isinstance(value, dict) else {key: value}
    return flat


def _cli_value(value: object) -> str:
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, list | tuple):
        return f"[{','.join(map(str, value))}]"
    return str(value)
