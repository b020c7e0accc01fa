"""What a lerobot-train folder holds: its newest intact checkpoint, a checkpoint's step, weights and digest;
and what a checkpoint trained elsewhere (a plan's ``checkpoint`` variant) must show before it is evaluated."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
from safetensors import SafetensorError, safe_open


def intact_checkpoint(folder: Path) -> Path | None:
    """The newest ``checkpoints/<step>/pretrained_model`` of a training folder whose weights, configs and
    training state (step, RNG, scheduler, optimizer: what ``--resume`` loads, in the order LeRobot writes
    it) all read; a session that ended mid-save leaves a damaged last one. None if there is none."""
    for step in sorted((folder / "checkpoints").glob("[0-9]*"), reverse=True):
        model, state = step / "pretrained_model", step / "training_state"
        try:
            for path in (
                model / "model.safetensors",
                state / "rng_state.safetensors",
                state / "optimizer_state.safetensors",
            ):
                with safe_open(path, "pt"):
                    pass
            for path in (model / "config.json", model / "train_config.json", state / "training_step.json",
                         state / "scheduler_state.json", state / "optimizer_param_groups.json"):  # fmt: skip
                json.loads(path.read_text())
        except (OSError, ValueError, SafetensorError):  # JSONDecodeError is a ValueError
            continue
        return model
    return None


def trained_steps(checkpoint: Path) -> int | None:
    """The step of a lerobot-train checkpoint (``.../checkpoints/<step>/pretrained_model``), None if absent."""
    state = checkpoint.parent / "training_state" / "training_step.json"
    return json.loads(state.read_text())["step"] if state.is_file() else None


def file_sha256(path: Path) -> str:
    """A file's SHA-256: which trained weights a cell evaluated (a retraining may not reproduce them)."""
    digest = hashlib.sha256()
    with path.open("rb") as file:
        while block := file.read(1 << 20):
            digest.update(block)
    return digest.hexdigest()


def parameter_count(checkpoint: Path) -> int:
    with safe_open(checkpoint / "model.safetensors", "pt") as weights:
        names = weights.keys()  # a safe_open handle has no `in` or iteration of its own
        return sum(int(np.prod(weights.get_slice(k).get_shape())) for k in names if not k.startswith("training_rng."))


def pretrained_record(folder: Path, sha256: str) -> dict:
    """What the cells of a checkpoint trained elsewhere (a ``pretrained_model`` folder) say of its training,
    after checking that its weights are the ones named (``sha256``): a damaged or replaced checkpoint is
    refused, naming the file and both digests. Its steps and seed come from its ``train_config.json``."""
    weights = folder / "model.safetensors"
    if not weights.is_file():
        where = f" (relative to {Path.cwd()})" if not folder.is_absolute() else ""
        raise ValueError(
            f"checkpoint {folder}{where} has no model.safetensors: is it a LeRobot pretrained_model folder?"
        )
    found = file_sha256(weights)
    if found != sha256:
        raise ValueError(f"{weights} has SHA-256 {found}, not the {sha256} the plan names: the file is damaged or "
                         "another checkpoint's; restore it (git checkout, for a shipped policy) or name its digest")  # fmt: skip
    trained = json.loads((folder / "train_config.json").read_text()) if (folder / "train_config.json").is_file() else {}
    config = json.loads((folder / "config.json").read_text())
    return {
        "parameters": parameter_count(folder), "checkpoint_sha256": found, "steps": trained.get("steps"),
        "seed": trained.get("seed"), "type": config.get("type"), "fusion": config.get("force_adapter", {}).get("fusion"),
    }  # fmt: skip
