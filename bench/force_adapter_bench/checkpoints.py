"""What a lerobot-train folder holds: its newest intact checkpoint, a checkpoint's step, weights and digest."""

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
